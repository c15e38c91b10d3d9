//! Scene files (docs/scene-format.md): TOML with a camera, named materials
//! and a list of shapes, turned into a [`SceneDescription`].
//!
//! The loader walks toml's spanned document tree itself rather than going
//! through serde, so that every error can name the file, the line and column
//! and the key or value at fault. A scene that could not render correctly is
//! refused; findings that do not affect the image (a degenerate triangle in a
//! mesh, an unused material) become [`SceneDescription::warnings`].

use super::obj::{ObjError, parse_obj};
use super::{NamedMaterial, SceneDescription, Sphere, Triangle};
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::fmt;
use std::io::Read;
use std::ops::Range;
use std::path::{Path, PathBuf};
use tempera_kernel::{Camera, Error as KernelError, Material};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

/// Largest scene file accepted, in bytes. Parsing keeps the whole TOML
/// document tree, with a span for every value, about 40 bytes of memory
/// per byte of text (a 2 MB file of triangle shapes peaked at 77 MB, a
/// 15 MB one was killed at 821 MB); 1 MiB (some 7 000 triangle shapes)
/// keeps that near 40 MB. Big meshes belong in OBJ files, which are read
/// line by line into compact arrays.
pub const MAX_SCENE_BYTES: u64 = 1 << 20;
/// What to do about a scene file over the limit.
const SCENE_SIZE_HINT: &str = "big meshes belong in OBJ files (a `type = \"mesh\"` shape, up to 256 MiB; see docs/scene-format.md)";
/// Largest OBJ file accepted, in bytes.
pub const MAX_OBJ_BYTES: u64 = 256 << 20;
/// Most triangles in one scene (quads count two, meshes after triangulation).
pub const MAX_TRIANGLES: usize = 1 << 24;
/// Largest image side, in pixels.
pub const MAX_RESOLUTION: u32 = 16384;
/// Most pixels in an image.
pub const MAX_PIXELS: u64 = 1 << 28;
/// Bound on every coordinate, scale factor and radius, so that the kernel's
/// f32 products (squared distances, areas) stay finite.
pub const MAX_COORDINATE: f32 = 1e9;
/// Smallest sphere radius (a smaller one's area underflows in f32).
pub const MIN_RADIUS: f32 = 1e-9;
/// Range of Beckmann glossiness `n` over which the kernel's sampling and
/// evaluation are accurate.
pub const MIN_GLOSSINESS: f32 = 1e-2;
pub const MAX_GLOSSINESS: f32 = 1e6;
/// Degenerate triangles listed one by one per mesh before being summarized.
const LISTED_DEGENERATE: usize = 10;
/// Slack on `diffuse + specular <= 1` for decimal rounding.
const ENERGY_TOLERANCE: f64 = 1e-6;

/// Why a scene could not be loaded: the file at fault (the scene file or an
/// OBJ it references), 1-based line and column, and what is wrong. `line`
/// is 0 when the error concerns the whole file (it could not be read);
/// `column` is 0 when unknown.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneError {
    pub file: PathBuf,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

impl fmt::Display for SceneError {
    /// `FILE:LINE:COL: message` (`FILE:LINE: message` without a column,
    /// `FILE: message` without a line).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if self.line > 0 {
            write!(f, ":{}", self.line)?;
            if self.column > 0 {
                write!(f, ":{}", self.column)?;
            }
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}

/// Reads and loads a scene file.
pub fn load_scene_file(path: &Path) -> Result<SceneDescription, SceneError> {
    let whole_file = |message| SceneError {
        file: path.to_path_buf(),
        line: 0,
        column: 0,
        message,
    };
    let bytes = read_limited(path, MAX_SCENE_BYTES, "scene file", Some(SCENE_SIZE_HINT))
        .map_err(whole_file)?;
    let text = decode_utf8(&bytes).map_err(|(line, column)| SceneError {
        file: path.to_path_buf(),
        line,
        column,
        message: "the scene file is not valid UTF-8 text".into(),
    })?;
    load_scene_str(text, path)
}

/// Loads a scene from its text. `path` is used for error messages and to
/// resolve OBJ paths relative to the scene file's directory.
pub fn load_scene_str(text: &str, path: &Path) -> Result<SceneDescription, SceneError> {
    let mut loader = Loader {
        file: path,
        text,
        warnings: Vec::new(),
        triangle_budget: MAX_TRIANGLES,
    };
    if text.len() as u64 > MAX_SCENE_BYTES {
        return Err(SceneError {
            file: path.to_path_buf(),
            line: 0,
            column: 0,
            message: format!(
                "the scene text is larger than the {} MiB limit: {SCENE_SIZE_HINT}",
                MAX_SCENE_BYTES >> 20
            ),
        });
    }
    let root = DeTable::parse(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let mut message = format!("TOML syntax error: {}", e.message().trim_end());
        // Name the text at fault when the message does not already quote it.
        if let Some(snippet) = text.get(span.clone())
            && !message.contains('`')
            && (1..=40).contains(&snippet.len())
            && !snippet.contains('\n')
        {
            message.push_str(&format!(" `{snippet}`"));
        }
        loader.error(span, message)
    })?;
    loader.scene(&root)
}

