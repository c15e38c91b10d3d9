//! [`CheckedScene`]: a [`SceneQuery`] wrapper that checks every answer of the
//! scene it wraps, and every question the kernel asks it, against the
//! trait's documented contracts, and records what it finds instead of
//! panicking.
//!
//! Wrap a scene, render with the wrapper in its place, then ask the wrapper:
//!
//! ```
//! use tempera_kernel::analytic::glossy_box;
//! use tempera_kernel::{CheckedScene, PathTracer, PcgSampler};
//!
//! let scene = CheckedScene::new(glossy_box::scene(8, 6).unwrap());
//! let mut sampler = PcgSampler::new(1, 0);
//! PathTracer::default().render_pixels(&scene, &mut sampler, 2, 0..48, |_, _| {});
//! scene.assert_clean();
//! assert!(scene.report().calls.emitter_samples > 0);
//! ```
//!
//! The wrapper answers exactly what the wrapped scene answers, so a render
//! through it is the render without it, bit for bit; it only asks the
//! wrapped scene a few more questions (`visible` the other way round, the
//! `emitter_pdf` of each emitter sample), which a scene without interior
//! state cannot tell from the kernel's. It never allocates and never
//! panics except in [`CheckedScene::assert_clean`], and it is `Sync`
//! (atomic counters) so a multi-threaded renderer can share it.

use crate::camera::Camera;
use crate::material::Material;
use crate::math::{Ray, is_finite3};
use crate::scene::{EmitterSample, Hit, SceneQuery};
use core::fmt;
use core::sync::atomic::AtomicU32;
use core::sync::atomic::Ordering::{Acquire, Relaxed, Release};
use glam::Vec3;

/// How far from 1 the length of a "unit" direction may be: f32
/// normalization is good to ~10⁻⁷, and a rotated direction to a few times
/// that; anything beyond 10⁻⁴ was not normalized.
const UNIT_TOLERANCE: f32 = 1e-4;

/// How far a hit point may lie from `origin + distance · direction`,
/// relative to |origin|∞ + distance: room for a scene that computes the
/// point another way (barycentrics, a projection onto the surface).
const ON_RAY_TOLERANCE: f32 = 1e-4;

/// Relative agreement required between an emitter sample's `pdf_area` and
/// `emitter_pdf` at that point: both should be the same expression.
const PDF_TOLERANCE: f32 = 1e-4;

/// One contract of [`SceneQuery`]. The first few are the kernel's side (what
/// it promises to ask), the rest the scene's (what it must answer).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Contract {
    /// The kernel's side: `intersect`'s ray has a finite origin and a unit
    /// direction.
    RayValid,
    /// The kernel's side: `visible`'s end points are finite.
    SegmentFinite,
    /// The kernel's side: `sample_emitter`'s uniforms are in [0, 1).
    UniformsInRange,
    /// The kernel's side: `emitter_pdf`'s position is finite.
    PdfPositionFinite,
    /// `Hit::distance` is in (0, t_max).
    HitDistance,
    /// `Hit::position` and `Hit::normal` are finite.
    HitFinite,
    /// `Hit::position` is the point of the ray at `Hit::distance`.
    HitOnRay,
    /// A hit's material is finite and non-negative, with a positive finite
    /// glossiness where it has a glossy lobe.
    HitMaterial,
    /// `visible(a, b) == visible(b, a)`: the open segment is the same
    /// either way.
    VisibleSymmetric,
    /// An emitter sample has a finite position and normal, a finite
    /// non-negative radiance and a positive finite `pdf_area`.
    EmitterSample,
    /// `emitter_pdf(sample.primitive, sample.position)` is the sample's
    /// `pdf_area`.
    EmitterPdfAgrees,
    /// `emitter_pdf` is finite and non-negative.
    EmitterPdfValue,
    /// `sample_emitter` is `None` for every uniform or for none (it is
    /// `None` only when the scene has no emitter).
    EmitterPresence,
    /// `emitter_pdf` is 0 everywhere in a scene whose `sample_emitter` is
    /// `None`.
    EmitterPdfWithoutEmitters,
    /// The camera has a positive resolution, a finite position, a unit
    /// forward direction and a positive finite film area, and is the same
    /// camera on every call.
    Camera,
    /// `ray_epsilon` is finite, non-negative and the same on every call.
    RayEpsilon,
}

