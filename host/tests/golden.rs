//! Golden images: every built-in scene, every method, a fixed seed, thread
//! count and sample or mutation budget, hashed bit by bit. A refactoring
//! that claims "no change to any image" must leave these hashes alone; a
//! change that alters an image on purpose updates them and says why in its
//! commit.

use std::process::Command;
use tempera::image_io::read_image;

/// FNV-1a over the bits of every channel of every pixel.
fn image_hash(path: &std::path::Path) -> u64 {
    let image = read_image(path).expect("read the rendered image");
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in &image.pixels {
        for c in p {
            for byte in c.to_bits().to_le_bytes() {
                h ^= byte as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

/// The bootstrap pool of a scene's Metropolis renders: 12000 paths, but
/// `light-duct`'s light comes only down its duct, and 12000 camera paths
/// carry about 8 that reach it, too few for b and for starts at every level
/// (its hot levels, which see far less light, start some chains from their
/// colder neighbours' starts even at 10⁶: `SlotReservoirs::fill_from_colder`).
fn golden_bootstrap(scene: &str) -> &'static str {
    match scene {
        "light-duct" => "1000000",
        _ => "12000",
    }
}

/// `method` may carry options after its name ("mlt --perturbation per-vertex").
fn render_hash(scene: &str, method: &str) -> u64 {
    let dir = std::env::temp_dir().join(format!("tempera-golden-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!("{scene}-{}.exr", method.replace(' ', "")));
    let mut words = method.split(' ');
    let method = words.next().unwrap();
    let mut args = vec![
        "render",
        scene,
        "--method",
        method,
        "--resolution",
        "24x24",
        "--threads",
        "2",
        "--seed",
        "7",
    ];
    args.extend(words);
    if method == "pt" {
        args.extend(["--spp", "4"]);
    } else {
        args.extend([
            "--mutations-per-pixel",
            "4",
            "--chains",
            "6",
            "--bootstrap",
            golden_bootstrap(scene),
        ]);
    }
    args.extend(["-o", out.to_str().unwrap()]);
    let o = Command::new(env!("CARGO_BIN_EXE_tempera"))
        .args(&args)
        .output()
        .expect("run tempera");
    assert!(
        o.status.success(),
        "{args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    image_hash(&out)
}

/// (scene, method, hash of the image). The path tracer's are as recorded
/// before issue 11's restructuring, which left every image unchanged; the
/// Metropolis methods' changed once since, when one bootstrap pool for the
/// whole render replaced one per chain (issue 12): other start states.
/// The path-space methods' default became per-vertex perturbation sizes
/// (issue 13): their hashes under the paper's rule are kept, pinned with
/// `--perturbation level-angle`, and the defaults' were added then. All the
/// path-space methods' changed once more when the perturbation stopped
/// carrying directions through a rotation of nearly opposite mirror
/// directions (1 + c ≤ 10⁻², `perturb::rotate_like`), which f32 cannot do
/// the same way forward and back. Every hash changed when the host's
/// emitter sampling stopped reusing u[0] for the point (u[1], u[2] place it
/// now, so that a point's draws can be inverted exactly: docs/method.md
/// §9); the primary-space rows (`--space primary`) were added then. The
/// reflector-room remlt one changed once since, when a swap that (4)
/// refuses already stopped drawing the preimages' random numbers. When a
/// quarter of the path-space methods' large steps became light-traced by
/// default (issue 13, docs/method.md §12) their default rows changed; the
/// paper's rule is pinned with `--light-tracing 0` as well, and those rows
/// kept their hashes (light tracing off draws no extra random number).
/// Light tracing then became the primary-space chains' default too (their
/// numbers' first one chooses the technique, docs/method.md §12): their
/// rows are pinned with `--light-tracing 0` and kept their hashes, and
/// the defaults' were added then. Primary sample space and 36 level-0
/// moves per sweep then became the defaults: every older row is pinned
/// with `--space path` or `--level0-moves 1` and kept its hash (`mlt` is
/// the old `mlt --space primary`), and the new `remlt` rows were added
/// (a mutation budget counting a sweep as its R level-0 moves). The
/// connection technique's rows (`--bidirectional 0.3`, docs/method.md §13)
/// were added with it; with its share 0 no number is drawn for it, and
/// every older row kept its hash.
/// The combined estimator's rows (`--estimator combined`, large steps
/// also splatted as independent samples, docs/method.md §14) were added
/// with it; every older row kept its hash (the paper's estimator weighs
/// every splat by exactly 1). When plain MLT's default became its large
/// steps combined with the chain at a large-step probability of 0.5, its
/// older rows were pinned with `--estimator level0` (the combined ones
/// with `--large-step-probability 0.3`) and kept their hashes, and the
/// defaults' rows were added; the replica method's rows were pinned the
/// same way when its default changed likewise, and its defaults' rows
/// (`remlt`, `remlt --space path`) were added.
/// When the replica method's ladder became the paper's with at most three
/// levels (`--levels auto:3`), every older remlt row was pinned with
/// `--levels auto` and kept its hash, and the defaults' rows were added
/// again; on `cornell` and `cornell-sphere` (one and two levels under the
/// paper's rule) they are the pinned rows' hashes.
/// Every row of a method that draws from the path-space generator (all
/// but `pt` and `pssmlt`, whose rows kept their hashes) changed when the
/// generator's extend probability became the largest channel of the
/// albedo instead of its luminance (docs/method.md §16): other path
/// lengths on coloured walls, other random streams from there on.
/// Path-space MLT and REMLT agree on `cornell` at one level-0 move per
/// sweep, and so do their primary-space rows: without glossy material the
/// ladder has one level, and a one-level ensemble is an MLT chain on the
/// same stream.
const GOLDEN: &[(&str, &str, u64)] = &[
    ("paper", "pt", 0xb7fc4666f2a8460d),
    (
        "paper",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x565727d2b329e7ff,
    ),
    ("paper", "pssmlt", 0x2056d0da0a7a318f),
    (
        "paper",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x001ea2c7d9a21d2e,
    ),
    (
        "paper",
        "mlt --space path --estimator level0",
        0x02b077d7b4db0b0c,
    ),
    (
        "paper",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x573dd9314d853cd2,
    ),
    (
        "paper",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x8c75fb0f18265835,
    ),
    (
        "paper",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x94d988fbf2e2648e,
    ),
    ("paper", "mlt --estimator level0", 0xa28346c21bb6bc02),
    (
        "paper",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x1e24db598662e9f8,
    ),
    (
        "paper",
        "remlt --estimator level0 --levels auto",
        0xc615287e2d364548,
    ),
    (
        "paper",
        "mlt --bidirectional 0.3 --estimator level0",
        0x335de82292bbfa6d,
    ),
    (
        "paper",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xa0186191bd2cdda7,
    ),
    ("paper", "pssmlt --estimator combined", 0x44368d6ae49d7943),
    (
        "paper",
        "mlt --estimator combined --large-step-probability 0.3",
        0x51f69d21bca708d0,
    ),
    (
        "paper",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x10a511f2879895a7,
    ),
    (
        "paper",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x1d4b140fe4059236,
    ),
    ("cornell", "pt", 0x0e4f05c4cc16b163),
    (
        "cornell",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xcbcb83afb8bf9aa0,
    ),
    ("cornell", "pssmlt", 0xa859cfbe74219721),
    (
        "cornell",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xcbcb83afb8bf9aa0,
    ),
    (
        "cornell",
        "mlt --space path --estimator level0",
        0xf9f9ece7bba39812,
    ),
    (
        "cornell",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xf9f9ece7bba39812,
    ),
    (
        "cornell",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x70a3f5d1f723e299,
    ),
    (
        "cornell",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x70a3f5d1f723e299,
    ),
    ("cornell", "mlt --estimator level0", 0x60845034c039f034),
    (
        "cornell",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x60845034c039f034,
    ),
    (
        "cornell",
        "remlt --estimator level0 --levels auto",
        0x1e60a8f6ab5d4ddf,
    ),
    (
        "cornell",
        "mlt --bidirectional 0.3 --estimator level0",
        0x32855f4b9042ec06,
    ),
    (
        "cornell",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x6cfec2e60532b86d,
    ),
    ("cornell", "pssmlt --estimator combined", 0xf48ed1ebad091be8),
    (
        "cornell",
        "mlt --estimator combined --large-step-probability 0.3",
        0x34282a2b2090dc0e,
    ),
    (
        "cornell",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x175df7564beaba18,
    ),
    (
        "cornell",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x1fa71a2af085fbeb,
    ),
    ("cornell-sphere", "pt", 0x8a345894cc705664),
    (
        "cornell-sphere",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x8e5f606478820d67,
    ),
    ("cornell-sphere", "pssmlt", 0xf3d63cb8eaa89406),
    (
        "cornell-sphere",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x7cb057734c9c29d8,
    ),
    (
        "cornell-sphere",
        "mlt --space path --estimator level0",
        0x541e9f7c6b061584,
    ),
    (
        "cornell-sphere",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x945a8e26a810296c,
    ),
    (
        "cornell-sphere",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xec18664decea8d0d,
    ),
    (
        "cornell-sphere",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x4cc83ff77c7ac615,
    ),
    (
        "cornell-sphere",
        "mlt --estimator level0",
        0x735817a3b9d49ebd,
    ),
    (
        "cornell-sphere",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xd0347445c78f6cdf,
    ),
    (
        "cornell-sphere",
        "remlt --estimator level0 --levels auto",
        0x2b7bfb3009108e62,
    ),
    (
        "cornell-sphere",
        "mlt --bidirectional 0.3 --estimator level0",
        0x9684a267ccfda738,
    ),
    (
        "cornell-sphere",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x10c0894b8fdca09e,
    ),
    (
        "cornell-sphere",
        "pssmlt --estimator combined",
        0x535542f6ee87081c,
    ),
    (
        "cornell-sphere",
        "mlt --estimator combined --large-step-probability 0.3",
        0x7bc704bcedc810c9,
    ),
    (
        "cornell-sphere",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x3487fc85e119f8f7,
    ),
    (
        "cornell-sphere",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0xb81d7588ac832611,
    ),
    ("paper-small-light", "pt", 0x095d06aa28aecb62),
    (
        "paper-small-light",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x0a448c3b5dd01b2e,
    ),
    ("paper-small-light", "pssmlt", 0x55e31e891ef54153),
    (
        "paper-small-light",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x29dfef0fb21beb5b,
    ),
    (
        "paper-small-light",
        "mlt --space path --estimator level0",
        0x6b84088662e71a4a,
    ),
    (
        "paper-small-light",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xb6ddbcda3edf20d1,
    ),
    (
        "paper-small-light",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x4287c6fdba8c5332,
    ),
    (
        "paper-small-light",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x485f6d445f274538,
    ),
    (
        "paper-small-light",
        "mlt --estimator level0",
        0x3950f43f70ff083b,
    ),
    (
        "paper-small-light",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x989e25ccbda86c55,
    ),
    (
        "paper-small-light",
        "remlt --estimator level0 --levels auto",
        0xfbf3365e71f2a9fb,
    ),
    (
        "paper-small-light",
        "mlt --bidirectional 0.3 --estimator level0",
        0x208cfff6d8b1dbb7,
    ),
    (
        "paper-small-light",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xaf585eb0c8f90d31,
    ),
    (
        "paper-small-light",
        "pssmlt --estimator combined",
        0x83370a82f2bbbd55,
    ),
    (
        "paper-small-light",
        "mlt --estimator combined --large-step-probability 0.3",
        0xe39ab028a6ba5d57,
    ),
    (
        "paper-small-light",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x7034a00328384702,
    ),
    (
        "paper-small-light",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0xf133541b537cf718,
    ),
    ("paper-mirror", "pt", 0xd9bfa966761b41a5),
    (
        "paper-mirror",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x125c580072481533,
    ),
    ("paper-mirror", "pssmlt", 0xeb91d0515fd731e5),
    (
        "paper-mirror",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xe7f76bb9dc0f5839,
    ),
    (
        "paper-mirror",
        "mlt --space path --estimator level0",
        0x9f60d3b6da9fe26d,
    ),
    (
        "paper-mirror",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x552386ec498c760a,
    ),
    (
        "paper-mirror",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xabb23fc5a4c15203,
    ),
    (
        "paper-mirror",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x843805a678e6f298,
    ),
    ("paper-mirror", "mlt --estimator level0", 0xb3192d3c29039beb),
    (
        "paper-mirror",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x0a4ae4982451c598,
    ),
    (
        "paper-mirror",
        "remlt --estimator level0 --levels auto",
        0x698ed75a6f7886b9,
    ),
    (
        "paper-mirror",
        "mlt --bidirectional 0.3 --estimator level0",
        0x2eaf58319b48d8a8,
    ),
    (
        "paper-mirror",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xd4213495af2e9264,
    ),
    (
        "paper-mirror",
        "pssmlt --estimator combined",
        0x0497b8d119945cfb,
    ),
    (
        "paper-mirror",
        "mlt --estimator combined --large-step-probability 0.3",
        0x24453452f4fa5c4c,
    ),
    (
        "paper-mirror",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x2a65a2e3e156c2fa,
    ),
    (
        "paper-mirror",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x655f784620173746,
    ),
    ("reflector-room", "pt", 0x97b91da7fb029cb8),
    (
        "reflector-room",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x9b592ef605fedbb8,
    ),
    ("reflector-room", "pssmlt", 0x133508f1a7d23ad3),
    (
        "reflector-room",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x33b1f6600dcea766,
    ),
    (
        "reflector-room",
        "mlt --space path --estimator level0",
        0x726be46b994b629a,
    ),
    (
        "reflector-room",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x04f646425d6e6b14,
    ),
    (
        "reflector-room",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xa8c23aaa7eb16980,
    ),
    (
        "reflector-room",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x6c40a0d47051e307,
    ),
    (
        "reflector-room",
        "mlt --estimator level0",
        0x70cfafda46a1b246,
    ),
    (
        "reflector-room",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xa83fc8957e73d7bb,
    ),
    (
        "reflector-room",
        "remlt --estimator level0 --levels auto",
        0x5e2a51f4486bf521,
    ),
    (
        "reflector-room",
        "mlt --bidirectional 0.3 --estimator level0",
        0x12e476d2b050a598,
    ),
    (
        "reflector-room",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x274062b376f42921,
    ),
    (
        "reflector-room",
        "pssmlt --estimator combined",
        0xd2486bf0420f86d3,
    ),
    (
        "reflector-room",
        "mlt --estimator combined --large-step-probability 0.3",
        0x2b463e9ce8b9d707,
    ),
    (
        "reflector-room",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x804d44d493303240,
    ),
    (
        "reflector-room",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x715ca90aa2c550cb,
    ),
    ("sphere-caustics", "pt", 0x3d45bde8da261b33),
    (
        "sphere-caustics",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x2e4d371d1caee98a,
    ),
    ("sphere-caustics", "pssmlt", 0x9cec1599cc173c29),
    (
        "sphere-caustics",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xea7c42a673105993,
    ),
    (
        "sphere-caustics",
        "mlt --space path --estimator level0",
        0xdf271fa8a5547843,
    ),
    (
        "sphere-caustics",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x1fd66a5e2614d7da,
    ),
    (
        "sphere-caustics",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x0ec63ef29de91268,
    ),
    (
        "sphere-caustics",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0xab609f155b081a38,
    ),
    (
        "sphere-caustics",
        "mlt --estimator level0",
        0x8ba85087349032d2,
    ),
    (
        "sphere-caustics",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x6fecbcde9c76ed5a,
    ),
    (
        "sphere-caustics",
        "remlt --estimator level0 --levels auto",
        0x9f9b2e0641c4c11f,
    ),
    (
        "sphere-caustics",
        "mlt --bidirectional 0.3 --estimator level0",
        0xf2fbc6f4400210b2,
    ),
    (
        "sphere-caustics",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x173b8db123efd5b6,
    ),
    (
        "sphere-caustics",
        "pssmlt --estimator combined",
        0x87b803fee52053cb,
    ),
    (
        "sphere-caustics",
        "mlt --estimator combined --large-step-probability 0.3",
        0x9f9869e1d325a06d,
    ),
    (
        "sphere-caustics",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x7d7fddb263a7e439,
    ),
    (
        "sphere-caustics",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x9eb0044ae21a95dd,
    ),
    ("door-ajar", "pt", 0x46f0f78f4dc5c706),
    (
        "door-ajar",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xc15d710cf70a68e7,
    ),
    ("door-ajar", "pssmlt", 0x3fc13ca07f9c199f),
    (
        "door-ajar",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xd2252a34934d898a,
    ),
    (
        "door-ajar",
        "mlt --space path --estimator level0",
        0x50381260d69fb386,
    ),
    (
        "door-ajar",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x5f21a5b9b5e5b50c,
    ),
    (
        "door-ajar",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xff0932b762f77a5d,
    ),
    (
        "door-ajar",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0xb50d47018fe0ca50,
    ),
    ("door-ajar", "mlt --estimator level0", 0x7ce19e120be93be5),
    (
        "door-ajar",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xab58b33d8a985d4c,
    ),
    (
        "door-ajar",
        "remlt --estimator level0 --levels auto",
        0x38fadbca943c4e7a,
    ),
    (
        "door-ajar",
        "mlt --bidirectional 0.3 --estimator level0",
        0x1f8b21df1f37fb5a,
    ),
    (
        "door-ajar",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xf39da1b4d6a5b474,
    ),
    (
        "door-ajar",
        "pssmlt --estimator combined",
        0x008215cfc22a29f0,
    ),
    (
        "door-ajar",
        "mlt --estimator combined --large-step-probability 0.3",
        0xf70cb6f15c4ce7a0,
    ),
    (
        "door-ajar",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x028e6e59e9dda575,
    ),
    (
        "door-ajar",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x74af566c9ea46d41,
    ),
    ("paper", "mlt", 0x7e974b0b3cb98db3),
    ("paper", "mlt --space path", 0x53fe83ddd508f3e3),
    ("paper", "remlt --levels auto", 0x4a38ecfd971949ed),
    (
        "paper",
        "remlt --space path --levels auto",
        0xade3a4391ace0b70,
    ),
    ("cornell", "mlt", 0x54837fb16e1fdc5e),
    ("cornell", "mlt --space path", 0xd762805e77a519bd),
    ("cornell", "remlt --levels auto", 0x6496509ff8d24911),
    (
        "cornell",
        "remlt --space path --levels auto",
        0x7d2cefa566407e81,
    ),
    ("cornell-sphere", "mlt", 0x9c1fe48b4e085a06),
    ("cornell-sphere", "mlt --space path", 0x23e5e61d7d2dd079),
    ("cornell-sphere", "remlt --levels auto", 0x7d4b08476fd693b8),
    (
        "cornell-sphere",
        "remlt --space path --levels auto",
        0x486ebbd09fb0992f,
    ),
    ("paper-small-light", "mlt", 0x2bad7937cb70e739),
    ("paper-small-light", "mlt --space path", 0xbc1b6f1878a48a40),
    (
        "paper-small-light",
        "remlt --levels auto",
        0x913f93e0485d8bcb,
    ),
    (
        "paper-small-light",
        "remlt --space path --levels auto",
        0xce247cf13708a69f,
    ),
    ("paper-mirror", "mlt", 0x4434eab39b35ff73),
    ("paper-mirror", "mlt --space path", 0x784de3451bad3e97),
    ("paper-mirror", "remlt --levels auto", 0xc580d22a2bf38376),
    (
        "paper-mirror",
        "remlt --space path --levels auto",
        0xce6fbaeb4e923d64,
    ),
    ("reflector-room", "mlt", 0xa3de802067127aa9),
    ("reflector-room", "mlt --space path", 0x93fe4a09bcf215a1),
    ("reflector-room", "remlt --levels auto", 0xe34b39f94adc9dde),
    (
        "reflector-room",
        "remlt --space path --levels auto",
        0xea943d7040949e21,
    ),
    ("sphere-caustics", "mlt", 0x0493ebcfcfd351cc),
    ("sphere-caustics", "mlt --space path", 0x20ca6684944256e6),
    ("sphere-caustics", "remlt --levels auto", 0x3522c2b04c64f4ba),
    (
        "sphere-caustics",
        "remlt --space path --levels auto",
        0x0670abab7931408a,
    ),
    ("door-ajar", "mlt", 0x84b03b7b0d6fc443),
    ("door-ajar", "mlt --space path", 0xdbd82cce350320de),
    ("door-ajar", "remlt --levels auto", 0x6028532cf78479b2),
    (
        "door-ajar",
        "remlt --space path --levels auto",
        0x0780aa9d64e2c088,
    ),
    ("light-duct", "pt", 0x5553e193a36bac41),
    (
        "light-duct",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xf86e23b5849b811b,
    ),
    ("light-duct", "pssmlt", 0xb6460d9c9aa5c532),
    (
        "light-duct",
        "mlt --space path --estimator level0",
        0xb62146069dba36cc,
    ),
    (
        "light-duct",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x0282936c23172a63,
    ),
    (
        "light-duct",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x2475b54628620bd6,
    ),
    ("light-duct", "mlt --estimator level0", 0x7e7e052333cf318c),
    (
        "light-duct",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xf01ea7b0678a9f17,
    ),
    (
        "light-duct",
        "remlt --estimator level0 --levels auto",
        0x21d2504e8f7ed69a,
    ),
    (
        "light-duct",
        "mlt --bidirectional 0.3 --estimator level0",
        0x0c47875bd309e2bb,
    ),
    (
        "light-duct",
        "pssmlt --estimator combined",
        0xba34f3ef05632070,
    ),
    (
        "light-duct",
        "mlt --estimator combined --large-step-probability 0.3",
        0x11cd365b182092c6,
    ),
    (
        "light-duct",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x8671a48ae3f6dfca,
    ),
    (
        "light-duct",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x3e6259def4705dfa,
    ),
    ("light-duct", "mlt", 0x74de9a534f4646a6),
    ("light-duct", "mlt --space path", 0x7dbba9585a1f49b5),
    ("light-duct", "remlt --levels auto", 0x9fd6f4fffc4fe761),
    (
        "light-duct",
        "remlt --space path --levels auto",
        0x3c2d891fb497ec96,
    ),
    (
        "light-duct",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x699c196ebbdf0c77,
    ),
    (
        "light-duct",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x4b6e05e66712bf69,
    ),
    (
        "light-duct",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xe76614f25ce5c1a3,
    ),
    ("paper", "remlt", 0xe7a0a2fe042406df),
    ("paper", "remlt --space path", 0x690d8c10732cf48e),
    ("cornell", "remlt", 0x6496509ff8d24911),
    ("cornell", "remlt --space path", 0x7d2cefa566407e81),
    ("cornell-sphere", "remlt", 0x7d4b08476fd693b8),
    ("cornell-sphere", "remlt --space path", 0x486ebbd09fb0992f),
    ("paper-small-light", "remlt", 0xd0a83c79f961a1bd),
    (
        "paper-small-light",
        "remlt --space path",
        0xd22ee441ef3b66bb,
    ),
    ("paper-mirror", "remlt", 0x621ca54b08b06af8),
    ("paper-mirror", "remlt --space path", 0xbed679ceb0175b15),
    ("reflector-room", "remlt", 0x50254f9558fcaca0),
    ("reflector-room", "remlt --space path", 0x1857434eaa1443ac),
    ("sphere-caustics", "remlt", 0x63435ee42466fd46),
    ("sphere-caustics", "remlt --space path", 0xb41fea5bfd890881),
    ("door-ajar", "remlt", 0xc6e317cedfbb5038),
    ("door-ajar", "remlt --space path", 0x0037fe701e12c17f),
    ("light-duct", "remlt", 0xfefd0ebcc55fd97c),
    ("light-duct", "remlt --space path", 0xfe00085e763d8637),
];

#[test]
fn every_built_in_scene_and_method_renders_the_golden_image() {
    let mut failures = Vec::new();
    for scene in [
        "paper",
        "cornell",
        "cornell-sphere",
        "paper-small-light",
        "paper-mirror",
        "reflector-room",
        "sphere-caustics",
        "door-ajar",
        "light-duct",
    ] {
        for method in [
            "pt",
            "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
            "pssmlt",
            "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
            "mlt --space path --estimator level0",
            "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
            "mlt --space primary --light-tracing 0 --estimator level0",
            "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
            "mlt --estimator level0",
            "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
            "remlt --estimator level0 --levels auto",
            "mlt --bidirectional 0.3 --estimator level0",
            "remlt --bidirectional 0.3 --estimator level0 --levels auto",
            "pssmlt --estimator combined",
            "mlt --estimator combined --large-step-probability 0.3",
            "mlt --space path --estimator combined --large-step-probability 0.3",
            "remlt --estimator combined --large-step-probability 0.3 --levels auto",
            "mlt",
            "mlt --space path",
            "remlt --levels auto",
            "remlt --space path --levels auto",
            "remlt",
            "remlt --space path",
        ] {
            let got = render_hash(scene, method);
            println!("(\"{scene}\", \"{method}\", 0x{got:016x}),");
            match GOLDEN.iter().find(|(s, m, _)| *s == scene && *m == method) {
                Some((_, _, want)) if *want == got => {}
                Some((_, _, want)) => failures.push(format!(
                    "{scene} {method}: 0x{got:016x}, golden 0x{want:016x}"
                )),
                None => failures.push(format!("{scene} {method}: no golden hash")),
            }
        }
    }
    assert!(
        failures.is_empty(),
        "images changed:\n{}",
        failures.join("\n")
    );
}
