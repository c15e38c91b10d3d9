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
/// Path-space MLT and REMLT agree on `cornell` at one level-0 move per
/// sweep, and so do their primary-space rows: without glossy material the
/// ladder has one level, and a one-level ensemble is an MLT chain on the
/// same stream.
const GOLDEN: &[(&str, &str, u64)] = &[
    ("paper", "pt", 0xb7fc4666f2a8460d),
    (
        "paper",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x67948a0eaf7d4ec5,
    ),
    ("paper", "pssmlt", 0x2056d0da0a7a318f),
    (
        "paper",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x4840b5bf5f01e49e,
    ),
    (
        "paper",
        "mlt --space path --estimator level0",
        0x110129ba32ba9be5,
    ),
    (
        "paper",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x718a56e1463336c9,
    ),
    (
        "paper",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x39ee9ec38f61da98,
    ),
    (
        "paper",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0xf913afe1b318652e,
    ),
    ("paper", "mlt --estimator level0", 0x28aa1339db0d9abc),
    (
        "paper",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xae5db8bb9c73fdb3,
    ),
    (
        "paper",
        "remlt --estimator level0 --levels auto",
        0xa1367c186b11624e,
    ),
    (
        "paper",
        "mlt --bidirectional 0.3 --estimator level0",
        0x02e210b16753da91,
    ),
    (
        "paper",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xb12e3e6ea95e8d0e,
    ),
    ("paper", "pssmlt --estimator combined", 0x44368d6ae49d7943),
    (
        "paper",
        "mlt --estimator combined --large-step-probability 0.3",
        0x6f3d6bc67e82d0a0,
    ),
    (
        "paper",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x8fbbda0aee547eec,
    ),
    (
        "paper",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x29a939e6c5226aa6,
    ),
    ("cornell", "pt", 0x0e4f05c4cc16b163),
    (
        "cornell",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xb9a3d1031beb70a2,
    ),
    ("cornell", "pssmlt", 0xa859cfbe74219721),
    (
        "cornell",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xb9a3d1031beb70a2,
    ),
    (
        "cornell",
        "mlt --space path --estimator level0",
        0xaa5a8278d9ecbcd9,
    ),
    (
        "cornell",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xaa5a8278d9ecbcd9,
    ),
    (
        "cornell",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xc82b6e44d2fd36cf,
    ),
    (
        "cornell",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0xc82b6e44d2fd36cf,
    ),
    ("cornell", "mlt --estimator level0", 0x8a45c1a123ae8596),
    (
        "cornell",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x8a45c1a123ae8596,
    ),
    (
        "cornell",
        "remlt --estimator level0 --levels auto",
        0x545b704c34386368,
    ),
    (
        "cornell",
        "mlt --bidirectional 0.3 --estimator level0",
        0xae49080da9e9317c,
    ),
    (
        "cornell",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x293bd41251c3014f,
    ),
    ("cornell", "pssmlt --estimator combined", 0xf48ed1ebad091be8),
    (
        "cornell",
        "mlt --estimator combined --large-step-probability 0.3",
        0x307eafa46cda058b,
    ),
    (
        "cornell",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x75ac5003983d0374,
    ),
    (
        "cornell",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x77919e2c29a8cf4b,
    ),
    ("cornell-sphere", "pt", 0x8a345894cc705664),
    (
        "cornell-sphere",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x708872a7c73a87b4,
    ),
    ("cornell-sphere", "pssmlt", 0xf3d63cb8eaa89406),
    (
        "cornell-sphere",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x08b764b1eaac4068,
    ),
    (
        "cornell-sphere",
        "mlt --space path --estimator level0",
        0xd768316789eb0fc8,
    ),
    (
        "cornell-sphere",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x3d1078ff2265328e,
    ),
    (
        "cornell-sphere",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xbe9e0c2c68dd3659,
    ),
    (
        "cornell-sphere",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0xaa11c9149a1e3409,
    ),
    (
        "cornell-sphere",
        "mlt --estimator level0",
        0x0deb29b32db40908,
    ),
    (
        "cornell-sphere",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x250bdf117d720baf,
    ),
    (
        "cornell-sphere",
        "remlt --estimator level0 --levels auto",
        0x363cfb67c82cf471,
    ),
    (
        "cornell-sphere",
        "mlt --bidirectional 0.3 --estimator level0",
        0x7f639fe71e625a56,
    ),
    (
        "cornell-sphere",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x80b532e93c370e84,
    ),
    (
        "cornell-sphere",
        "pssmlt --estimator combined",
        0x535542f6ee87081c,
    ),
    (
        "cornell-sphere",
        "mlt --estimator combined --large-step-probability 0.3",
        0xab1085714c002395,
    ),
    (
        "cornell-sphere",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0xbb8f12309e881b2d,
    ),
    (
        "cornell-sphere",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0xc2e6c8c6154bd75a,
    ),
    ("paper-small-light", "pt", 0x095d06aa28aecb62),
    (
        "paper-small-light",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x452ac92dc455d686,
    ),
    ("paper-small-light", "pssmlt", 0x55e31e891ef54153),
    (
        "paper-small-light",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xd6b23b12c2e66280,
    ),
    (
        "paper-small-light",
        "mlt --space path --estimator level0",
        0x08e25021ec8444d9,
    ),
    (
        "paper-small-light",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x149f8b5ca9faeb3f,
    ),
    (
        "paper-small-light",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xde5f088b8be17bf9,
    ),
    (
        "paper-small-light",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x13fb587c1ef92b8b,
    ),
    (
        "paper-small-light",
        "mlt --estimator level0",
        0x386d0b5f94570dfc,
    ),
    (
        "paper-small-light",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xfda752cccce2b3b1,
    ),
    (
        "paper-small-light",
        "remlt --estimator level0 --levels auto",
        0x5a832bb5e59825e9,
    ),
    (
        "paper-small-light",
        "mlt --bidirectional 0.3 --estimator level0",
        0xba0481824a2df07b,
    ),
    (
        "paper-small-light",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x13ef33e1cbd3c509,
    ),
    (
        "paper-small-light",
        "pssmlt --estimator combined",
        0x83370a82f2bbbd55,
    ),
    (
        "paper-small-light",
        "mlt --estimator combined --large-step-probability 0.3",
        0xe699c8eb84cf67d8,
    ),
    (
        "paper-small-light",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x111484b8203d9e96,
    ),
    (
        "paper-small-light",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x075267eb80534c8f,
    ),
    ("paper-mirror", "pt", 0xd9bfa966761b41a5),
    (
        "paper-mirror",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x01948d9c6e55fcfc,
    ),
    ("paper-mirror", "pssmlt", 0xeb91d0515fd731e5),
    (
        "paper-mirror",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xf7efa8d40b70341e,
    ),
    (
        "paper-mirror",
        "mlt --space path --estimator level0",
        0xec12d98043390072,
    ),
    (
        "paper-mirror",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0x024f22cda47c33f9,
    ),
    (
        "paper-mirror",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xe5a5cd7d49f64409,
    ),
    (
        "paper-mirror",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x813fab53bdc07e2a,
    ),
    ("paper-mirror", "mlt --estimator level0", 0xf51336cc25662bae),
    (
        "paper-mirror",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xb64420692348c958,
    ),
    (
        "paper-mirror",
        "remlt --estimator level0 --levels auto",
        0x7ad2702e2f937413,
    ),
    (
        "paper-mirror",
        "mlt --bidirectional 0.3 --estimator level0",
        0xd88a759d4bd3e6b6,
    ),
    (
        "paper-mirror",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x4bf53a75bd20ec8c,
    ),
    (
        "paper-mirror",
        "pssmlt --estimator combined",
        0x0497b8d119945cfb,
    ),
    (
        "paper-mirror",
        "mlt --estimator combined --large-step-probability 0.3",
        0x87ee98d536415962,
    ),
    (
        "paper-mirror",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0xd0df560473355f9c,
    ),
    (
        "paper-mirror",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x737bb575277028d3,
    ),
    ("reflector-room", "pt", 0x97b91da7fb029cb8),
    (
        "reflector-room",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xdd15e48414150a39,
    ),
    ("reflector-room", "pssmlt", 0x133508f1a7d23ad3),
    (
        "reflector-room",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xfeaf3819f0dca5aa,
    ),
    (
        "reflector-room",
        "mlt --space path --estimator level0",
        0x777cc82f49dff5fe,
    ),
    (
        "reflector-room",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xcfa7f4ce02c2c134,
    ),
    (
        "reflector-room",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xcf3c06978d60bb09,
    ),
    (
        "reflector-room",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x49e3a317888cb49d,
    ),
    (
        "reflector-room",
        "mlt --estimator level0",
        0x15255c465fae1bf6,
    ),
    (
        "reflector-room",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x2a6df4b57014e0bb,
    ),
    (
        "reflector-room",
        "remlt --estimator level0 --levels auto",
        0x0917a8c76202a2a4,
    ),
    (
        "reflector-room",
        "mlt --bidirectional 0.3 --estimator level0",
        0x19787c0c3ac00e3a,
    ),
    (
        "reflector-room",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x66db01b94f626242,
    ),
    (
        "reflector-room",
        "pssmlt --estimator combined",
        0xd2486bf0420f86d3,
    ),
    (
        "reflector-room",
        "mlt --estimator combined --large-step-probability 0.3",
        0x9288572c3cb813bd,
    ),
    (
        "reflector-room",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x8d3eac6a4b538ee0,
    ),
    (
        "reflector-room",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0xcb60cf97cb4d9ac2,
    ),
    ("sphere-caustics", "pt", 0x3d45bde8da261b33),
    (
        "sphere-caustics",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xd26af5a1b1213167,
    ),
    ("sphere-caustics", "pssmlt", 0x9cec1599cc173c29),
    (
        "sphere-caustics",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xa4bbf8f3bd6fca37,
    ),
    (
        "sphere-caustics",
        "mlt --space path --estimator level0",
        0x7375dc48e027c6bf,
    ),
    (
        "sphere-caustics",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xcc213cdb5e23a2e0,
    ),
    (
        "sphere-caustics",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xf4e8a4fcffa71014,
    ),
    (
        "sphere-caustics",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x32ed97c4b2d5297d,
    ),
    (
        "sphere-caustics",
        "mlt --estimator level0",
        0x1baff9062e15d369,
    ),
    (
        "sphere-caustics",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x6a60a7a613f26435,
    ),
    (
        "sphere-caustics",
        "remlt --estimator level0 --levels auto",
        0x8b692895b9e3159d,
    ),
    (
        "sphere-caustics",
        "mlt --bidirectional 0.3 --estimator level0",
        0xeaaeb685b902b5b2,
    ),
    (
        "sphere-caustics",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x8df0c61fa6ebd26f,
    ),
    (
        "sphere-caustics",
        "pssmlt --estimator combined",
        0x87b803fee52053cb,
    ),
    (
        "sphere-caustics",
        "mlt --estimator combined --large-step-probability 0.3",
        0xbdc5d48a3667912a,
    ),
    (
        "sphere-caustics",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x9da5dcdca27d4729,
    ),
    (
        "sphere-caustics",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x8e9f1818e2a8c48b,
    ),
    ("door-ajar", "pt", 0x46f0f78f4dc5c706),
    (
        "door-ajar",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0x9255e7da99f74160,
    ),
    ("door-ajar", "pssmlt", 0x3fc13ca07f9c199f),
    (
        "door-ajar",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0x10f3a7bab638301e,
    ),
    (
        "door-ajar",
        "mlt --space path --estimator level0",
        0x4aee687ab52331d5,
    ),
    (
        "door-ajar",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xa288850c681bf944,
    ),
    (
        "door-ajar",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0xe3e3a26cc9484b63,
    ),
    (
        "door-ajar",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x09964e9c6a9fe3dd,
    ),
    ("door-ajar", "mlt --estimator level0", 0xcb27c12da16c0862),
    (
        "door-ajar",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0x38016aaa17f60af9,
    ),
    (
        "door-ajar",
        "remlt --estimator level0 --levels auto",
        0xaeba96125aa52f32,
    ),
    (
        "door-ajar",
        "mlt --bidirectional 0.3 --estimator level0",
        0xf0df0b34aad54e99,
    ),
    (
        "door-ajar",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0xf787e0d47b7dd5d9,
    ),
    (
        "door-ajar",
        "pssmlt --estimator combined",
        0x008215cfc22a29f0,
    ),
    (
        "door-ajar",
        "mlt --estimator combined --large-step-probability 0.3",
        0x87506139e89b04c6,
    ),
    (
        "door-ajar",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0x0a8720df75f57d57,
    ),
    (
        "door-ajar",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0xfffd71f8b8170ffa,
    ),
    ("paper", "mlt", 0x84850551e25b7842),
    ("paper", "mlt --space path", 0x7cc83237bf4e51c4),
    ("paper", "remlt --levels auto", 0x5b00cada6675343f),
    (
        "paper",
        "remlt --space path --levels auto",
        0x5ac2dd5c62c0b0c8,
    ),
    ("cornell", "mlt", 0x4e0260bb169702cf),
    ("cornell", "mlt --space path", 0x1ae232921c8e1092),
    ("cornell", "remlt --levels auto", 0x4e4f9523c48c49fe),
    (
        "cornell",
        "remlt --space path --levels auto",
        0x6bf3ff247e71f8db,
    ),
    ("cornell-sphere", "mlt", 0x3eeaa0f1a194f071),
    ("cornell-sphere", "mlt --space path", 0xa695fc00ae9d07b8),
    ("cornell-sphere", "remlt --levels auto", 0xcd95619442125b5a),
    (
        "cornell-sphere",
        "remlt --space path --levels auto",
        0xcf1b3d173013b1eb,
    ),
    ("paper-small-light", "mlt", 0x0acaf5d623e96e00),
    ("paper-small-light", "mlt --space path", 0xe135edd5da0ecbd8),
    (
        "paper-small-light",
        "remlt --levels auto",
        0x616046289536be6f,
    ),
    (
        "paper-small-light",
        "remlt --space path --levels auto",
        0x703835d01510abb5,
    ),
    ("paper-mirror", "mlt", 0x6d84e40c58cb3755),
    ("paper-mirror", "mlt --space path", 0x43e7e032ecda81bb),
    ("paper-mirror", "remlt --levels auto", 0x57ab6dd70403a1de),
    (
        "paper-mirror",
        "remlt --space path --levels auto",
        0x9be6af52c304e3af,
    ),
    ("reflector-room", "mlt", 0x2e36d8a9a1c6cf04),
    ("reflector-room", "mlt --space path", 0x211def9e5a4d6d45),
    ("reflector-room", "remlt --levels auto", 0x36a742c0d998ada5),
    (
        "reflector-room",
        "remlt --space path --levels auto",
        0xaa0324884f15a7d8,
    ),
    ("sphere-caustics", "mlt", 0x6428b756b301e110),
    ("sphere-caustics", "mlt --space path", 0x52b2ae36abdd475e),
    ("sphere-caustics", "remlt --levels auto", 0x19ded38d3f638bbc),
    (
        "sphere-caustics",
        "remlt --space path --levels auto",
        0xb3f7be5deb24b0f2,
    ),
    ("door-ajar", "mlt", 0x87705192a3be212a),
    ("door-ajar", "mlt --space path", 0xa50e1a5830916609),
    ("door-ajar", "remlt --levels auto", 0x82612ed5cb5e2790),
    (
        "door-ajar",
        "remlt --space path --levels auto",
        0xd0331c747a586987,
    ),
    ("light-duct", "pt", 0x5553e193a36bac41),
    (
        "light-duct",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0",
        0xc5222e281e5102ad,
    ),
    ("light-duct", "pssmlt", 0xb6460d9c9aa5c532),
    (
        "light-duct",
        "mlt --space path --estimator level0",
        0xd2f39c3f42b8944a,
    ),
    (
        "light-duct",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto",
        0xee2d248e0ee26f13,
    ),
    (
        "light-duct",
        "mlt --space primary --light-tracing 0 --estimator level0",
        0x961b477ce4b5eb4b,
    ),
    ("light-duct", "mlt --estimator level0", 0x7cc4915413473a58),
    (
        "light-duct",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto",
        0xfdef9541a4e832c6,
    ),
    (
        "light-duct",
        "remlt --estimator level0 --levels auto",
        0xead0d4155c42b67e,
    ),
    (
        "light-duct",
        "mlt --bidirectional 0.3 --estimator level0",
        0xfd64877334963d8c,
    ),
    (
        "light-duct",
        "pssmlt --estimator combined",
        0xba34f3ef05632070,
    ),
    (
        "light-duct",
        "mlt --estimator combined --large-step-probability 0.3",
        0xf93680eff23956c2,
    ),
    (
        "light-duct",
        "mlt --space path --estimator combined --large-step-probability 0.3",
        0xc17b42356f38cb54,
    ),
    (
        "light-duct",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto",
        0x26478e06ba4a6d2a,
    ),
    ("light-duct", "mlt", 0x667b067163e4c31b),
    ("light-duct", "mlt --space path", 0xfcd29f45e1fe3b55),
    ("light-duct", "remlt --levels auto", 0xe003fbc76bc4aa23),
    (
        "light-duct",
        "remlt --space path --levels auto",
        0xaf9d7c3bc17d6db7,
    ),
    (
        "light-duct",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto",
        0xcc863521759f4c0e,
    ),
    (
        "light-duct",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto",
        0x8ac8de9bbba9a375,
    ),
    (
        "light-duct",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto",
        0x61405780a85503d7,
    ),
    ("paper", "remlt", 0xc54850250d4d7a29),
    ("paper", "remlt --space path", 0x0d4bff5dceb84b63),
    ("cornell", "remlt", 0x4e4f9523c48c49fe),
    ("cornell", "remlt --space path", 0x6bf3ff247e71f8db),
    ("cornell-sphere", "remlt", 0xcd95619442125b5a),
    ("cornell-sphere", "remlt --space path", 0xcf1b3d173013b1eb),
    ("paper-small-light", "remlt", 0x4c71cd221a073613),
    (
        "paper-small-light",
        "remlt --space path",
        0xf349210b9d1de5bd,
    ),
    ("paper-mirror", "remlt", 0x5013f7eaa24e6238),
    ("paper-mirror", "remlt --space path", 0x58fda61e3c1bb384),
    ("reflector-room", "remlt", 0xe66cfba8289a7fb8),
    ("reflector-room", "remlt --space path", 0x3e328b9368b50610),
    ("sphere-caustics", "remlt", 0xc29ab6ca4bc80e44),
    ("sphere-caustics", "remlt --space path", 0x260ea4394fe74ce4),
    ("door-ajar", "remlt", 0xadfdc0f1723c1a28),
    ("door-ajar", "remlt --space path", 0xba9d1f07f54eef63),
    ("light-duct", "remlt", 0xf6f203e634a35667),
    ("light-duct", "remlt --space path", 0xfd044ca9794b66b4),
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