/// The scenes shipped in `scenes/`, built into the binary so that the
/// command line and the benchmarks work from any directory: the paper's
/// scene and its variants, three scenes built to be hard for a path
/// tracer (light reaching the room only through a glossy reflector, caustics
/// of a small light in mirror balls, light through a door ajar) and a
/// Cornell box to compare with other renderers; each file's header says
/// which light paths it tests, docs/scene-format.md lists them.
pub const BUILTIN_SCENES: [(&str, &str); 10] = [
    ("paper", include_str!("../../../scenes/paper.toml")),
    ("cornell", include_str!("../../../scenes/cornell.toml")),
    (
        "cornell-sphere",
        include_str!("../../../scenes/cornell-sphere.toml"),
    ),
    (
        "paper-small-light",
        include_str!("../../../scenes/paper-small-light.toml"),
    ),
    (
        "paper-mirror",
        include_str!("../../../scenes/paper-mirror.toml"),
    ),
    (
        "reflector-room",
        include_str!("../../../scenes/reflector-room.toml"),
    ),
    (
        "sphere-caustics",
        include_str!("../../../scenes/sphere-caustics.toml"),
    ),
    ("door-ajar", include_str!("../../../scenes/door-ajar.toml")),
    (
        "light-duct",
        include_str!("../../../scenes/light-duct.toml"),
    ),
    (
        "anchor-cornell",
        include_str!("../../../scenes/anchor-cornell.toml"),
    ),
];

/// A built-in scene by name (any of [`BUILTIN_SCENES`]), or
/// `None` for an unknown name.
pub fn builtin_scene(name: &str) -> Option<Result<SceneDescription, SceneError>> {
    let (name, text) = BUILTIN_SCENES.iter().find(|(n, _)| *n == name)?;
    Some(load_scene_str(
        text,
        Path::new(&format!("<built-in {name}.toml>")),
    ))
}

/// A scene named on the command line: the file at `arg` when there is one,
/// else the built-in scene of that name (`paper`, `cornell`, …). A file wins
/// so that a scene file called `paper` in the working directory is never
/// shadowed; when neither exists, the file's error names the built-ins.
pub fn load_scene(arg: &str) -> Result<SceneDescription, SceneError> {
    let path = Path::new(arg);
    if !path.exists()
        && let Some(builtin) = builtin_scene(arg)
    {
        return builtin;
    }
    load_scene_file(path).map_err(|mut e| {
        if !path.exists() {
            let names: Vec<&str> = BUILTIN_SCENES.iter().map(|(n, _)| *n).collect();
            e.message = format!(
                "{} (not a built-in scene either; those are: {})",
                e.message,
                names.join(", ")
            );
        }
        e
    })
}

/// The paper's scene (`scenes/paper.toml`, built into the binary).
pub fn default_scene() -> Result<SceneDescription, SceneError> {
    builtin_scene("paper").expect("the paper's scene is built in")
}

type Value<'i> = Spanned<DeValue<'i>>;

/// A TOML table being read, with what to call it in messages.
struct Table<'a, 'i> {
    map: &'a DeTable<'i>,
    span: Range<usize>,
    /// e.g. "camera", "material `white`", "shape 3 (sphere)".
    context: String,
}

impl<'a, 'i> Table<'a, 'i> {
    fn get(&self, key: &str) -> Option<&'a Value<'i>> {
        self.map.get(key)
    }
}

/// A material, its name and the span of the name.
type ParsedMaterial = (String, Material, Range<usize>);

struct Loader<'t> {
    file: &'t Path,
    text: &'t str,
    warnings: Vec<String>,
    triangle_budget: usize,
}

/// The triangles one shape contributes, before degeneracy checks.
struct Candidate {
    vertices: [Vec3; 3],
    /// For mesh triangles: the line and column of the `f` statement in the
    /// OBJ file (warnings name them).
    line: usize,
    column: usize,
}

