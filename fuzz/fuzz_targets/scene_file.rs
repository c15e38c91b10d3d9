//! `scene_file`: the scene loader and the OBJ parser on arbitrary input.
//!
//! Three modes, picked by the input:
//! * raw bytes (lossily decoded as UTF-8) into `load_scene_str`;
//! * structured mutations (numbers replaced by extreme values, strings
//!   replaced, lines deleted, duplicated, swapped, inserted, truncation) of a
//!   valid scene: the shipped `scenes/*.toml` and one with a triangle and a
//!   mesh shape;
//! * raw bytes into `tempera::scene::obj::parse_obj`, with an arbitrary
//!   triangle budget.
//!
//! Every outcome must be an error or a scene, never a panic; memory stays
//! within libFuzzer's limits (-rss_limit_mb, -malloc_limit_mb, 2 GiB by
//! default) because the loader has size caps. A loaded scene must satisfy
//! what the loader promises the kernel: finite coordinates within
//! ±`MAX_COORDINATE`, no degenerate triangle, radii and glossiness in range,
//! k_d + k_s ≤ 1, an emitter in use, valid material indices.
//!
//! Mesh shapes read files: the scene path given to the loader lies in a
//! private temporary directory holding one small `mesh.obj`, and inputs
//! whose TOML contains a string with `/` or `\` (a path that could leave
//! that directory) are skipped, so a run never reads anything else.
#![no_main]

use std::path::PathBuf;
use std::sync::OnceLock;

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use tempera::scene::SceneDescription;
use tempera::scene::load::{
    MAX_COORDINATE, MAX_GLOSSINESS, MAX_TRIANGLES, MIN_GLOSSINESS, MIN_RADIUS, load_scene_str,
};
use tempera::scene::obj::parse_obj;
use toml::de::{DeTable, DeValue};

const PAPER: &str = include_str!("../../scenes/paper.toml");
const CORNELL: &str = include_str!("../../scenes/cornell.toml");
const CORNELL_SPHERE: &str = include_str!("../../scenes/cornell-sphere.toml");
/// A triangle, a mesh (with scale and translate) and the other shape types.
const MESH_SCENE: &str = r#"[camera]
position = [0.0, 1.0, 6.8]
look_at = [0.0, 1.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 19.5
resolution = [64, 48]

[materials.white]
diffuse = [0.725, 0.71, 0.68]
glossiness = 3

[materials.mirror]
diffuse = 0.0
specular = 1.0
glossiness = 1e6

[materials.light]
emission = [17.0, 12.0, 4.0]

[[shape]]
type = "mesh"
material = "mirror"
file = "mesh.obj"
scale = [0.5, -0.5, 0.5]
translate = [0.0, 1.0, 0.0]

[[shape]]
type = "triangle"
material = "white"
vertices = [[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 2.0, -1.0]]

[[shape]]
type = "sphere"
material = "white"
center = [0.5, 0.45, 0.1]
radius = 0.45

[[shape]]
type = "quad"
material = "light"
corner = [-0.24, 1.98, -0.22]
edge_u = [0.47, 0.0, 0.0]
edge_v = [0.0, 0.0, 0.38]
"#;

const MESH_OBJ: &str = "# a tetrahedron and a degenerate face\n\
v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1 1.0\nv 2 0 0 0.5 0.5 0.5\n\
vn 0 0 1\nvt 0 0\n\
f 1 3 2\nf 1/1 2/1 4/1\nf 1//1 4//1 3//1\nf -4 -3 -2 -1\nf 1 2 5\n";

const BASES: [&str; 4] = [PAPER, CORNELL, CORNELL_SPHERE, MESH_SCENE];

/// Mutations stop once the text is this long.
const MAX_MUTATED_BYTES: usize = 64 << 10;

/// The private directory with `mesh.obj`, and the scene path in it.
fn scene_path() -> &'static PathBuf {
    static PATH: OnceLock<PathBuf> = OnceLock::new();
    PATH.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("tempera-fuzz-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temporary directory");
        std::fs::write(dir.join("mesh.obj"), MESH_OBJ).expect("mesh.obj");
        let path = dir.join("scene.toml");
        // The structured mode must start from valid scenes.
        for base in BASES {
            let desc = load_scene_str(base, &path).expect("a base scene does not load");
            check_scene(&desc);
        }
        path
    })
}

#[derive(Arbitrary, Debug)]
enum Number {
    Float(f64),
    Int(i64),
    /// Index into `SPECIAL_NUMBERS`.
    Special(u8),
}

const SPECIAL_NUMBERS: [&str; 24] = [
    "nan",
    "inf",
    "-inf",
    "+inf",
    "0",
    "-0.0",
    "1e39",
    "-1e39",
    "3.4028235e38",
    "1e-46",
    "1e-9",
    "9.99e-10",
    "1e9",
    "1.0000001e9",
    "1e6",
    "1000001.0",
    "0.01",
    "0.0099",
    "1e308",
    "0x7fffffff",
    "9223372036854775807",
    "-9223372036854775808",
    "1_000",
    "16385",
];