/// Kinds of the values recorded with a violation.
#[derive(Clone, Copy)]
enum Kind {
    F32,
    U32,
}

use Kind::{F32, U32};

impl Contract {
    /// Every contract, in declaration order.
    pub const ALL: [Contract; 16] = [
        Contract::RayValid,
        Contract::SegmentFinite,
        Contract::UniformsInRange,
        Contract::PdfPositionFinite,
        Contract::HitDistance,
        Contract::HitFinite,
        Contract::HitOnRay,
        Contract::HitMaterial,
        Contract::VisibleSymmetric,
        Contract::EmitterSample,
        Contract::EmitterPdfAgrees,
        Contract::EmitterPdfValue,
        Contract::EmitterPresence,
        Contract::EmitterPdfWithoutEmitters,
        Contract::Camera,
        Contract::RayEpsilon,
    ];

    /// True for the contracts that bind the caller (the kernel), not the
    /// scene.
    pub fn binds_caller(self) -> bool {
        matches!(
            self,
            Contract::RayValid
                | Contract::SegmentFinite
                | Contract::UniformsInRange
                | Contract::PdfPositionFinite
        )
    }

    /// What the contract requires, in a few words.
    pub fn description(self) -> &'static str {
        match self {
            Contract::RayValid => "the ray has a finite origin and a unit direction",
            Contract::SegmentFinite => "visible's end points are finite",
            Contract::UniformsInRange => "sample_emitter's uniforms are in [0, 1)",
            Contract::PdfPositionFinite => "emitter_pdf's position is finite",
            Contract::HitDistance => "the hit distance is in (0, t_max)",
            Contract::HitFinite => "the hit position and normal are finite",
            Contract::HitOnRay => "the hit position is on the ray at the hit distance",
            Contract::HitMaterial => {
                "the hit material is finite and non-negative, glossy lobes with positive n"
            }
            Contract::VisibleSymmetric => "visible(a, b) == visible(b, a)",
            Contract::EmitterSample => {
                "the emitter sample is finite, its radiance non-negative, its pdf positive"
            }
            Contract::EmitterPdfAgrees => "emitter_pdf at an emitter sample is its pdf_area",
            Contract::EmitterPdfValue => "emitter_pdf is finite and non-negative",
            Contract::EmitterPresence => "sample_emitter is None for all uniforms or for none",
            Contract::EmitterPdfWithoutEmitters => {
                "emitter_pdf is 0 in a scene whose sample_emitter is None"
            }
            Contract::Camera => "the camera is valid and the same on every call",
            Contract::RayEpsilon => "ray_epsilon is finite, non-negative and constant",
        }
    }

    /// The names and kinds of the values recorded with a violation.
    fn fields(self) -> &'static [(&'static str, Kind)] {
        match self {
            Contract::RayValid => &[
                ("origin.x", F32),
                ("origin.y", F32),
                ("origin.z", F32),
                ("direction.x", F32),
                ("direction.y", F32),
                ("direction.z", F32),
            ],
            Contract::SegmentFinite => &[
                ("a.x", F32),
                ("a.y", F32),
                ("a.z", F32),
                ("b.x", F32),
                ("b.y", F32),
                ("b.z", F32),
            ],
            Contract::UniformsInRange => &[("u0", F32), ("u1", F32), ("u2", F32)],
            Contract::PdfPositionFinite => &[
                ("primitive", U32),
                ("position.x", F32),
                ("position.y", F32),
                ("position.z", F32),
            ],
            Contract::HitDistance => &[("primitive", U32), ("distance", F32), ("t_max", F32)],
            Contract::HitFinite => &[
                ("primitive", U32),
                ("position.x", F32),
                ("position.y", F32),
                ("position.z", F32),
                ("normal.x", F32),
                ("normal.y", F32),
                ("normal.z", F32),
            ],
            Contract::HitOnRay => &[
                ("primitive", U32),
                ("distance", F32),
                ("position.x", F32),
                ("position.y", F32),
                ("position.z", F32),
                ("on_ray.x", F32),
                ("on_ray.y", F32),
                ("on_ray.z", F32),
            ],
            Contract::HitMaterial => &[
                ("primitive", U32),
                ("diffuse.r", F32),
                ("diffuse.g", F32),
                ("diffuse.b", F32),
                ("specular.r", F32),
                ("specular.g", F32),
                ("specular.b", F32),
                ("glossiness", F32),
                ("emission.r", F32),
                ("emission.g", F32),
                ("emission.b", F32),
            ],
            Contract::VisibleSymmetric => &[
                ("a.x", F32),
                ("a.y", F32),
                ("a.z", F32),
                ("b.x", F32),
                ("b.y", F32),
                ("b.z", F32),
                ("visible(a, b)", U32),
            ],
            Contract::EmitterSample => &[
                ("primitive", U32),
                ("position.x", F32),
                ("position.y", F32),
                ("position.z", F32),
                ("normal.x", F32),
                ("normal.y", F32),
                ("normal.z", F32),
                ("radiance.r", F32),
                ("radiance.g", F32),
                ("radiance.b", F32),
                ("pdf_area", F32),
            ],
            Contract::EmitterPdfAgrees => {
                &[("primitive", U32), ("pdf_area", F32), ("emitter_pdf", F32)]
            }
            Contract::EmitterPdfValue | Contract::EmitterPdfWithoutEmitters => {
                &[("primitive", U32), ("emitter_pdf", F32)]
            }
            Contract::EmitterPresence => &[("sample_emitter is Some", U32)],
            Contract::Camera => &[
                ("width", U32),
                ("height", U32),
                ("film_area", F32),
                ("position.x", F32),
                ("position.y", F32),
                ("position.z", F32),
                ("forward.x", F32),
                ("forward.y", F32),
                ("forward.z", F32),
            ],
            Contract::RayEpsilon => &[("ray_epsilon", F32), ("first ray_epsilon", F32)],
        }
    }
}