impl Loader<'_> {
    fn error(&self, span: Range<usize>, message: impl Into<String>) -> SceneError {
        let (line, column) = line_column(self.text, span.start);
        SceneError {
            file: self.file.to_path_buf(),
            line,
            column,
            message: message.into(),
        }
    }

    fn warn(&mut self, span: Range<usize>, message: impl fmt::Display) {
        let (line, column) = line_column(self.text, span.start);
        self.warnings.push(format!(
            "{}:{line}:{column}: warning: {message}",
            self.file.display()
        ));
    }

    /// "file:line" of a span, for messages that point back at the scene.
    fn here(&self, span: Range<usize>) -> String {
        let (line, _) = line_column(self.text, span.start);
        format!("{}:{line}", self.file.display())
    }

    fn scene(&mut self, root: &Spanned<DeTable<'_>>) -> Result<SceneDescription, SceneError> {
        let top = Table {
            map: root.get_ref(),
            span: 0..0,
            context: "scene".into(),
        };
        self.check_keys(&top, &["camera", "materials", "shape"])?;

        let camera = self.required(&top, "camera")?;
        let camera = self.table(camera, "camera".into(), "[camera]")?;
        let camera = self.camera(&camera)?;

        let materials_value = self.required(&top, "materials")?;
        let materials_table = self.table(materials_value, "materials".into(), "[materials]")?;
        let materials = self.materials(&materials_table)?;
        let mut names: HashMap<&str, u32> = HashMap::new();
        for (index, (name, _, _)) in materials.iter().enumerate() {
            names.insert(name.as_str(), index as u32);
        }

        let shapes: &[Value<'_>] = match top.get("shape") {
            None => &[],
            Some(value) => match value.get_ref() {
                DeValue::Array(array) => array,
                other => {
                    return Err(self.error(
                        value.span(),
                        format!(
                            "`shape` must be an array of tables (write each shape as [[shape]]), found {}",
                            describe(other)
                        ),
                    ));
                }
            },
        };
        let mut spheres = Vec::new();
        let mut triangles = Vec::new();
        for (index, shape) in shapes.iter().enumerate() {
            self.shape(index + 1, shape, &names, &mut spheres, &mut triangles)?;
        }

        let mut used = vec![false; materials.len()];
        for m in spheres
            .iter()
            .map(|s: &Sphere| s.material)
            .chain(triangles.iter().map(|t: &Triangle| t.material))
        {
            used[m as usize] = true;
        }
        if !materials
            .iter()
            .zip(&used)
            .any(|((_, m, _), &u)| u && m.is_emissive())
        {
            let message = if shapes.is_empty() {
                "the scene has no shapes: add [[shape]] tables, at least one with an emissive material"
            } else {
                "no shape uses an emissive material (one with `emission` > 0): nothing would emit light and the image would be black"
            };
            let span = top
                .map
                .get_key_value("shape")
                .map_or(0..0, |(key, _)| key.span());
            return Err(self.error(span, message));
        }
        for ((name, _, span), &u) in materials.iter().zip(&used) {
            if !u {
                self.warn(
                    span.clone(),
                    format_args!("material `{name}` is not used by any shape"),
                );
            }
        }

        Ok(SceneDescription {
            camera,
            materials: materials
                .into_iter()
                .map(|(name, material, _)| NamedMaterial { name, material })
                .collect(),
            spheres,
            triangles,
            warnings: std::mem::take(&mut self.warnings),
        })
    }

    fn camera(&mut self, t: &Table<'_, '_>) -> Result<Camera, SceneError> {
        self.check_keys(t, &["position", "look_at", "up", "fov_y", "resolution"])?;
        let position_value = self.required(t, "position")?;
        let position = self.point(&t.context, "position", position_value)?;
        let look_at_value = self.required(t, "look_at")?;
        let look_at = self.point(&t.context, "look_at", look_at_value)?;
        let up_value = t.get("up");
        let up = match up_value {
            Some(v) => self.point(&t.context, "up", v)?,
            None => Vec3::Y,
        };
        let fov_value = self.required(t, "fov_y")?;
        let fov = self.real(&t.context, "`fov_y`", fov_value)?;
        if !(fov > 0.0 && fov < 180.0) {
            return Err(self.error(
                fov_value.span(),
                format!(
                    "camera: `fov_y` is {fov}; the vertical field of view must be strictly between 0 and 180 degrees"
                ),
            ));
        }
        let resolution_value = self.required(t, "resolution")?;
        let [width, height] = self.resolution(resolution_value)?;

        Camera::look_at(position, look_at, up, fov, width, height).map_err(|e| match e {
            KernelError::CameraDirection => self.error(
                look_at_value.span(),
                "camera: `position` and `look_at` coincide, so there is no viewing direction",
            ),
            KernelError::CameraUpParallelToView => self.error(
                up_value.map_or(t.span.clone(), |v| v.span()),
                format!(
                    "camera: `up` ({}) is parallel to the viewing direction (look_at − position) or zero",
                    show3(up)
                ),
            ),
            KernelError::CameraFieldOfView => self.error(
                fov_value.span(),
                format!("camera: `fov_y` {fov} is outside (0, 180) degrees"),
            ),
            KernelError::CameraResolution
            | KernelError::NoCandidates
            | KernelError::NoLightCarryingPath { .. }
            | KernelError::PathCapacity { .. } => self.error(
                resolution_value.span(),
                "camera: `resolution` must be at least 1 × 1",
            ),
        })
    }

    fn resolution(&self, value: &Value<'_>) -> Result<[u32; 2], SceneError> {
        let items = self.array(value, "camera", "`resolution`", 2, "[width, height]")?;
        let mut out = [0u32; 2];
        for (i, (item, side)) in items.iter().zip(["width", "height"]).enumerate() {
            let n = self.integer("camera", &format!("`resolution` {side}"), item)?;
            if !(1..=MAX_RESOLUTION as i64).contains(&n) {
                return Err(self.error(
                    item.span(),
                    format!(
                        "camera: `resolution` {side} is {n}; it must be between 1 and {MAX_RESOLUTION} pixels"
                    ),
                ));
            }
            out[i] = n as u32;
        }
        let pixels = out[0] as u64 * out[1] as u64;
        if pixels > MAX_PIXELS {
            return Err(self.error(
                value.span(),
                format!(
                    "camera: `resolution` {} × {} has {pixels} pixels, more than the limit of {MAX_PIXELS}",
                    out[0], out[1]
                ),
            ));
        }
        Ok(out)
    }

    /// The materials in document order, with the span of each name.
    fn materials(&mut self, t: &Table<'_, '_>) -> Result<Vec<ParsedMaterial>, SceneError> {
        let mut entries: Vec<_> = t.map.iter().collect();
        entries.sort_by_key(|(key, _)| key.span().start);
        let mut out = Vec::with_capacity(entries.len());
        for (key, value) in entries {
            let name = key.get_ref().to_string();
            let context = format!("material `{name}`");
            let table = self.table(value, context, &format!("[materials.{name}]"))?;
            let material = self.material(&table)?;
            out.push((name, material, key.span()));
        }
        Ok(out)
    }

    fn material(&mut self, t: &Table<'_, '_>) -> Result<Material, SceneError> {
        self.check_keys(t, &["diffuse", "specular", "glossiness", "emission"])?;
        let ctx = &t.context;
        let diffuse_value = t.get("diffuse");
        let specular_value = t.get("specular");
        let diffuse = match diffuse_value {
            Some(v) => self.colour(ctx, "diffuse", v)?,
            None => Vec3::ZERO,
        };
        let specular = match specular_value {
            Some(v) => self.colour(ctx, "specular", v)?,
            None => Vec3::ZERO,
        };
        let emission = match t.get("emission") {
            Some(v) => self.colour(ctx, "emission", v)?,
            None => Vec3::ZERO,
        };
        for (channel, name) in ["red", "green", "blue"].iter().enumerate() {
            let sum = diffuse[channel] as f64 + specular[channel] as f64;
            if sum > 1.0 + ENERGY_TOLERANCE {
                let span = specular_value
                    .or(diffuse_value)
                    .map_or(t.span.clone(), |v| v.span());
                return Err(self.error(
                    span,
                    format!(
                        "{ctx}: `diffuse` + `specular` = {} + {} = {} in the {name} channel exceeds 1: the material would reflect more light than it receives",
                        diffuse[channel], specular[channel], sum as f32
                    ),
                ));
            }
        }
        let glossiness_value = t.get("glossiness");
        let glossiness = if specular.max_element() > 0.0 {
            let Some(value) = glossiness_value else {
                return Err(self.error(
                    t.span.clone(),
                    format!(
                        "{ctx}: missing required key `glossiness` (needed because `specular` > 0)"
                    ),
                ));
            };
            let n = self.real(ctx, "`glossiness`", value)?;
            if n <= 0.0 {
                return Err(self.error(
                    value.span(),
                    format!("{ctx}: `glossiness` is {n}; the Beckmann exponent n must be > 0"),
                ));
            }
            if !(MIN_GLOSSINESS..=MAX_GLOSSINESS).contains(&n) {
                return Err(self.error(
                    value.span(),
                    format!(
                        "{ctx}: `glossiness` {n} is outside the supported range [{MIN_GLOSSINESS}, {MAX_GLOSSINESS:e}]"
                    ),
                ));
            }
            n
        } else {
            if let Some(value) = glossiness_value {
                self.real(ctx, "`glossiness`", value)?;
                self.warn(
                    value.span(),
                    format_args!("{ctx}: `glossiness` has no effect without `specular`; ignored"),
                );
            }
            1.0
        };
        Ok(Material {
            diffuse,
            specular,
            glossiness,
            emission,
        })
    }

    fn shape(
        &mut self,
        number: usize,
        value: &Value<'_>,
        names: &HashMap<&str, u32>,
        spheres: &mut Vec<Sphere>,
        triangles: &mut Vec<Triangle>,
    ) -> Result<(), SceneError> {
        let t = self.table(value, format!("shape {number}"), "[[shape]]")?;
        let type_value = self.required(&t, "type")?;
        let kind = self.string(&t.context, "type", type_value)?;
        const TYPES: [&str; 4] = ["quad", "sphere", "triangle", "mesh"];
        let specific: &[&str] = match kind {
            "quad" => &["corner", "edge_u", "edge_v"],
            "sphere" => &["center", "radius"],
            "triangle" => &["vertices"],
            "mesh" => &["file", "scale", "translate"],
            other => {
                return Err(self.error(
                    type_value.span(),
                    format!(
                        "shape {number}: unknown shape type \"{other}\"{}; expected one of {}",
                        suggestion(other, TYPES.iter().copied()),
                        TYPES.join(", ")
                    ),
                ));
            }
        };
        let t = Table {
            context: format!("shape {number} ({kind})"),
            ..t
        };
        let mut allowed = vec!["type", "material"];
        allowed.extend_from_slice(specific);
        self.check_keys(&t, &allowed)?;

        let material_value = self.required(&t, "material")?;
        let material_name = self.string(&t.context, "material", material_value)?;
        let Some(&material) = names.get(material_name) else {
            let mut defined: Vec<&str> = names.keys().copied().collect();
            defined.sort_unstable();
            return Err(self.error(
                material_value.span(),
                format!(
                    "{}: unknown material \"{material_name}\"{}; defined materials: {}",
                    t.context,
                    suggestion(material_name, defined.iter().copied()),
                    if defined.is_empty() {
                        "none".to_string()
                    } else {
                        defined.join(", ")
                    }
                ),
            ));
        };

        let ctx = &t.context;
        match kind {
            "sphere" => {
                let center_value = self.required(&t, "center")?;
                let center = self.point(ctx, "center", center_value)?;
                let radius_value = self.required(&t, "radius")?;
                let radius = self.real(ctx, "`radius`", radius_value)?;
                if radius <= 0.0 {
                    return Err(self.error(
                        radius_value.span(),
                        format!("{ctx}: `radius` is {radius}; it must be > 0"),
                    ));
                }
                if !(MIN_RADIUS..=MAX_COORDINATE).contains(&radius) {
                    return Err(self.error(
                        radius_value.span(),
                        format!(
                            "{ctx}: `radius` {radius} is outside the supported range [{MIN_RADIUS:e}, {MAX_COORDINATE:e}]"
                        ),
                    ));
                }
                spheres.push(Sphere {
                    center,
                    radius,
                    material,
                });
                Ok(())
            }
            "quad" => {
                let corner = self.required(&t, "corner")?;
                let corner = self.point(ctx, "corner", corner)?;
                let u = self.required(&t, "edge_u")?;
                let u = self.point(ctx, "edge_u", u)?;
                let v = self.required(&t, "edge_v")?;
                let v = self.point(ctx, "edge_v", v)?;
                let candidates = [
                    [corner, corner + u, corner + u + v],
                    [corner, corner + u + v, corner + v],
                ]
                .map(|vertices| Candidate {
                    vertices,
                    line: 0,
                    column: 0,
                });
                self.add_triangles(&t, None, None, &candidates, material, triangles)
            }
            "triangle" => {
                let vertices_value = self.required(&t, "vertices")?;
                let items = self.array(
                    vertices_value,
                    ctx,
                    "`vertices`",
                    3,
                    "[[x, y, z], [x, y, z], [x, y, z]]",
                )?;
                let mut vertices = [Vec3::ZERO; 3];
                for (i, item) in items.iter().enumerate() {
                    vertices[i] = self.point(ctx, &format!("vertices[{i}]"), item)?;
                }
                let candidates = [Candidate {
                    vertices,
                    line: 0,
                    column: 0,
                }];
                let anchor = Some(vertices_value.span());
                self.add_triangles(&t, None, anchor, &candidates, material, triangles)
            }
            _ => self.mesh(&t, material, triangles),
        }
    }

    fn mesh(
        &mut self,
        t: &Table<'_, '_>,
        material: u32,
        triangles: &mut Vec<Triangle>,
    ) -> Result<(), SceneError> {
        let ctx = &t.context;
        let file_value = self.required(t, "file")?;
        let file = self.string(ctx, "file", file_value)?;
        if file.is_empty() {
            return Err(self.error(file_value.span(), format!("{ctx}: `file` is empty")));
        }
        let scale = match t.get("scale") {
            None => Vec3::ONE,
            Some(v) => {
                let s = match v.get_ref() {
                    DeValue::Array(_) => self.point(ctx, "scale", v)?,
                    _ => Vec3::splat(self.real(ctx, "`scale`", v)?),
                };
                if s.abs().min_element() == 0.0 {
                    return Err(self.error(
                        v.span(),
                        format!("{ctx}: `scale` ({}) must not be zero in any axis: the mesh would be flat", show3(s)),
                    ));
                }
                if s.abs().max_element() > MAX_COORDINATE {
                    return Err(self.error(
                        v.span(),
                        format!("{ctx}: `scale` ({}) exceeds ±{MAX_COORDINATE:e}", show3(s)),
                    ));
                }
                s
            }
        };
        let translate = match t.get("translate") {
            None => Vec3::ZERO,
            Some(v) => self.point(ctx, "translate", v)?,
        };

        let obj_path = match self.file.parent() {
            Some(dir) => dir.join(file),
            None => PathBuf::from(file),
        };
        let at = self.here(t.span.clone());
        let bytes = read_limited(&obj_path, MAX_OBJ_BYTES, "OBJ file", None)
            .map_err(|why| self.error(file_value.span(), format!("{ctx}: {why}")))?;
        let obj_error = |line: usize, column: usize, message: String| SceneError {
            file: obj_path.clone(),
            line,
            column,
            message: format!("{message} (referenced by {ctx} at {at})"),
        };
        let text = decode_utf8(&bytes).map_err(|(line, column)| {
            obj_error(line, column, "the OBJ file is not valid UTF-8 text".into())
        })?;
        let obj = parse_obj(text, self.triangle_budget).map_err(|e: ObjError| {
            let message = if e.message.starts_with("too many triangles") {
                format!("too many triangles: a scene may hold at most {MAX_TRIANGLES}")
            } else {
                e.message
            };
            obj_error(e.line, e.column, message)
        })?;
        if obj.triangles.is_empty() {
            return Err(self.error(
                file_value.span(),
                format!("{ctx}: the OBJ file {} has no faces", obj_path.display()),
            ));
        }
        // A mirroring scale reverses the winding; swapping two vertices keeps
        // the front face on the same side of the surface.
        let mirrored = scale.x * scale.y * scale.z < 0.0;
        let mut candidates = Vec::with_capacity(obj.triangles.len());
        for tri in &obj.triangles {
            let mut vertices = tri
                .indices
                .map(|i| obj.positions[i as usize] * scale + translate);
            if mirrored {
                vertices.swap(1, 2);
            }
            if !vertices
                .iter()
                .all(|v| v.is_finite() && v.abs().max_element() <= MAX_COORDINATE)
            {
                return Err(obj_error(
                    tri.line,
                    tri.column,
                    format!("a face vertex lies outside ±{MAX_COORDINATE:e} after the transform"),
                ));
            }
            candidates.push(Candidate {
                vertices,
                line: tri.line,
                column: tri.column,
            });
        }
        let anchor = Some(file_value.span());
        let obj = Some(obj_path.as_path());
        self.add_triangles(t, obj, anchor, &candidates, material, triangles)
    }

    /// Keeps the non-degenerate candidates (warning about the others); an
    /// error when none is left or the scene's triangle budget runs out.
    fn add_triangles(
        &mut self,
        t: &Table<'_, '_>,
        obj: Option<&Path>,
        anchor: Option<Range<usize>>,
        candidates: &[Candidate],
        material: u32,
        out: &mut Vec<Triangle>,
    ) -> Result<(), SceneError> {
        let anchor = anchor.unwrap_or(t.span.clone());
        let mut kept = 0usize;
        let mut skipped = 0usize;
        for c in candidates {
            if is_degenerate(&c.vertices) {
                skipped += 1;
                if let Some(file) = obj
                    && skipped <= LISTED_DEGENERATE
                {
                    self.warnings.push(format!(
                        "{}:{}:{}: warning: degenerate triangle (zero area) skipped (referenced by {} at {})",
                        file.display(),
                        c.line,
                        c.column,
                        t.context,
                        self.here(t.span.clone())
                    ));
                }
                continue;
            }
            if kept >= self.triangle_budget {
                return Err(self.error(
                    anchor,
                    format!(
                        "{}: too many triangles: a scene may hold at most {MAX_TRIANGLES}",
                        t.context
                    ),
                ));
            }
            kept += 1;
            out.push(Triangle {
                vertices: c.vertices,
                material,
            });
        }
        if kept == 0 {
            let what = match (obj, candidates.len()) {
                (Some(_), n) => format!("all {n} triangles are degenerate (zero area)"),
                (None, 1) => "the triangle is degenerate (zero area)".to_string(),
                (None, _) => "the quad is degenerate (zero area)".to_string(),
            };
            return Err(self.error(anchor, format!("{}: {what}", t.context)));
        }
        if skipped > LISTED_DEGENERATE {
            let extra = skipped - LISTED_DEGENERATE;
            self.warn(
                anchor,
                format_args!(
                    "{}: {extra} more degenerate triangles skipped ({skipped} in all)",
                    t.context
                ),
            );
        }
        self.triangle_budget -= kept;
        Ok(())
    }

    // ---- keys and values -------------------------------------------------

    fn check_keys(&self, t: &Table<'_, '_>, allowed: &[&str]) -> Result<(), SceneError> {
        let unknown = t
            .map
            .iter()
            .filter(|(key, _)| !allowed.contains(&key.get_ref().as_ref()))
            .min_by_key(|(key, _)| key.span().start);
        match unknown {
            None => Ok(()),
            Some((key, _)) => Err(self.error(
                key.span(),
                format!(
                    "{}: unknown key `{}`{}; expected one of: {}",
                    t.context,
                    key.get_ref(),
                    suggestion(key.get_ref(), allowed.iter().copied()),
                    allowed.join(", ")
                ),
            )),
        }
    }

    fn required<'a, 'i>(&self, t: &Table<'a, 'i>, key: &str) -> Result<&'a Value<'i>, SceneError> {
        t.get(key).ok_or_else(|| {
            self.error(
                t.span.clone(),
                format!("{}: missing required key `{key}`", t.context),
            )
        })
    }

    fn table<'a, 'i>(
        &self,
        value: &'a Value<'i>,
        context: String,
        syntax: &str,
    ) -> Result<Table<'a, 'i>, SceneError> {
        match value.get_ref() {
            DeValue::Table(map) => Ok(Table {
                map,
                span: value.span(),
                context,
            }),
            other => Err(self.error(
                value.span(),
                format!(
                    "{context} must be a table ({syntax}), found {}",
                    describe(other)
                ),
            )),
        }
    }

    fn string<'a>(
        &self,
        ctx: &str,
        key: &str,
        value: &'a Value<'_>,
    ) -> Result<&'a str, SceneError> {
        match value.get_ref() {
            DeValue::String(s) => Ok(s),
            other => Err(self.error(
                value.span(),
                format!("{ctx}: `{key}` must be a string, found {}", describe(other)),
            )),
        }
    }

    /// An array of exactly `len` items.
    fn array<'a, 'i>(
        &self,
        value: &'a Value<'i>,
        ctx: &str,
        what: &str,
        len: usize,
        form: &str,
    ) -> Result<&'a [Value<'i>], SceneError> {
        match value.get_ref() {
            DeValue::Array(items) if items.len() == len => Ok(items),
            DeValue::Array(items) => Err(self.error(
                value.span(),
                format!(
                    "{ctx}: {what} must have {len} elements {form}, found {}",
                    items.len()
                ),
            )),
            other => Err(self.error(
                value.span(),
                format!(
                    "{ctx}: {what} must be an array {form}, found {}",
                    describe(other)
                ),
            )),
        }
    }

    fn integer(&self, ctx: &str, what: &str, value: &Value<'_>) -> Result<i64, SceneError> {
        match value.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .map_err(|_| self.error(value.span(), format!("{ctx}: {what} is out of range"))),
            other => Err(self.error(
                value.span(),
                format!(
                    "{ctx}: {what} must be an integer, found {}",
                    describe(other)
                ),
            )),
        }
    }

    /// A finite number (integer or float) that fits an f32.
    fn real(&self, ctx: &str, what: &str, value: &Value<'_>) -> Result<f32, SceneError> {
        let x = match value.get_ref() {
            DeValue::Integer(i) => i64::from_str_radix(i.as_str(), i.radix())
                .ok()
                .map(|x| x as f64),
            DeValue::Float(f) => f.as_str().parse::<f64>().ok(),
            other => {
                return Err(self.error(
                    value.span(),
                    format!("{ctx}: {what} must be a number, found {}", describe(other)),
                ));
            }
        };
        let Some(x) = x else {
            return Err(self.error(value.span(), format!("{ctx}: {what} is not a valid number")));
        };
        if !x.is_finite() {
            return Err(self.error(
                value.span(),
                format!("{ctx}: {what} is {x}; values must be finite"),
            ));
        }
        let single = x as f32;
        if !single.is_finite() {
            return Err(self.error(
                value.span(),
                format!("{ctx}: {what} = {x} is too large for single precision"),
            ));
        }
        Ok(single)
    }

    /// `[x, y, z]`: finite, within ±[`MAX_COORDINATE`].
    fn point(&self, ctx: &str, key: &str, value: &Value<'_>) -> Result<Vec3, SceneError> {
        let items = self.array(value, ctx, &format!("`{key}`"), 3, "[x, y, z]")?;
        let mut out = [0.0f32; 3];
        for (i, (item, axis)) in items.iter().zip(["x", "y", "z"]).enumerate() {
            let what = format!("`{key}` {axis}");
            let x = self.real(ctx, &what, item)?;
            if x.abs() > MAX_COORDINATE {
                return Err(self.error(
                    item.span(),
                    format!("{ctx}: {what} = {x} exceeds the coordinate limit ±{MAX_COORDINATE:e}"),
                ));
            }
            out[i] = x;
        }
        Ok(Vec3::from_array(out))
    }

    /// A colour: `[r, g, b]` or one number for grey; finite and >= 0.
    fn colour(&self, ctx: &str, key: &str, value: &Value<'_>) -> Result<Vec3, SceneError> {
        let channels = ["red", "green", "blue"];
        let mut out = [0.0f32; 3];
        match value.get_ref() {
            DeValue::Array(_) => {
                let items = self.array(
                    value,
                    ctx,
                    &format!("`{key}`"),
                    3,
                    "[r, g, b] (or one number for grey)",
                )?;
                for (i, item) in items.iter().enumerate() {
                    out[i] = self.channel(ctx, &format!("`{key}` {}", channels[i]), item)?;
                }
            }
            _ => out = [self.channel(ctx, &format!("`{key}`"), value)?; 3],
        }
        Ok(Vec3::from_array(out))
    }

    fn channel(&self, ctx: &str, what: &str, value: &Value<'_>) -> Result<f32, SceneError> {
        let x = self.real(ctx, what, value)?;
        if x < 0.0 {
            return Err(self.error(
                value.span(),
                format!("{ctx}: {what} is {x}; colour components must be >= 0"),
            ));
        }
        Ok(x)
    }
}