#[derive(Arbitrary, Debug)]
enum Mutation<'a> {
    /// Replace the k-th number of the text.
    Number {
        index: u16,
        value: Number,
    },
    /// Replace the k-th string's content (a short one).
    String {
        index: u8,
        value: &'a [u8],
    },
    DeleteLine {
        line: u8,
    },
    DuplicateLine {
        line: u8,
        times: u8,
    },
    SwapLines {
        a: u8,
        b: u8,
    },
    InsertLine {
        line: u8,
        text: &'a [u8],
    },
    /// Insert one of the scene format's keys with a value.
    InsertKey {
        line: u8,
        key: u8,
        value: Number,
    },
    Truncate {
        at: u16,
    },
}

const KEYS: [&str; 20] = [
    "position",
    "look_at",
    "up",
    "fov_y",
    "resolution",
    "diffuse",
    "specular",
    "glossiness",
    "emission",
    "type",
    "material",
    "corner",
    "edge_u",
    "edge_v",
    "center",
    "radius",
    "vertices",
    "file",
    "scale",
    "translate",
];

#[derive(Arbitrary, Debug)]
enum Input<'a> {
    /// Raw bytes: `&[u8]` takes the rest of the input as is (a `Vec<u8>`
    /// would interleave a continuation flag with every byte).
    Raw(&'a [u8]),
    Mutated {
        base: u8,
        mutations: Vec<Mutation<'a>>,
    },
    Obj {
        budget: u32,
        bytes: &'a [u8],
    },
}

/// Byte ranges `(start, end)` in a text.
type Spans = Vec<(usize, usize)>;

/// Byte ranges of the number tokens and of the string contents of a TOML
/// text (a rough lexer, good enough to aim mutations).
fn tokens(text: &str) -> (Spans, Spans) {
    let b = text.as_bytes();
    let (mut numbers, mut strings) = (Vec::new(), Vec::new());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                let start = i + 1;
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += 1;
                }
                strings.push((start, i));
                i += 1;
            }
            c if c.is_ascii_digit()
                || ((c == b'-' || c == b'+')
                    && b.get(i + 1).is_some_and(|d| d.is_ascii_digit())) =>
            {
                let start = i;
                i += 1;
                while i < b.len()
                    && (b[i].is_ascii_alphanumeric() || matches!(b[i], b'.' | b'_' | b'+' | b'-'))
                {
                    i += 1;
                }
                numbers.push((start, i));
            }
            _ => i += 1,
        }
    }
    (numbers, strings)
}

fn number_text(n: &Number) -> String {
    match n {
        Number::Float(x) => format!("{x:?}"),
        Number::Int(i) => i.to_string(),
        Number::Special(k) => SPECIAL_NUMBERS[*k as usize % SPECIAL_NUMBERS.len()].to_string(),
    }
}

fn mutate(base: &str, mutations: &[Mutation<'_>]) -> String {
    let mut text = base.to_string();
    for m in mutations.iter().take(16) {
        // A harness limit, not the loader's (1 MiB): duplicating a long
        // line 16 times over would grow the text exponentially.
        if text.len() > MAX_MUTATED_BYTES {
            break;
        }
        let lines: Vec<&str> = text.split_inclusive('\n').collect();
        let pick = |k: u8| k as usize % lines.len().max(1);
        text = match m {
            Mutation::Number { index, value } => {
                let (numbers, _) = tokens(&text);
                if numbers.is_empty() {
                    continue;
                }
                let (s, e) = numbers[*index as usize % numbers.len()];
                format!("{}{}{}", &text[..s], number_text(value), &text[e..])
            }
            Mutation::String { index, value } => {
                let (_, strings) = tokens(&text);
                if strings.is_empty() {
                    continue;
                }
                let (s, e) = strings[*index as usize % strings.len()];
                let v: String = String::from_utf8_lossy(&value[..value.len().min(32)])
                    .chars()
                    .filter(|c| *c != '"' && *c != '\n')
                    .collect();
                format!("{}{}{}", &text[..s], v, &text[e.min(text.len())..])
            }
            Mutation::DeleteLine { line } => {
                let k = pick(*line);
                lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| *i != k)
                    .map(|(_, l)| *l)
                    .collect()
            }
            Mutation::DuplicateLine { line, times } => {
                let k = pick(*line);
                let mut out = String::new();
                for (i, l) in lines.iter().enumerate() {
                    out.push_str(l);
                    if i == k {
                        for _ in 0..*times % 8 {
                            out.push_str(l);
                        }
                    }
                }
                out
            }
            Mutation::SwapLines { a, b } => {
                let mut v = lines.clone();
                if !v.is_empty() {
                    let (a, b) = (pick(*a), pick(*b));
                    v.swap(a, b);
                }
                v.concat()
            }
            Mutation::InsertLine { line, text: t } => {
                let k = pick(*line);
                let ins = String::from_utf8_lossy(&t[..t.len().min(64)]).into_owned();
                let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                v.insert(k.min(v.len()), format!("{ins}\n"));
                v.concat()
            }
            Mutation::InsertKey { line, key, value } => {
                let k = pick(*line);
                let key = KEYS[*key as usize % KEYS.len()];
                let mut v: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
                let n = number_text(value);
                let value = if key.len().is_multiple_of(2) {
                    format!("[{n}, {n}, {n}]")
                } else {
                    n
                };
                v.insert(k.min(v.len()), format!("{key} = {value}\n"));
                v.concat()
            }
            Mutation::Truncate { at } => {
                let mut at = (*at as usize).min(text.len());
                while !text.is_char_boundary(at) {
                    at -= 1;
                }
                text[..at].to_string()
            }
        };
    }
    text
}

