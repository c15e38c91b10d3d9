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
            "12000",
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
/// the same way forward and back.
/// Path-space MLT and REMLT agree on `cornell`: without
/// glossy material the ladder has one level, and a one-level ensemble is
/// an MLT chain on the same stream.
const GOLDEN: &[(&str, &str, u64)] = &[
    ("paper", "pt", 0xe1a40ab6f6514885),
    (
        "paper",
        "mlt --perturbation level-angle",
        0xa647db61d649207c,
    ),
    ("paper", "pssmlt", 0x7ca0021155341dc4),
    (
        "paper",
        "remlt --perturbation level-angle",
        0xa62e35e1536c0c79,
    ),
    ("paper", "mlt", 0x0814e0fb26607777),
    ("paper", "remlt", 0xf7f4b383dfb94170),
    ("cornell", "pt", 0xe04ef7f5a6ca1091),
    (
        "cornell",
        "mlt --perturbation level-angle",
        0x7d7c6142f4c14c16,
    ),
    ("cornell", "pssmlt", 0xf63be841053dfa10),
    (
        "cornell",
        "remlt --perturbation level-angle",
        0x7d7c6142f4c14c16,
    ),
    ("cornell", "mlt", 0xc25dee2c14d6940e),
    ("cornell", "remlt", 0xc25dee2c14d6940e),
    ("cornell-sphere", "pt", 0xad8deb19c9a382f3),
    (
        "cornell-sphere",
        "mlt --perturbation level-angle",
        0xa9d139b5fe87c385,
    ),
    ("cornell-sphere", "pssmlt", 0xc71703a518f41aff),
    (
        "cornell-sphere",
        "remlt --perturbation level-angle",
        0x3207fd9b2f969b12,
    ),
    ("cornell-sphere", "mlt", 0x3e9d122ef6d09b89),
    ("cornell-sphere", "remlt", 0xc4ceb23b9b4b4e65),
    ("paper-small-light", "pt", 0x86f97a9c1790ac3a),
    (
        "paper-small-light",
        "mlt --perturbation level-angle",
        0xe89311b83f0e309a,
    ),
    ("paper-small-light", "pssmlt", 0x24b9465a6ae5bf2b),
    (
        "paper-small-light",
        "remlt --perturbation level-angle",
        0xf4a14cb88b7ef3ac,
    ),
    ("paper-small-light", "mlt", 0x08aea38e6d426aa8),
    ("paper-small-light", "remlt", 0x8ff8f7cfa23ab74e),
    ("paper-mirror", "pt", 0x98b7e10c221328e4),
    (
        "paper-mirror",
        "mlt --perturbation level-angle",
        0x6e977a0f86559b1e,
    ),
    ("paper-mirror", "pssmlt", 0x8825639902d26295),
    (
        "paper-mirror",
        "remlt --perturbation level-angle",
        0xc38b8a48ce24f191,
    ),
    ("paper-mirror", "mlt", 0x2a234c8faf44cac9),
    ("paper-mirror", "remlt", 0x9042c3c88d2bf881),
    ("reflector-room", "pt", 0x2fc667d74d8890bf),
    (
        "reflector-room",
        "mlt --perturbation level-angle",
        0xb6b5c3f4f49857d0,
    ),
    ("reflector-room", "pssmlt", 0x124abfa4d6936047),
    (
        "reflector-room",
        "remlt --perturbation level-angle",
        0x6f78bcaf0f279300,
    ),
    ("reflector-room", "mlt", 0xd1a98ae0bedb13d9),
    ("reflector-room", "remlt", 0x8237a2f07e33e799),
    ("sphere-caustics", "pt", 0x45eacb82a2b7fca3),
    (
        "sphere-caustics",
        "mlt --perturbation level-angle",
        0x6ce60c132e5d9d6c,
    ),
    ("sphere-caustics", "pssmlt", 0xd11ca968295f5c13),
    (
        "sphere-caustics",
        "remlt --perturbation level-angle",
        0x4ba7592f601526fd,
    ),
    ("sphere-caustics", "mlt", 0x866ff968559e3314),
    ("sphere-caustics", "remlt", 0x937e07345ccb0ca3),
    ("door-ajar", "pt", 0x65ee338c99f72c0c),
    (
        "door-ajar",
        "mlt --perturbation level-angle",
        0x56e99d28ec6b82d8,
    ),
    ("door-ajar", "pssmlt", 0x98082e4024efd404),
    (
        "door-ajar",
        "remlt --perturbation level-angle",
        0x65a1603cdea3766a,
    ),
    ("door-ajar", "mlt", 0xd42eff90558fc0e9),
    ("door-ajar", "remlt", 0x286af1a17d2c8665),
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
    ] {
        for method in [
            "pt",
            "mlt --perturbation level-angle",
            "pssmlt",
            "remlt --perturbation level-angle",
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