/// Most values recorded with one violation.
const WORDS: usize = 11;

/// One value recorded with a [`Violation`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A float (a coordinate, a distance, a density).
    F32(f32),
    /// An integer (a primitive id, a resolution, a flag).
    U32(u32),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::F32(x) => write!(f, "{x:e}"),
            Value::U32(x) => write!(f, "{x}"),
        }
    }
}

/// A broken contract with the values that broke it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    contract: Contract,
    words: [u32; WORDS],
}

impl Violation {
    /// The contract broken.
    pub fn contract(&self) -> Contract {
        self.contract
    }

    /// The offending values by name (e.g. `("distance", F32(-1.0))`), as
    /// listed for the contract.
    pub fn values(&self) -> impl Iterator<Item = (&'static str, Value)> + '_ {
        self.contract
            .fields()
            .iter()
            .zip(self.words)
            .map(|(&(name, kind), w)| {
                let value = match kind {
                    F32 => Value::F32(f32::from_bits(w)),
                    U32 => Value::U32(w),
                };
                (name, value)
            })
    }

    /// The value named `name`, if the contract records one.
    pub fn value(&self, name: &str) -> Option<Value> {
        self.values().find(|(n, _)| *n == name).map(|(_, v)| v)
    }
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let side = if self.contract.binds_caller() {
            "caller"
        } else {
            "scene"
        };
        write!(
            f,
            "{:?} ({side}: {}):",
            self.contract,
            self.contract.description()
        )?;
        for (name, value) in self.values() {
            write!(f, " {name} = {value}")?;
        }
        Ok(())
    }
}