/// Zero area, for practical purposes: twice the area is below f32 rounding
/// of the longest edge's square, or too small for the kernel's f32 area and
/// density computations.
fn is_degenerate(v: &[Vec3; 3]) -> bool {
    let [a, b, c] = v.map(|p| p.as_dvec3());
    let (e0, e1, e2): (DVec3, DVec3, DVec3) = (b - a, c - a, c - b);
    let twice_area = e0.cross(e1).length();
    let longest = e0
        .length_squared()
        .max(e1.length_squared())
        .max(e2.length_squared());
    !(twice_area > f32::EPSILON as f64 * longest && twice_area > 1e-24)
}

/// 1-based line and column (in characters) of a byte offset.
fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.bytes().filter(|&b| b == b'\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

/// The whole file, refusing more than `limit` bytes (without reading them),
/// with `hint` after the message if it is too big.
fn read_limited(
    path: &Path,
    limit: u64,
    what: &str,
    hint: Option<&str>,
) -> Result<Vec<u8>, String> {
    let file = std::fs::File::open(path)
        .map_err(|e| format!("cannot open {what} {}: {e}", path.display()))?;
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| format!("cannot read {what} {}: {e}", path.display()))?;
    if bytes.len() as u64 > limit {
        let hint = hint.map(|h| format!(": {h}")).unwrap_or_default();
        return Err(format!(
            "{what} {} is larger than the {} MiB limit{hint}",
            path.display(),
            limit >> 20
        ));
    }
    Ok(bytes)
}

