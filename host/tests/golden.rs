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

fn render_hash(scene: &str, method: &str) -> u64 {
    let dir = std::env::temp_dir().join(format!("tempera-golden-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!("{scene}-{method}.exr"));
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

/// (scene, method, hash of the image), recorded before issue 11's
/// restructuring. Path-space MLT and REMLT agree on `cornell`: without
/// glossy material the ladder has one level, and a one-level ensemble is
/// an MLT chain on the same stream.
const GOLDEN: &[(&str, &str, u64)] = &[
    ("paper", "pt", 0xe1a40ab6f6514885),
    ("paper", "mlt", 0xb134e30d6dbe96b0),
    ("paper", "pssmlt", 0xc8f7b0ac022ea17d),
    ("paper", "remlt", 0x94e7e36b7c5e118f),
    ("cornell", "pt", 0xe04ef7f5a6ca1091),
    ("cornell", "mlt", 0x0cdece969b4eb18d),
    ("cornell", "pssmlt", 0x87541e4f85607ae3),
    ("cornell", "remlt", 0x0cdece969b4eb18d),
    ("cornell-sphere", "pt", 0xad8deb19c9a382f3),
    ("cornell-sphere", "mlt", 0xda73e8c8a64c7887),
    ("cornell-sphere", "pssmlt", 0xa94bc99181ea1df3),
    ("cornell-sphere", "remlt", 0x8adfbdb6f7a4950d),
    ("paper-small-light", "pt", 0x86f97a9c1790ac3a),
    ("paper-small-light", "mlt", 0xe88ce82c7b22b427),
    ("paper-small-light", "pssmlt", 0x8c8f8e4589f471ea),
    ("paper-small-light", "remlt", 0x16fdbd22130e46e7),
    ("paper-mirror", "pt", 0x98b7e10c221328e4),
    ("paper-mirror", "mlt", 0x9c477f676b569d38),
    ("paper-mirror", "pssmlt", 0xb50c7435662ddcd1),
    ("paper-mirror", "remlt", 0xc8a6eed98c10bc7c),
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
    ] {
        for method in ["pt", "mlt", "pssmlt", "remlt"] {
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