/// How often each query was asked (each count wraps at 2³²).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Calls {
    /// `intersect` calls.
    pub intersect: u32,
    /// `intersect` calls that returned a hit.
    pub hits: u32,
    /// `visible` calls.
    pub visible: u32,
    /// `sample_emitter` calls.
    pub sample_emitter: u32,
    /// `sample_emitter` calls that returned a sample.
    pub emitter_samples: u32,
    /// `emitter_pdf` calls.
    pub emitter_pdf: u32,
    /// `camera` calls.
    pub camera: u32,
}

/// A snapshot of what a [`CheckedScene`] has seen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckReport {
    /// The queries asked.
    pub calls: Calls,
    /// Violations per contract, in the order of [`Contract::ALL`]
    /// (saturating, so a count never wraps back to 0).
    pub violations: [u32; Contract::ALL.len()],
    /// The first violation seen (`None` also while a concurrent first
    /// violation is still being written).
    pub first: Option<Violation>,
}

impl CheckReport {
    /// The violations of `contract`.
    pub fn count(&self, contract: Contract) -> u32 {
        self.violations[contract as usize]
    }

    /// All violations.
    pub fn total(&self) -> u64 {
        self.violations.iter().map(|&v| v as u64).sum()
    }

    /// True when no contract was broken.
    pub fn is_clean(&self) -> bool {
        self.total() == 0
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = &self.calls;
        write!(
            f,
            "{} violations in {} intersect ({} hits), {} visible, {} sample_emitter ({} samples), \
             {} emitter_pdf, {} camera calls",
            self.total(),
            c.intersect,
            c.hits,
            c.visible,
            c.sample_emitter,
            c.emitter_samples,
            c.emitter_pdf,
            c.camera
        )?;
        for contract in Contract::ALL {
            let n = self.count(contract);
            if n > 0 {
                write!(f, "; {contract:?} {n}")?;
            }
        }
        if let Some(v) = &self.first {
            write!(f, "; first: {v}")?;
        }
        Ok(())
    }
}

/// Indices of the call counters.
#[derive(Clone, Copy)]
enum Query {
    Intersect,
    Hit,
    Visible,
    SampleEmitter,
    EmitterSample,
    EmitterPdf,
    Camera,
}

const QUERIES: usize = 7;

/// What `sample_emitter` has said about the scene's emitters.
const PRESENCE_UNKNOWN: u32 = 0;
const PRESENCE_SOME: u32 = 1;
const PRESENCE_NONE: u32 = 2;

/// `first_state`: nothing recorded, being written, written.
const FIRST_EMPTY: u32 = 0;
const FIRST_WRITING: u32 = 1;
const FIRST_WRITTEN: u32 = 2;

/// Bits no valid `ray_epsilon` has (a NaN): none seen yet.
const EPSILON_UNSET: u32 = u32::MAX;

/// A [`SceneQuery`] that checks the contracts of every call to the scene it
/// wraps (see [`Contract`]) and records the violations: per-contract
/// counts and the first one with its values, in a [`CheckReport`].
pub struct CheckedScene<S> {
    inner: S,
    calls: [AtomicU32; QUERIES],
    violations: [AtomicU32; Contract::ALL.len()],
    first_state: AtomicU32,
    first_contract: AtomicU32,
    first_words: [AtomicU32; WORDS],
    presence: AtomicU32,
    camera: AtomicU32,
    epsilon: AtomicU32,
}

impl<S> CheckedScene<S> {
    /// Wraps `inner` (a scene, or `&scene` to keep it).
    pub const fn new(inner: S) -> CheckedScene<S> {
        CheckedScene {
            inner,
            calls: [const { AtomicU32::new(0) }; QUERIES],
            violations: [const { AtomicU32::new(0) }; Contract::ALL.len()],
            first_state: AtomicU32::new(FIRST_EMPTY),
            first_contract: AtomicU32::new(0),
            first_words: [const { AtomicU32::new(0) }; WORDS],
            presence: AtomicU32::new(PRESENCE_UNKNOWN),
            camera: AtomicU32::new(0),
            epsilon: AtomicU32::new(EPSILON_UNSET),
        }
    }

