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
/// When the lobe choice became proportional to the lobes' largest channels
/// instead of their luminances (`Material::glossy_lobe_probability`), the
/// grey back wall's p_glossy (k_d 0.1, k_s 0.7) moved by one unit in the
/// last place (0.87499994 to 0.875; the spheres' and mirrors' kept theirs):
/// 154 rows of the seven scenes with that wall changed, `cornell` and
/// `cornell-sphere` (no such wall) kept theirs, and so did the path
/// tracer's and PSSMLT's on `light-duct` and `reflector-room` and
/// `light-duct`'s `remlt --space path`, whose 24×24 images the last place
/// did not reach.
/// The blended ladder's rows (`remlt --levels blend`, docs/method.md §18)
/// were added with it; every older row kept its hash (a relaxation that
/// does not blend evaluates every material as before, bit for bit).
/// Path-space MLT and REMLT agree on `cornell` at one level-0 move per
/// sweep, and so do their primary-space rows: without glossy material the
/// ladder has one level, and a one-level ensemble is an MLT chain on the
/// same stream.
/// When path moves (a tenth of the moves, every one reconnecting at the
/// first diffuse vertex) became the primary-space chains' default and
/// half the perturbations reconnecting the path-space chains'
/// (docs/method.md §21), every older mlt and remlt row was pinned with
/// `--path-moves 0` or `--reconnection 0` and kept its hash (a share of 0
/// draws no number), and the defaults' rows were added again. When every
/// path-space perturbation became a reconnecting one by default in path
/// space too, those rows were pinned with `--reconnection 0.5` and kept
/// their hashes, and the new defaults' rows were added.
/// When the bootstrap pool's level-0 paths joined the picture of the
/// estimators that splat their large steps as independent samples
/// (docs/method.md §23), every row of such an estimator was pinned with
/// `--bootstrap-samples discard` and kept its hash (discarded, the pool's
/// draws are not kept and the weights are the large steps' alone), and the
/// defaults' rows were added again.
/// When a chain step came to count as a tenth of a large step in the
/// primary-space chains' combined weights by default (docs/method.md §24),
/// every row those weights reach was pinned with `--chain-weight 1` and
/// kept its hash (1 is Kelemen's weights, the old default, bit for bit),
/// and the defaults' rows were added again.
/// Every remlt row with more than one level-0 move per sweep changed when
/// a mutation budget came to be split over the ensembles in whole sweeps
/// (host/src/render/metropolis/driver.rs, `run_chains`): each of the six
/// ensembles used to round its 384 moves up to 11 sweeps (396), and now
/// four run 11 and two run 10, the 2304 moves asked. The rows at one move
/// per sweep, and every other method's, kept their hashes.
const GOLDEN: &[(&str, &str, u64)] = &[
    ("paper", "pt", 0x6aaf175834d065e3),
    (
        "paper",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0x43d7c2700039d08a,
    ),
    ("paper", "pssmlt", 0xaccb7cb4c66e52ed),
    (
        "paper",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0x4275b3e6b3f3563e,
    ),
    (
        "paper",
        "mlt --space path --estimator level0 --reconnection 0",
        0x0be5da56ef8453b4,
    ),
    (
        "paper",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0x7ade1bf9e65a985f,
    ),
    (
        "paper",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0x1079e131cb8ee110,
    ),
    (
        "paper",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x78a01c8c3e105319,
    ),
    (
        "paper",
        "mlt --estimator level0 --path-moves 0",
        0x3a52356136158d94,
    ),
    (
        "paper",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0xc1bb88e94b0bdda8,
    ),
    (
        "paper",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0x2732733a094c7b9c,
    ),
    (
        "paper",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0xd7847503ad40368e,
    ),
    (
        "paper",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0x8e2a4e275ade11e7,
    ),
    (
        "paper",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0x17c8250df71ba70d,
    ),
    (
        "paper",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x5e1218e798d8142a,
    ),
    (
        "paper",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0x6f8139ba4fb88bb6,
    ),
    (
        "paper",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xa2d8e9fae60d8c64,
    ),
    (
        "paper",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x6575ece3bb3707a0,
    ),
    (
        "paper",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0x9e84e409861d8ad6,
    ),
    (
        "paper",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x8b7e4bde7324cfb9,
    ),
    (
        "paper",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0xac24fc2ba7a816ec,
    ),
    (
        "paper",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x9c53e8429800066b,
    ),
    (
        "paper",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x76628a8b2a4280fd,
    ),
    (
        "paper",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xdc91b75d114fa689,
    ),
    (
        "paper",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x939b80f80b5e3048,
    ),
    (
        "paper",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xf06187db685523ae,
    ),
    (
        "paper",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0x5f3bbf3f5d7dcabc,
    ),
    (
        "paper",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x0d49baee6c6814a0,
    ),
    (
        "paper",
        "mlt --space path --bootstrap-samples discard",
        0x12b1689ce96d1572,
    ),
    (
        "paper",
        "remlt --space path --bootstrap-samples discard",
        0x326c9c390988e98d,
    ),
    ("paper", "mlt --chain-weight 1", 0xffeb73b7a61cd2b5),
    ("paper", "mlt", 0x5b28f95fbcef8edc),
    ("paper", "remlt --chain-weight 1", 0xbc56aa7533972a44),
    ("paper", "remlt", 0x54eb788734dab511),
    ("paper", "mlt --space path", 0xc1c92c2ae1b240b1),
    ("paper", "remlt --space path", 0xa2f977c5b134aae8),
    ("cornell", "pt", 0x0e4f05c4cc16b163),
    (
        "cornell",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0xcbcb83afb8bf9aa0,
    ),
    ("cornell", "pssmlt", 0xa859cfbe74219721),
    (
        "cornell",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0xcbcb83afb8bf9aa0,
    ),
    (
        "cornell",
        "mlt --space path --estimator level0 --reconnection 0",
        0xf9f9ece7bba39812,
    ),
    (
        "cornell",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0xf9f9ece7bba39812,
    ),
    (
        "cornell",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0x70a3f5d1f723e299,
    ),
    (
        "cornell",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x70a3f5d1f723e299,
    ),
    (
        "cornell",
        "mlt --estimator level0 --path-moves 0",
        0x60845034c039f034,
    ),
    (
        "cornell",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0x60845034c039f034,
    ),
    (
        "cornell",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0xa1d05f2c5a7bf3b6,
    ),
    (
        "cornell",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0x32855f4b9042ec06,
    ),
    (
        "cornell",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0x093abd7adee808a8,
    ),
    (
        "cornell",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0xf48ed1ebad091be8,
    ),
    (
        "cornell",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x34282a2b2090dc0e,
    ),
    (
        "cornell",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0x175df7564beaba18,
    ),
    (
        "cornell",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x2126e30144cd7648,
    ),
    (
        "cornell",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x54837fb16e1fdc5e,
    ),
    (
        "cornell",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0xd762805e77a519bd,
    ),
    (
        "cornell",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xfcf9ed42ab5d6dfc,
    ),
    (
        "cornell",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0x9030ed1fc8a09769,
    ),
    (
        "cornell",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xfcf9ed42ab5d6dfc,
    ),
    (
        "cornell",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x9030ed1fc8a09769,
    ),
    (
        "cornell",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xfcf9ed42ab5d6dfc,
    ),
    (
        "cornell",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x3f518bb9dc216748,
    ),
    (
        "cornell",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x2beee84dd443bcd7,
    ),
    (
        "cornell",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0x06b87ea1f1bb4131,
    ),
    (
        "cornell",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xad9e6ab207b8e817,
    ),
    (
        "cornell",
        "mlt --space path --bootstrap-samples discard",
        0x757a519c163a38b6,
    ),
    (
        "cornell",
        "remlt --space path --bootstrap-samples discard",
        0x62e12964df032987,
    ),
    ("cornell", "mlt --chain-weight 1", 0x5c0f13da88ed1593),
    ("cornell", "mlt", 0xfa59c528fd134f2e),
    ("cornell", "remlt --chain-weight 1", 0xf2ef2c81b2a94152),
    ("cornell", "remlt", 0x3907336f09e1e2a8),
    ("cornell", "mlt --space path", 0xb0183f0bcbf7ea06),
    ("cornell", "remlt --space path", 0xcc5d6801f9796d11),
    ("cornell-sphere", "pt", 0x8a345894cc705664),
    (
        "cornell-sphere",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0x8e5f606478820d67,
    ),
    ("cornell-sphere", "pssmlt", 0xf3d63cb8eaa89406),
    (
        "cornell-sphere",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0x7cb057734c9c29d8,
    ),
    (
        "cornell-sphere",
        "mlt --space path --estimator level0 --reconnection 0",
        0x541e9f7c6b061584,
    ),
    (
        "cornell-sphere",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0x945a8e26a810296c,
    ),
    (
        "cornell-sphere",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0xec18664decea8d0d,
    ),
    (
        "cornell-sphere",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x4cc83ff77c7ac615,
    ),
    (
        "cornell-sphere",
        "mlt --estimator level0 --path-moves 0",
        0x735817a3b9d49ebd,
    ),
    (
        "cornell-sphere",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0xd0347445c78f6cdf,
    ),
    (
        "cornell-sphere",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0xe4497dc526304e82,
    ),
    (
        "cornell-sphere",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0x9684a267ccfda738,
    ),
    (
        "cornell-sphere",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0xda151c4e229e3b8d,
    ),
    (
        "cornell-sphere",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0x535542f6ee87081c,
    ),
    (
        "cornell-sphere",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x7bc704bcedc810c9,
    ),
    (
        "cornell-sphere",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0x3487fc85e119f8f7,
    ),
    (
        "cornell-sphere",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xde0102af95365d8c,
    ),
    (
        "cornell-sphere",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x9c1fe48b4e085a06,
    ),
    (
        "cornell-sphere",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0x23e5e61d7d2dd079,
    ),
    (
        "cornell-sphere",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x587bd87d07ef3912,
    ),
    (
        "cornell-sphere",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0x6fd9dfb2c586e4ae,
    ),
    (
        "cornell-sphere",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x587bd87d07ef3912,
    ),
    (
        "cornell-sphere",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x6fd9dfb2c586e4ae,
    ),
    (
        "cornell-sphere",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xaa6a0801f50ab3bd,
    ),
    (
        "cornell-sphere",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x99569386f8b255f9,
    ),
    (
        "cornell-sphere",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x27c4a69c5430395f,
    ),
    (
        "cornell-sphere",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0xee05742427a3d933,
    ),
    (
        "cornell-sphere",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x3189844badb0d6bc,
    ),
    (
        "cornell-sphere",
        "mlt --space path --bootstrap-samples discard",
        0xb812fe5fb4b3c8a8,
    ),
    (
        "cornell-sphere",
        "remlt --space path --bootstrap-samples discard",
        0x9e74cf23857a96d3,
    ),
    ("cornell-sphere", "mlt --chain-weight 1", 0x70c618087877c8a2),
    ("cornell-sphere", "mlt", 0xb2fa8b6afedad0f0),
    (
        "cornell-sphere",
        "remlt --chain-weight 1",
        0x720303fb8e30738b,
    ),
    ("cornell-sphere", "remlt", 0x7dbe56fff1f0fcc1),
    ("cornell-sphere", "mlt --space path", 0xa721f02a8e5c3aae),
    ("cornell-sphere", "remlt --space path", 0x90eeae5c39e7aa25),
    ("paper-small-light", "pt", 0xf3297a758f0c1a19),
    (
        "paper-small-light",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0x29135b7863a8cae6,
    ),
    ("paper-small-light", "pssmlt", 0x27e207c66101f1bb),
    (
        "paper-small-light",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0x6b9ae3a91df4a1e1,
    ),
    (
        "paper-small-light",
        "mlt --space path --estimator level0 --reconnection 0",
        0x49fc582ca14eb4f6,
    ),
    (
        "paper-small-light",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0x40a970b4ba89ed01,
    ),
    (
        "paper-small-light",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0x9d5b7b05fabb4e83,
    ),
    (
        "paper-small-light",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x9f9f52e56f8a69d4,
    ),
    (
        "paper-small-light",
        "mlt --estimator level0 --path-moves 0",
        0xe48518613ca86660,
    ),
    (
        "paper-small-light",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0xef20e08f1d41d91e,
    ),
    (
        "paper-small-light",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0x5fcc60e02a01f5f4,
    ),
    (
        "paper-small-light",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0xac5524508561086c,
    ),
    (
        "paper-small-light",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0x2f71063cf6b70e45,
    ),
    (
        "paper-small-light",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0x477ca5b7050f6082,
    ),
    (
        "paper-small-light",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xaa4124637337265c,
    ),
    (
        "paper-small-light",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0x63761c63c510a08b,
    ),
    (
        "paper-small-light",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xbc5ecdb99ef14342,
    ),
    (
        "paper-small-light",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x577fe2f2fa0751d5,
    ),
    (
        "paper-small-light",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0xc8a2af9f5270290f,
    ),
    (
        "paper-small-light",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x58e2c286a96b0dd7,
    ),
    (
        "paper-small-light",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0xfac5d3311f89188a,
    ),
    (
        "paper-small-light",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x449464b4e0667afc,
    ),
    (
        "paper-small-light",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x4ac20f311d148b85,
    ),
    (
        "paper-small-light",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xa9979b3cd02b7719,
    ),
    (
        "paper-small-light",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x9f3cea9eeb59deb6,
    ),
    (
        "paper-small-light",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x6b6bffabe2fe9644,
    ),
    (
        "paper-small-light",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0xf64593568c91b792,
    ),
    (
        "paper-small-light",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x8a01e9f0599bd710,
    ),
    (
        "paper-small-light",
        "mlt --space path --bootstrap-samples discard",
        0xf7009c16ba8ceeeb,
    ),
    (
        "paper-small-light",
        "remlt --space path --bootstrap-samples discard",
        0x1216ad86e544f70a,
    ),
    (
        "paper-small-light",
        "mlt --chain-weight 1",
        0x3e8e3e941c0f6351,
    ),
    ("paper-small-light", "mlt", 0x14c79f228e15725c),
    (
        "paper-small-light",
        "remlt --chain-weight 1",
        0x82b3cb547703ff81,
    ),
    ("paper-small-light", "remlt", 0xd993f7cfc7bd66b3),
    ("paper-small-light", "mlt --space path", 0x22a5bb6832c5dd95),
    (
        "paper-small-light",
        "remlt --space path",
        0x9511c042c8b47718,
    ),
    ("paper-mirror", "pt", 0xb4fecb7c16e17f14),
    (
        "paper-mirror",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0x8a876d2714501f74,
    ),
    ("paper-mirror", "pssmlt", 0xdbc06715e4f4a594),
    (
        "paper-mirror",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0x760722e757bd3d98,
    ),
    (
        "paper-mirror",
        "mlt --space path --estimator level0 --reconnection 0",
        0xc3f70cfe0d194627,
    ),
    (
        "paper-mirror",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0x35a3a161c2451f02,
    ),
    (
        "paper-mirror",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0xa1ca44c67e2dfcd2,
    ),
    (
        "paper-mirror",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x2bbafb99c1519482,
    ),
    (
        "paper-mirror",
        "mlt --estimator level0 --path-moves 0",
        0xd89301e4f8906b0f,
    ),
    (
        "paper-mirror",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0xee116e024775379d,
    ),
    (
        "paper-mirror",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0xcf7ddecbec790da1,
    ),
    (
        "paper-mirror",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0x06ea0d5d2aa9f083,
    ),
    (
        "paper-mirror",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0x3ed4331703af00a2,
    ),
    (
        "paper-mirror",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0x9bf4d7ca01b2e27f,
    ),
    (
        "paper-mirror",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x4ca3228d3a85cfb0,
    ),
    (
        "paper-mirror",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0x5c0d47f1dd3c95af,
    ),
    (
        "paper-mirror",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x737135cfbf63ae95,
    ),
    (
        "paper-mirror",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xfcacd217f6a78b3f,
    ),
    (
        "paper-mirror",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0xfd9505f03ddf5da2,
    ),
    (
        "paper-mirror",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x65345c3a205ede4a,
    ),
    (
        "paper-mirror",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0xbe175168ab48b76d,
    ),
    (
        "paper-mirror",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x746b40699fdad49a,
    ),
    (
        "paper-mirror",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0xe26ada2ea21f7d60,
    ),
    (
        "paper-mirror",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x2d74ac397e641842,
    ),
    (
        "paper-mirror",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x9de5c4422a31742c,
    ),
    (
        "paper-mirror",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xf5bee3b64c9dccd1,
    ),
    (
        "paper-mirror",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0x9b98548ca4eb14c8,
    ),
    (
        "paper-mirror",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xc9191ee3cc5e12be,
    ),
    (
        "paper-mirror",
        "mlt --space path --bootstrap-samples discard",
        0xe44b8b57ce5efabb,
    ),
    (
        "paper-mirror",
        "remlt --space path --bootstrap-samples discard",
        0x4310cdaf1f8f929b,
    ),
    ("paper-mirror", "mlt --chain-weight 1", 0xe8f8cbef448c4363),
    ("paper-mirror", "mlt", 0x4b039f6df2452961),
    ("paper-mirror", "remlt --chain-weight 1", 0x85ad6a11ad8bd2cd),
    ("paper-mirror", "remlt", 0xd456cd422db5327a),
    ("paper-mirror", "mlt --space path", 0x8add4aa8ec2ee436),
    ("paper-mirror", "remlt --space path", 0xb46c2ede3cbb6a84),
    ("reflector-room", "pt", 0x97b91da7fb029cb8),
    (
        "reflector-room",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0xdaef4161118021e5,
    ),
    ("reflector-room", "pssmlt", 0x133508f1a7d23ad3),
    (
        "reflector-room",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0xe366887ce0f17ca5,
    ),
    (
        "reflector-room",
        "mlt --space path --estimator level0 --reconnection 0",
        0x8a0ab36c035eee91,
    ),
    (
        "reflector-room",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0x49f0ea16335aecee,
    ),
    (
        "reflector-room",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0x3ea04bc13fb1defe,
    ),
    (
        "reflector-room",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x324f11b76fe29ba4,
    ),
    (
        "reflector-room",
        "mlt --estimator level0 --path-moves 0",
        0xd4d877042dbf53f6,
    ),
    (
        "reflector-room",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0x25bb174fe36e68f2,
    ),
    (
        "reflector-room",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0x9ab7d1a8397e3a26,
    ),
    (
        "reflector-room",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0xa05d1da3989c20e2,
    ),
    (
        "reflector-room",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0xd39cd6d059c59299,
    ),
    (
        "reflector-room",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0xd2486bf0420f86d3,
    ),
    (
        "reflector-room",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x4d115f1494eea934,
    ),
    (
        "reflector-room",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0xcddba397bb67b1f7,
    ),
    (
        "reflector-room",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xb47ff7c45184417a,
    ),
    (
        "reflector-room",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xde168820b6cbe1fb,
    ),
    (
        "reflector-room",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0xbe8db7cc19b5d5e9,
    ),
    (
        "reflector-room",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x47767d94816edf21,
    ),
    (
        "reflector-room",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0xc4d2608eca5db82c,
    ),
    (
        "reflector-room",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x04b48d26c8737c19,
    ),
    (
        "reflector-room",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x3a719516d1673928,
    ),
    (
        "reflector-room",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x2579295a604991e4,
    ),
    (
        "reflector-room",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x49b11ed67f276d33,
    ),
    (
        "reflector-room",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xe635047bdd8a2080,
    ),
    (
        "reflector-room",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0x76aa4d09f4e64c40,
    ),
    (
        "reflector-room",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x21d5bf4737e9de81,
    ),
    (
        "reflector-room",
        "mlt --space path --bootstrap-samples discard",
        0x28b83fd0402a47c1,
    ),
    (
        "reflector-room",
        "remlt --space path --bootstrap-samples discard",
        0xf45c87fa34765638,
    ),
    ("reflector-room", "mlt --chain-weight 1", 0x26121f15e9765f17),
    ("reflector-room", "mlt", 0x28f45cad77ea7d0f),
    (
        "reflector-room",
        "remlt --chain-weight 1",
        0x6517c2adf6b5e0d6,
    ),
    ("reflector-room", "remlt", 0xad0e7c023d1fc315),
    ("reflector-room", "mlt --space path", 0x4e271271a5df0116),
    ("reflector-room", "remlt --space path", 0x8ee458022f0004f4),
    ("sphere-caustics", "pt", 0x00afdd18072d6eb4),
    (
        "sphere-caustics",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0xb209261fcc183b2e,
    ),
    ("sphere-caustics", "pssmlt", 0x492cae2e6199a16e),
    (
        "sphere-caustics",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0xc9ff8193fe6c4516,
    ),
    (
        "sphere-caustics",
        "mlt --space path --estimator level0 --reconnection 0",
        0xbe3ff592dfb1eb13,
    ),
    (
        "sphere-caustics",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0xc1a189b1a6494d94,
    ),
    (
        "sphere-caustics",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0xfac9523b92a19888,
    ),
    (
        "sphere-caustics",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x7288258ba05b0e88,
    ),
    (
        "sphere-caustics",
        "mlt --estimator level0 --path-moves 0",
        0x5a884acae877a578,
    ),
    (
        "sphere-caustics",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0x594f7f15cecad6a1,
    ),
    (
        "sphere-caustics",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0x8aa36cd928e20d7b,
    ),
    (
        "sphere-caustics",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0x82ce59ec9b635f32,
    ),
    (
        "sphere-caustics",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0x5b873aa7289bf1fd,
    ),
    (
        "sphere-caustics",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0x80739c59496d834e,
    ),
    (
        "sphere-caustics",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xb77500c13298278e,
    ),
    (
        "sphere-caustics",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0xc9353c274a1a1607,
    ),
    (
        "sphere-caustics",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xb84b6fccacb09dc5,
    ),
    (
        "sphere-caustics",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x75fe356f6921afe6,
    ),
    (
        "sphere-caustics",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0x31b20b2586c383ac,
    ),
    (
        "sphere-caustics",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x49d14a4bc501f611,
    ),
    (
        "sphere-caustics",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0xb3f8b826f1270211,
    ),
    (
        "sphere-caustics",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x1da7666ff14fd4eb,
    ),
    (
        "sphere-caustics",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x2429915142f28859,
    ),
    (
        "sphere-caustics",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xa1a0b9693b0f5a21,
    ),
    (
        "sphere-caustics",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x52254d1836b7f2ff,
    ),
    (
        "sphere-caustics",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x0e1cfd21521d2bfd,
    ),
    (
        "sphere-caustics",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0x6e14d05f6accf705,
    ),
    (
        "sphere-caustics",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x6daa2a474ca383e8,
    ),
    (
        "sphere-caustics",
        "mlt --space path --bootstrap-samples discard",
        0x4dd3bb498f110c28,
    ),
    (
        "sphere-caustics",
        "remlt --space path --bootstrap-samples discard",
        0xb440e5b651db0b05,
    ),
    (
        "sphere-caustics",
        "mlt --chain-weight 1",
        0xa26837d132ce4058,
    ),
    ("sphere-caustics", "mlt", 0x6edb740bc7cb0c2a),
    (
        "sphere-caustics",
        "remlt --chain-weight 1",
        0x0c3b5f603169548f,
    ),
    ("sphere-caustics", "remlt", 0x2beb2d7b912a6d35),
    ("sphere-caustics", "mlt --space path", 0xd56838b7bf015d2a),
    ("sphere-caustics", "remlt --space path", 0xd3e07470fbf82962),
    ("door-ajar", "pt", 0x32e7c5a6a701316a),
    (
        "door-ajar",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0x1d3395c339c5d3e4,
    ),
    ("door-ajar", "pssmlt", 0x276b1a062650359f),
    (
        "door-ajar",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0xe8e281c39948d31c,
    ),
    (
        "door-ajar",
        "mlt --space path --estimator level0 --reconnection 0",
        0x7487260f4d9a18c4,
    ),
    (
        "door-ajar",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0xdb583e18ba7505cd,
    ),
    (
        "door-ajar",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0xfbe09c792d42e26d,
    ),
    (
        "door-ajar",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x35f9388a958cd226,
    ),
    (
        "door-ajar",
        "mlt --estimator level0 --path-moves 0",
        0x6d1aa3ceb725713f,
    ),
    (
        "door-ajar",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0xdbb79a65b6bace22,
    ),
    (
        "door-ajar",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0x16f0d5b0409715c1,
    ),
    (
        "door-ajar",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0x13e2d9fb0e1b3908,
    ),
    (
        "door-ajar",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0xbd8c3f8a1ae5d753,
    ),
    (
        "door-ajar",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0x26ca45b71559b93f,
    ),
    (
        "door-ajar",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xaead85236c60a114,
    ),
    (
        "door-ajar",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0x3c195f44aea28031,
    ),
    (
        "door-ajar",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xed242e3e2bc3c32d,
    ),
    (
        "door-ajar",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x8310f2d864d1a814,
    ),
    (
        "door-ajar",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0x75e0eaf78cd81a4f,
    ),
    (
        "door-ajar",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x642ae58abaeeff55,
    ),
    (
        "door-ajar",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0x35256cdef987a690,
    ),
    (
        "door-ajar",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x3d14d8eb1b843eb3,
    ),
    (
        "door-ajar",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x66e2477e24237a2c,
    ),
    (
        "door-ajar",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xbc4a552872af4bff,
    ),
    (
        "door-ajar",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x4291de0ccd154bae,
    ),
    (
        "door-ajar",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x36f0f0180f12b909,
    ),
    (
        "door-ajar",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0x508f1de108b8dba5,
    ),
    (
        "door-ajar",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0x82c1be4cd248b042,
    ),
    (
        "door-ajar",
        "mlt --space path --bootstrap-samples discard",
        0x1374a3660556d6d4,
    ),
    (
        "door-ajar",
        "remlt --space path --bootstrap-samples discard",
        0xf9dac2d4ba8bdf98,
    ),
    ("door-ajar", "mlt --chain-weight 1", 0x32839bfd5bd4a7a7),
    ("door-ajar", "mlt", 0x7051da168ae0c0ed),
    ("door-ajar", "remlt --chain-weight 1", 0xd65fe15385928d00),
    ("door-ajar", "remlt", 0xc2595b7035199cff),
    ("door-ajar", "mlt --space path", 0xf08950e43cb79750),
    ("door-ajar", "remlt --space path", 0xd545481d3960b0c1),
    ("light-duct", "pt", 0x5553e193a36bac41),
    (
        "light-duct",
        "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
        0xf2947d4fa58ef3dd,
    ),
    ("light-duct", "pssmlt", 0xb6460d9c9aa5c532),
    (
        "light-duct",
        "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
        0x120ddedb513f72ba,
    ),
    (
        "light-duct",
        "mlt --space path --estimator level0 --reconnection 0",
        0x033b19ea63707e95,
    ),
    (
        "light-duct",
        "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
        0x962100b43ab5c32c,
    ),
    (
        "light-duct",
        "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
        0x425a3a24518791ef,
    ),
    (
        "light-duct",
        "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
        0x3a2a21eb8e4605ad,
    ),
    (
        "light-duct",
        "mlt --estimator level0 --path-moves 0",
        0x1a0f7b01271038ab,
    ),
    (
        "light-duct",
        "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
        0xbe617a278e858f56,
    ),
    (
        "light-duct",
        "remlt --estimator level0 --levels auto --path-moves 0",
        0xe09a7f4701169cc0,
    ),
    (
        "light-duct",
        "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
        0x2f4211635c6a3a78,
    ),
    (
        "light-duct",
        "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
        0xf96127e1acde0442,
    ),
    (
        "light-duct",
        "pssmlt --estimator combined --bootstrap-samples discard",
        0xba34f3ef05632070,
    ),
    (
        "light-duct",
        "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xd99738fd23b35983,
    ),
    (
        "light-duct",
        "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
        0xfccb9e8bf18f9ee3,
    ),
    (
        "light-duct",
        "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x0b6ecfed625070d0,
    ),
    (
        "light-duct",
        "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x88405d8a31af4d31,
    ),
    (
        "light-duct",
        "mlt --space path --reconnection 0 --bootstrap-samples discard",
        0xb0f12935ff71b737,
    ),
    (
        "light-duct",
        "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x529ee9c885b67a5b,
    ),
    (
        "light-duct",
        "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
        0x0641545d6e370f52,
    ),
    (
        "light-duct",
        "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0x1b03403f6050c486,
    ),
    (
        "light-duct",
        "remlt --space path --reconnection 0 --bootstrap-samples discard",
        0x11daa88dd925b140,
    ),
    (
        "light-duct",
        "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
        0xc45640dceea092a3,
    ),
    (
        "light-duct",
        "mlt --bootstrap-samples discard --chain-weight 1",
        0x21be6811e220dbb5,
    ),
    (
        "light-duct",
        "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xe9c251d9e9fc4605,
    ),
    (
        "light-duct",
        "remlt --bootstrap-samples discard --chain-weight 1",
        0xba68c889c32b5c60,
    ),
    (
        "light-duct",
        "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
        0xe2edbdabf2b96cfe,
    ),
    (
        "light-duct",
        "mlt --space path --bootstrap-samples discard",
        0x886e052773113a93,
    ),
    (
        "light-duct",
        "remlt --space path --bootstrap-samples discard",
        0x257576a7eac1eecf,
    ),
    ("light-duct", "mlt --chain-weight 1", 0xe8307c1df9bce1d8),
    ("light-duct", "mlt", 0x66a79dcc3aaade31),
    ("light-duct", "remlt --chain-weight 1", 0x8e0b2aae39297f0a),
    ("light-duct", "remlt", 0xbdd9750ba71691fb),
    ("light-duct", "mlt --space path", 0xaff80c953b6715fc),
    ("light-duct", "remlt --space path", 0x4d7907916ae48e15),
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
            "mlt --space path --perturbation level-angle --light-tracing 0 --estimator level0 --reconnection 0",
            "pssmlt",
            "remlt --space path --level0-moves 1 --perturbation level-angle --light-tracing 0 --estimator level0 --levels auto --reconnection 0",
            "mlt --space path --estimator level0 --reconnection 0",
            "remlt --space path --level0-moves 1 --estimator level0 --levels auto --reconnection 0",
            "mlt --space primary --light-tracing 0 --estimator level0 --path-moves 0",
            "remlt --space primary --level0-moves 1 --light-tracing 0 --estimator level0 --levels auto --path-moves 0",
            "mlt --estimator level0 --path-moves 0",
            "remlt --space primary --level0-moves 1 --estimator level0 --levels auto --path-moves 0",
            "remlt --estimator level0 --levels auto --path-moves 0",
            "mlt --bidirectional 0.3 --estimator level0 --path-moves 0",
            "remlt --bidirectional 0.3 --estimator level0 --levels auto --path-moves 0",
            "pssmlt --estimator combined --bootstrap-samples discard",
            "mlt --estimator combined --large-step-probability 0.3 --path-moves 0 --bootstrap-samples discard --chain-weight 1",
            "mlt --space path --estimator combined --large-step-probability 0.3 --reconnection 0 --bootstrap-samples discard",
            "remlt --estimator combined --large-step-probability 0.3 --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
            "mlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
            "mlt --space path --reconnection 0 --bootstrap-samples discard",
            "remlt --levels auto --path-moves 0 --bootstrap-samples discard --chain-weight 1",
            "remlt --space path --levels auto --reconnection 0 --bootstrap-samples discard",
            "remlt --path-moves 0 --bootstrap-samples discard --chain-weight 1",
            "remlt --space path --reconnection 0 --bootstrap-samples discard",
            "remlt --levels blend --path-moves 0 --bootstrap-samples discard --chain-weight 1",
            "mlt --bootstrap-samples discard --chain-weight 1",
            "mlt --space path --reconnection 0.5 --bootstrap-samples discard",
            "remlt --bootstrap-samples discard --chain-weight 1",
            "remlt --space path --reconnection 0.5 --bootstrap-samples discard",
            "mlt --space path --bootstrap-samples discard",
            "remlt --space path --bootstrap-samples discard",
            "mlt --chain-weight 1",
            "remlt --chain-weight 1",
            "mlt --space path",
            "remlt --space path",
            "mlt",
            "remlt",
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