/// True when some string value or key of the TOML document could name a
/// file outside the private directory.
fn names_a_path(text: &str) -> bool {
    fn value(v: &DeValue<'_>) -> bool {
        match v {
            DeValue::String(s) => s.contains('/') || s.contains('\\'),
            DeValue::Array(a) => a.iter().any(|x| value(x.get_ref())),
            DeValue::Table(t) => table(t),
            _ => false,
        }
    }
    fn table(t: &DeTable<'_>) -> bool {
        t.iter().any(|(_, v)| value(v.get_ref()))
    }
    match DeTable::parse(text) {
        Ok(root) => table(root.get_ref()),
        Err(_) => false, // the loader will refuse it before reading anything
    }
}

/// What a loaded scene promises the kernel.
fn check_scene(desc: &SceneDescription) {
    for m in &desc.materials {
        let m = &m.material;
        for c in [m.diffuse, m.specular, m.emission] {
            assert!(
                c.is_finite() && c.min_element() >= 0.0,
                "material colour {c}"
            );
        }
        assert!(
            (m.diffuse + m.specular).max_element() <= 1.0 + 1e-5,
            "k_d + k_s > 1: {m:?}"
        );
        if m.has_glossy_lobe() {
            assert!(
                (MIN_GLOSSINESS..=MAX_GLOSSINESS).contains(&m.glossiness),
                "glossiness {} out of range",
                m.glossiness
            );
        }
    }
    let nm = desc.materials.len() as u32;
    let mut emitter = false;
    for s in &desc.spheres {
        assert!(s.material < nm);
        assert!(s.center.is_finite() && s.center.abs().max_element() <= MAX_COORDINATE);
        assert!(
            (MIN_RADIUS..=MAX_COORDINATE).contains(&s.radius),
            "radius {}",
            s.radius
        );
        emitter |= desc.materials[s.material as usize].material.is_emissive();
    }
    assert!(desc.triangles.len() <= MAX_TRIANGLES);
    for t in &desc.triangles {
        assert!(t.material < nm);
        for v in t.vertices {
            assert!(
                v.is_finite() && v.abs().max_element() <= MAX_COORDINATE,
                "vertex {v}"
            );
        }
        let [a, b, c] = t.vertices.map(|p| p.as_dvec3());
        assert!(
            (b - a).cross(c - a).length() > 0.0,
            "degenerate triangle {:?}",
            t.vertices
        );
        emitter |= desc.materials[t.material as usize].material.is_emissive();
    }
    assert!(emitter, "a scene without a used emitter was accepted");
    if let Some(n) = desc.max_glossiness() {
        assert!((MIN_GLOSSINESS..=MAX_GLOSSINESS).contains(&n));
    }
}

fn load(text: &str) {
    if names_a_path(text) {
        return;
    }
    if let Ok(desc) = load_scene_str(text, scene_path()) {
        check_scene(&desc);
    }
}

fuzz_target!(|input: Input<'_>| {
    match input {
        Input::Raw(bytes) => load(&String::from_utf8_lossy(bytes)),
        Input::Mutated { base, mutations } => {
            let text = mutate(BASES[base as usize % BASES.len()], &mutations);
            load(&text);
        }
        Input::Obj { budget, bytes } => {
            let text = String::from_utf8_lossy(bytes);
            let budget = budget as usize % (1 << 20);
            if let Ok(mesh) = parse_obj(&text, budget) {
                assert!(mesh.triangles.len() <= budget, "triangle budget exceeded");
                for t in &mesh.triangles {
                    for i in t.indices {
                        assert!(
                            (i as usize) < mesh.positions.len(),
                            "index {i} out of range"
                        );
                    }
                    assert!(t.line >= 1);
                }
                for p in &mesh.positions {
                    assert!(p.is_finite(), "vertex {p} not finite");
                }
            }
        }
    }
});