    /// The wrapped scene.
    pub fn inner(&self) -> &S {
        &self.inner
    }

    /// The wrapped scene, unwrapped.
    pub fn into_inner(self) -> S {
        self.inner
    }

    /// What has been seen so far.
    pub fn report(&self) -> CheckReport {
        let c = |q: Query| self.calls[q as usize].load(Relaxed);
        let first = (self.first_state.load(Acquire) == FIRST_WRITTEN).then(|| Violation {
            contract: Contract::ALL[self.first_contract.load(Relaxed) as usize],
            words: core::array::from_fn(|i| self.first_words[i].load(Relaxed)),
        });
        CheckReport {
            calls: Calls {
                intersect: c(Query::Intersect),
                hits: c(Query::Hit),
                visible: c(Query::Visible),
                sample_emitter: c(Query::SampleEmitter),
                emitter_samples: c(Query::EmitterSample),
                emitter_pdf: c(Query::EmitterPdf),
                camera: c(Query::Camera),
            },
            violations: core::array::from_fn(|i| self.violations[i].load(Relaxed)),
            first,
        }
    }

    /// True when no contract has been broken.
    pub fn is_clean(&self) -> bool {
        self.violations.iter().all(|v| v.load(Relaxed) == 0)
    }

    /// Panics with the report when a contract has been broken: the one
    /// method of the wrapper that panics, for tests.
    #[track_caller]
    pub fn assert_clean(&self) {
        let report = self.report();
        assert!(report.is_clean(), "scene contracts broken: {report}");
    }

    fn count(&self, query: Query) {
        self.calls[query as usize].fetch_add(1, Relaxed);
    }

    fn violate(&self, contract: Contract, values: &[Value]) {
        let count = &self.violations[contract as usize];
        // Saturating, so that a count never wraps back to "clean".
        let _ = count.fetch_update(Relaxed, Relaxed, |n| n.checked_add(1));
        let claimed =
            self.first_state
                .compare_exchange(FIRST_EMPTY, FIRST_WRITING, Relaxed, Relaxed);
        if claimed.is_ok() {
            self.first_contract.store(contract as u32, Relaxed);
            for (slot, value) in self.first_words.iter().zip(values) {
                slot.store(
                    match *value {
                        Value::F32(x) => x.to_bits(),
                        Value::U32(x) => x,
                    },
                    Relaxed,
                );
            }
            self.first_state.store(FIRST_WRITTEN, Release);
        }
    }

    /// Records `contract` broken unless `ok`, with `values()` (only built
    /// when needed).
    fn check<const N: usize>(
        &self,
        ok: bool,
        contract: Contract,
        values: impl FnOnce() -> [Value; N],
    ) {
        if !ok {
            self.violate(contract, &values());
        }
    }

    fn check_hit(&self, ray: &Ray, t_max: f32, hit: &Hit) {
        let id = Value::U32(hit.primitive);
        self.check(
            hit.distance > 0.0 && hit.distance < t_max,
            Contract::HitDistance,
            || [id, Value::F32(hit.distance), Value::F32(t_max)],
        );
        let finite = is_finite3(hit.position) && is_finite3(hit.normal);
        self.check(finite, Contract::HitFinite, || {
            let [p, n] = [hit.position, hit.normal].map(xyz);
            [id, p[0], p[1], p[2], n[0], n[1], n[2]]
        });
        if finite && hit.distance.is_finite() && is_finite3(ray.origin) {
            let on_ray = ray.at(hit.distance);
            let scale = ray.origin.abs().max_element() + hit.distance.abs();
            let off = (hit.position - on_ray).abs().max_element();
            self.check(off <= ON_RAY_TOLERANCE * scale, Contract::HitOnRay, || {
                let [p, q] = [hit.position, on_ray].map(xyz);
                [
                    id,
                    Value::F32(hit.distance),
                    p[0],
                    p[1],
                    p[2],
                    q[0],
                    q[1],
                    q[2],
                ]
            });
        }
        let m = &hit.material;
        self.check(material_is_valid(m), Contract::HitMaterial, || {
            let [d, s, e] = [m.diffuse, m.specular, m.emission].map(xyz);
            let n = Value::F32(m.glossiness);
            [id, d[0], d[1], d[2], s[0], s[1], s[2], n, e[0], e[1], e[2]]
        });
    }