/// The text, or the line and column of the first invalid byte.
fn decode_utf8(bytes: &[u8]) -> Result<&str, (usize, usize)> {
    std::str::from_utf8(bytes).map_err(|e| {
        let valid = std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or("");
        line_column(valid, valid.len())
    })
}

fn describe(value: &DeValue<'_>) -> &'static str {
    match value {
        DeValue::String(_) => "a string",
        DeValue::Integer(_) => "an integer",
        DeValue::Float(_) => "a float",
        DeValue::Boolean(_) => "a boolean",
        DeValue::Datetime(_) => "a date-time",
        DeValue::Array(_) => "an array",
        DeValue::Table(_) => "a table",
    }
}

fn show3(v: Vec3) -> String {
    format!("[{}, {}, {}]", v.x, v.y, v.z)
}

/// " (did you mean `x`?)" for the closest candidate within a small edit
/// distance, or "".
fn suggestion<'a>(word: &str, candidates: impl Iterator<Item = &'a str>) -> String {
    if word.chars().count() > 64 {
        return String::new();
    }
    let best = candidates
        .map(|c| (edit_distance(word, c), c))
        .filter(|&(d, c)| d > 0 && d <= 2.max(c.chars().count() / 3))
        .min_by_key(|&(d, _)| d);
    match best {
        Some((_, c)) => format!(" (did you mean `{c}`?)"),
        None => String::new(),
    }
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let next = (diagonal + usize::from(ca != cb))
                .min(row[j] + 1)
                .min(row[j + 1] + 1);
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}