    fn check_presence(&self, some: bool) {
        let seen = if some { PRESENCE_SOME } else { PRESENCE_NONE };
        let before = self
            .presence
            .compare_exchange(PRESENCE_UNKNOWN, seen, Relaxed, Relaxed);
        self.check(
            before.is_ok() || before == Err(seen),
            Contract::EmitterPresence,
            || [Value::U32(some as u32)],
        );
    }

    fn check_camera(&self, camera: &Camera) {
        let valid = camera.width() > 0
            && camera.height() > 0
            && is_finite3(camera.position)
            && is_unit(camera.forward())
            && camera.film_area() > 0.0
            && camera.film_area().is_finite();
        let print = fingerprint(camera);
        let first = self.camera.compare_exchange(0, print, Relaxed, Relaxed);
        let same = first.is_ok() || first == Err(print);
        self.check(valid && same, Contract::Camera, || {
            let [p, d] = [camera.position, camera.forward()].map(xyz);
            [
                Value::U32(camera.width()),
                Value::U32(camera.height()),
                Value::F32(camera.film_area()),
                p[0],
                p[1],
                p[2],
                d[0],
                d[1],
                d[2],
            ]
        });
    }
}

/// Unit length within [`UNIT_TOLERANCE`] (false for NaN).
fn is_unit(v: Vec3) -> bool {
    (v.length() - 1.0).abs() <= UNIT_TOLERANCE
}

fn xyz(v: Vec3) -> [Value; 3] {
    v.to_array().map(Value::F32)
}

/// The kernel needs materials finite and non-negative (`Material`), and
/// a Beckmann lobe needs n > 0 (α = 1/n).
fn material_is_valid(m: &Material) -> bool {
    let non_negative = |v: Vec3| is_finite3(v) && v.min_element() >= 0.0;
    non_negative(m.diffuse)
        && non_negative(m.specular)
        && non_negative(m.emission)
        && (!m.has_glossy_lobe() || (m.glossiness > 0.0 && m.glossiness.is_finite()))
}

/// A non-zero FNV-1a hash of everything the kernel reads from a camera.
fn fingerprint(camera: &Camera) -> u32 {
    let words = [
        camera.width(),
        camera.height(),
        camera.film_area().to_bits(),
        camera.position.x.to_bits(),
        camera.position.y.to_bits(),
        camera.position.z.to_bits(),
        camera.forward().x.to_bits(),
        camera.forward().y.to_bits(),
        camera.forward().z.to_bits(),
    ];
    let hash = words.iter().fold(0x811c_9dc5u32, |h, w| {
        w.to_le_bytes()
            .iter()
            .fold(h, |h, &b| (h ^ b as u32).wrapping_mul(0x0100_0193))
    });
    hash | 1
}

impl<S: SceneQuery> SceneQuery for CheckedScene<S> {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        self.count(Query::Intersect);
        self.check(
            is_finite3(ray.origin) && is_unit(ray.direction),
            Contract::RayValid,
            || {
                let [o, d] = [ray.origin, ray.direction].map(xyz);
                [o[0], o[1], o[2], d[0], d[1], d[2]]
            },
        );
        let hit = self.inner.intersect(ray, t_max);
        if let Some(hit) = &hit {
            self.count(Query::Hit);
            self.check_hit(ray, t_max, hit);
        }
        hit
    }

    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        self.count(Query::Visible);
        let ends = || {
            let [a, b] = [a, b].map(xyz);
            [a[0], a[1], a[2], b[0], b[1], b[2]]
        };
        self.check(
            is_finite3(a) && is_finite3(b),
            Contract::SegmentFinite,
            ends,
        );
        let forward = self.inner.visible(a, b);
        let backward = self.inner.visible(b, a);
        self.check(forward == backward, Contract::VisibleSymmetric, || {
            let e = ends();
            [
                e[0],
                e[1],
                e[2],
                e[3],
                e[4],
                e[5],
                Value::U32(forward as u32),
            ]
        });
        forward
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        self.count(Query::SampleEmitter);
        self.check(
            u.iter().all(|x| (0.0..1.0).contains(x)),
            Contract::UniformsInRange,
            || u.map(Value::F32),
        );
        let sample = self.inner.sample_emitter(u);
        self.check_presence(sample.is_some());
        if let Some(s) = &sample {
            self.count(Query::EmitterSample);
            let valid = is_finite3(s.position)
                && is_finite3(s.normal)
                && is_finite3(s.radiance)
                && s.radiance.min_element() >= 0.0
                && s.pdf_area > 0.0
                && s.pdf_area.is_finite();
            self.check(valid, Contract::EmitterSample, || {
                let [p, n, r] = [s.position, s.normal, s.radiance].map(xyz);
                let id = Value::U32(s.primitive);
                [
                    id,
                    p[0],
                    p[1],
                    p[2],
                    n[0],
                    n[1],
                    n[2],
                    r[0],
                    r[1],
                    r[2],
                    Value::F32(s.pdf_area),
                ]
            });
            if valid {
                let pdf = self.inner.emitter_pdf(s.primitive, s.position);
                let agree = (pdf - s.pdf_area).abs() <= PDF_TOLERANCE * s.pdf_area;
                self.check(agree, Contract::EmitterPdfAgrees, || {
                    [
                        Value::U32(s.primitive),
                        Value::F32(s.pdf_area),
                        Value::F32(pdf),
                    ]
                });
            }
        }
        sample
    }

    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
        self.count(Query::EmitterPdf);
        let id = Value::U32(primitive);
        self.check(is_finite3(position), Contract::PdfPositionFinite, || {
            let p = xyz(position);
            [id, p[0], p[1], p[2]]
        });
        let pdf = self.inner.emitter_pdf(primitive, position);
        self.check(
            pdf >= 0.0 && pdf.is_finite(),
            Contract::EmitterPdfValue,
            || [id, Value::F32(pdf)],
        );
        self.check(
            !(pdf > 0.0 && self.presence.load(Relaxed) == PRESENCE_NONE),
            Contract::EmitterPdfWithoutEmitters,
            || [id, Value::F32(pdf)],
        );
        pdf
    }

    fn camera(&self) -> &Camera {
        self.count(Query::Camera);
        let camera = self.inner.camera();
        self.check_camera(camera);
        camera
    }

    fn ray_epsilon(&self) -> f32 {
        let epsilon = self.inner.ray_epsilon();
        let valid = epsilon >= 0.0 && epsilon.is_finite();
        let first = if valid {
            match self
                .epsilon
                .compare_exchange(EPSILON_UNSET, epsilon.to_bits(), Relaxed, Relaxed)
            {
                Ok(_) => epsilon.to_bits(),
                Err(bits) => bits,
            }
        } else {
            self.epsilon.load(Relaxed)
        };
        self.check(
            valid && first == epsilon.to_bits(),
            Contract::RayEpsilon,
            || [Value::F32(epsilon), Value::F32(f32::from_bits(first))],
        );
        epsilon
    }

    fn length_unit(&self) -> f32 {
        // Any value is allowed: the kernel replaces an unusable one by 1.
        self.inner.length_unit()
    }
}

#[cfg(test)]
mod tests;
