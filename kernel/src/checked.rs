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
//! wrapped scene a few more questions (`visible` the other way round and,
//! where that differs, next to the segment; the `emitter_pdf` of each
//! emitter sample), which a scene without interior state cannot tell from
//! the kernel's. It never allocates and never panics except in
//! [`CheckedScene::assert_clean`], and it is `Sync` (atomics), so a
//! multi-threaded renderer can share it; its call counts are then
//! approximate, its violation counts exact.

use crate::camera::Camera;
use crate::material::Material;
use crate::math::{Frame, Ray, is_finite3, try_normalize};
use crate::scene::{EmitterPreimage, EmitterSample, Hit, SceneQuery};
use Value::{F32 as F, Vec3 as V};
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
    /// either way. Rounding decides a segment that grazes a surface, ends
    /// on one (a ray epsilon too small to leave it) or is only a few ulps
    /// long, so an asymmetric answer breaks the contract only when the
    /// segment moved by 10⁻⁴ of its length (at least 10⁻⁵ of its
    /// coordinates), inward at both ends and aside to any of four sides, is
    /// asymmetric too; the others are counted in
    /// [`CheckReport::asymmetric_visible`].
    /// [`CheckedScene::checking_symmetry_every`] checks fewer calls.
    VisibleSymmetric,
    /// An emitter sample has a finite position and normal, a finite
    /// non-negative radiance and a positive finite `pdf_area`.
    EmitterSample,
    /// `emitter_pdf(sample.primitive, sample.position)` is the sample's
    /// `pdf_area`.
    EmitterPdfAgrees,
    /// `emitter_pdf` is finite and non-negative.
    EmitterPdfValue,
    /// An emitter preimage lies in the unit cube, its interval of `u[0]`
    /// not empty, and `sample_emitter` at its middle gives back the point.
    EmitterPreimage,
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
    V3,
}

use Kind::{F32, U32, V3};

impl Contract {
    /// Every contract, in declaration order.
    pub const ALL: [Contract; 17] = [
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
        Contract::EmitterPreimage,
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
            Contract::VisibleSymmetric => {
                "visible(a, b) == visible(b, a), here and next to the segment"
            }
            Contract::EmitterSample => {
                "the emitter sample is finite, its radiance non-negative, its pdf positive"
            }
            Contract::EmitterPdfAgrees => "emitter_pdf at an emitter sample is its pdf_area",
            Contract::EmitterPdfValue => "emitter_pdf is finite and non-negative",
            Contract::EmitterPreimage => {
                "emitter_preimage is in the unit cube and samples back to its point"
            }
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
            Contract::RayValid => &[("origin", V3), ("direction", V3)],
            Contract::SegmentFinite => &[("a", V3), ("b", V3)],
            Contract::UniformsInRange => &[("u", V3)],
            Contract::PdfPositionFinite => &[("primitive", U32), ("position", V3)],
            Contract::HitDistance => &[("primitive", U32), ("distance", F32), ("t_max", F32)],
            Contract::HitFinite => &[("primitive", U32), ("position", V3), ("normal", V3)],
            Contract::HitOnRay => &[
                ("primitive", U32),
                ("distance", F32),
                ("position", V3),
                ("on_ray", V3),
            ],
            Contract::HitMaterial => &[
                ("primitive", U32),
                ("diffuse", V3),
                ("specular", V3),
                ("glossiness", F32),
                ("emission", V3),
            ],
            Contract::VisibleSymmetric => &[("a", V3), ("b", V3), ("visible(a, b)", U32)],
            Contract::EmitterSample => &[
                ("primitive", U32),
                ("position", V3),
                ("normal", V3),
                ("radiance", V3),
                ("pdf_area", F32),
            ],
            Contract::EmitterPdfAgrees => {
                &[("primitive", U32), ("pdf_area", F32), ("emitter_pdf", F32)]
            }
            Contract::EmitterPdfValue | Contract::EmitterPdfWithoutEmitters => {
                &[("primitive", U32), ("emitter_pdf", F32)]
            }
            Contract::EmitterPreimage => &[
                ("primitive", U32),
                ("position", V3),
                ("select", V3),
                ("sampled", V3),
            ],
            Contract::EmitterPresence => &[("sample_emitter is Some", U32)],
            Contract::Camera => &[
                ("width", U32),
                ("height", U32),
                ("film_area", F32),
                ("position", V3),
                ("forward", V3),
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
    /// A float (a distance, a density).
    F32(f32),
    /// An integer (a primitive id, a resolution, a flag).
    U32(u32),
    /// A point, a direction or a colour.
    Vec3(Vec3),
}

impl Value {
    /// The value as the words it is recorded in.
    fn words(self) -> ([u32; 3], usize) {
        match self {
            Value::F32(x) => ([x.to_bits(), 0, 0], 1),
            Value::U32(x) => ([x, 0, 0], 1),
            Value::Vec3(v) => (v.to_array().map(f32::to_bits), 3),
        }
    }
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::F32(x) => write!(f, "{x:e}"),
            Value::U32(x) => write!(f, "{x}"),
            Value::Vec3(v) => write!(f, "({:e}, {:e}, {:e})", v.x, v.y, v.z),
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
        let mut at = 0;
        self.contract.fields().iter().map(move |&(name, kind)| {
            let w = |i: usize| self.words.get(at + i).copied().unwrap_or(0);
            let f = |i: usize| f32::from_bits(w(i));
            let (value, len) = match kind {
                F32 => (Value::F32(f(0)), 1),
                U32 => (Value::U32(w(0)), 1),
                V3 => (Value::Vec3(Vec3::new(f(0), f(1), f(2))), 3),
            };
            at += len;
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

/// How often each query was asked (each count wraps at 2³², and may miss a
/// few calls when threads share the wrapper).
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
    /// Asymmetric `visible` answers that rounding decided (symmetric on
    /// the segment next to theirs), not violations.
    pub asymmetric_visible: u32,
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
        if self.asymmetric_visible > 0 {
            write!(f, ", {} asymmetric visible", self.asymmetric_visible)?;
        }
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

/// Call counters striped over banks of a cache line each, a caller's bank
/// chosen by its stack's address ([`CheckedScene::bank`]): threads sharing
/// the wrapper then write lines of their own. One set of counters written
/// by every thread made the convergence tests' renders 1.25 times as long
/// as on the bare scene (two threads on `paper` at 32×32; 1.03 with only
/// the `visible` counter left).
const BANKS: usize = 16;

/// One bank of call counters, alone on its cache line.
#[repr(align(64))]
struct Bank([AtomicU32; QUERIES]);

impl Bank {
    const fn new() -> Bank {
        Bank([const { AtomicU32::new(0) }; QUERIES])
    }
}

/// What `sample_emitter` has said about the scene's emitters.
#[derive(Clone, Copy)]
enum Presence {
    Unknown,
    Some,
    None,
}

/// Where a [`Record`] is.
#[derive(Clone, Copy)]
enum RecordState {
    Empty,
    Writing,
    Written,
}

/// One violation with its values, written once, by the first thread to
/// claim it.
struct Record {
    state: AtomicU32,
    contract: AtomicU32,
    words: [AtomicU32; WORDS],
}

impl Record {
    const fn new() -> Record {
        Record {
            state: AtomicU32::new(RecordState::Empty as u32),
            contract: AtomicU32::new(0),
            words: [const { AtomicU32::new(0) }; WORDS],
        }
    }

    /// Keeps the violation unless one is kept already.
    fn keep(&self, contract: Contract, values: &[Value]) {
        let (empty, writing) = (RecordState::Empty as u32, RecordState::Writing as u32);
        let claimed = self
            .state
            .compare_exchange(empty, writing, Relaxed, Relaxed);
        if claimed.is_ok() {
            self.contract.store(contract as u32, Relaxed);
            let words = values.iter().flat_map(|v| {
                let (words, len) = v.words();
                words.into_iter().take(len)
            });
            for (slot, word) in self.words.iter().zip(words) {
                slot.store(word, Relaxed);
            }
            self.state.store(RecordState::Written as u32, Release);
        }
    }

    /// The violation kept, once completely written.
    fn get(&self) -> Option<Violation> {
        (self.state.load(Acquire) == RecordState::Written as u32).then(|| Violation {
            contract: Contract::ALL[self.contract.load(Relaxed) as usize],
            words: core::array::from_fn(|i| self.words[i].load(Relaxed)),
        })
    }
}

/// How far the segment next to an asymmetric one lies, relative to the
/// segment's length and to its end points' coordinates: far beyond f32
/// rounding (~10⁻⁷ relative), near enough to ask about the same occluders.
/// One segment in 3.8 million of the near-mirror room's shadow rays grazed
/// a sphere 5·10⁻⁷ off its surface and was asymmetric; the fuzz scenes'
/// ray epsilon of 0 leaves shadow rays ending on surfaces, and the fuzzer
/// found segments 20 ulps long, and segments at 10⁴ whose 10⁻⁴ of their
/// length was 1 ulp of their coordinates.
const NEARBY: f32 = 1e-4;
const NEARBY_COORDINATES: f32 = 1e-5;

/// Bits no valid `ray_epsilon` has (a NaN): none seen yet.
const EPSILON_UNSET: u32 = u32::MAX;

/// A [`SceneQuery`] that checks the contracts of every call to the scene it
/// wraps (see [`Contract`]) and records the violations: per-contract
/// counts and the first one with its values, in a [`CheckReport`].
pub struct CheckedScene<S> {
    inner: S,
    calls: [Bank; BANKS],
    violations: [AtomicU32; Contract::ALL.len()],
    first: Record,
    asymmetries: AtomicU32,
    presence: AtomicU32,
    camera: AtomicU32,
    epsilon: AtomicU32,
    symmetry_period: u32,
}

impl<S> CheckedScene<S> {
    /// Wraps `inner` (a scene, or `&scene` to keep it).
    pub const fn new(inner: S) -> CheckedScene<S> {
        CheckedScene {
            inner,
            calls: [const { Bank::new() }; BANKS],
            violations: [const { AtomicU32::new(0) }; Contract::ALL.len()],
            first: Record::new(),
            asymmetries: AtomicU32::new(0),
            presence: AtomicU32::new(Presence::Unknown as u32),
            camera: AtomicU32::new(0),
            epsilon: AtomicU32::new(EPSILON_UNSET),
            symmetry_period: 1,
        }
    }

    /// The same wrapper checking [`Contract::VisibleSymmetric`] on every
    /// `period`-th `visible` call of a counter bank only (the first
    /// included; 0 counts as 1): of a single thread's calls, every
    /// `period`-th.
    /// Asking the other way round doubles the cost of shadow rays, a third
    /// of a path tracer's time; long multi-pass renders, which ask the same
    /// scene the same kind of questions millions of times, lose little by
    /// sampling them.
    pub const fn checking_symmetry_every(mut self, period: u32) -> CheckedScene<S> {
        self.symmetry_period = if period == 0 { 1 } else { period };
        self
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
        let c = |q: Query| {
            self.calls.iter().fold(0u32, |n, bank| {
                n.wrapping_add(bank.0[q as usize].load(Relaxed))
            })
        };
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
            asymmetric_visible: self.asymmetries.load(Relaxed),
            first: self.first.get(),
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

    /// The caller's bank of call counters. Each thread runs on a stack of
    /// its own, megabytes from the others' (2 MiB by default with std), so
    /// the stack address in 2-MiB units picks different banks for threads
    /// spawned together; a thread whose stack crosses such a boundary uses
    /// two, and threads whose units collide modulo [`BANKS`] share one, as
    /// every thread did before the striping. A single thread's counts are
    /// exact whatever banks it uses (no other thread writes them), and at
    /// a fixed call depth it keeps to one, so its every-n-th symmetry
    /// check is exact too.
    fn bank(&self) -> &Bank {
        let here = 0u8;
        let unit = core::ptr::addr_of!(here).addr() >> 21;
        &self.calls[unit % BANKS]
    }

    /// Counts a call in the caller's bank; returns how many came before it
    /// there. A load and a store, not an atomic increment: threads sharing
    /// a bank may lose a few counts, but do not wait on each other for
    /// every query (that cost two threads a third of their speed).
    fn count(&self, query: Query) -> u32 {
        let counter = &self.bank().0[query as usize];
        let before = counter.load(Relaxed);
        counter.store(before.wrapping_add(1), Relaxed);
        before
    }

    fn violate(&self, contract: Contract, values: &[Value]) {
        let count = &self.violations[contract as usize];
        // Saturating, so that a count never wraps back to "clean".
        let _ = count.fetch_update(Relaxed, Relaxed, |n| n.checked_add(1));
        self.first.keep(contract, values);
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
            || [id, F(hit.distance), F(t_max)],
        );
        let finite = is_finite3(hit.position) && is_finite3(hit.normal);
        self.check(finite, Contract::HitFinite, || {
            [id, V(hit.position), V(hit.normal)]
        });
        if finite && hit.distance.is_finite() && is_finite3(ray.origin) {
            let on_ray = ray.at(hit.distance);
            let scale = ray.origin.abs().max_element() + hit.distance.abs();
            let off = (hit.position - on_ray).abs().max_element();
            self.check(off <= ON_RAY_TOLERANCE * scale, Contract::HitOnRay, || {
                [id, F(hit.distance), V(hit.position), V(on_ray)]
            });
        }
        let m = &hit.material;
        self.check(material_is_valid(m), Contract::HitMaterial, || {
            let n = F(m.glossiness);
            [id, V(m.diffuse), V(m.specular), n, V(m.emission)]
        });
    }

    fn check_presence(&self, some: bool) {
        let seen = if some { Presence::Some } else { Presence::None } as u32;
        let unknown = Presence::Unknown as u32;
        self.check(
            first_stored(&self.presence, unknown, seen) == seen,
            Contract::EmitterPresence,
            || [Value::U32(some as u32)],
        );
    }

    fn check_camera(&self, camera: &Camera) {
        let print = fingerprint(camera);
        // The camera is asked for many times per path: one that prints as
        // the first did is the camera checked (and, if invalid, reported)
        // then.
        if self.camera.load(Relaxed) == print {
            return;
        }
        let valid = camera.width() > 0
            && camera.height() > 0
            && is_finite3(camera.position)
            && is_unit(camera.forward())
            && camera.film_area() > 0.0
            && camera.film_area().is_finite();
        let same = first_stored(&self.camera, 0, print) == print;
        self.check(valid && same, Contract::Camera, || {
            let size = [camera.width(), camera.height()].map(Value::U32);
            let area = F(camera.film_area());
            [
                size[0],
                size[1],
                area,
                V(camera.position),
                V(camera.forward()),
            ]
        });
    }
}

/// The value `cell` holds, storing `value` first if it holds `unset`. Reads
/// before it writes: threads that share the wrapper then share the cache
/// line, where a compare-and-swap on every call would bounce it.
fn first_stored(cell: &AtomicU32, unset: u32, value: u32) -> u32 {
    match cell.load(Relaxed) {
        held if held != unset => held,
        _ => match cell.compare_exchange(unset, value, Relaxed, Relaxed) {
            Ok(_) => value,
            Err(held) => held,
        },
    }
}

/// Unit length within [`UNIT_TOLERANCE`] (false for NaN).
fn is_unit(v: Vec3) -> bool {
    (v.length() - 1.0).abs() <= UNIT_TOLERANCE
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

/// A non-zero FNV-1a hash (a word at a time) of everything the kernel reads
/// from a camera.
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
    let hash = words
        .iter()
        .fold(0x811c_9dc5u32, |h, &w| (h ^ w).wrapping_mul(0x0100_0193));
    hash | 1
}

impl<S: SceneQuery> CheckedScene<S> {
    /// Whether `visible` is symmetric on a segment next to [a, b]: moved
    /// inward at both ends by [`NEARBY`] of its length or
    /// [`NEARBY_COORDINATES`] of its coordinates, whichever is more, and
    /// aside by half that, toward one of four sides (an end on a surface,
    /// a segment in a surface's plane or grazing a sphere leaves it on at
    /// least one). A segment too short for that is rounding's, as is one
    /// with no length or no finite end (the caller's violation, if any, is
    /// recorded).
    fn symmetric_nearby(&self, a: Vec3, b: Vec3) -> bool {
        let d = b - a;
        let Some(direction) = try_normalize(d) else {
            return true;
        };
        let length = d.length();
        let coordinates = a.abs().max_element().max(b.abs().max_element());
        let step = (NEARBY * length).max(NEARBY_COORDINATES * coordinates);
        if !(2.0 * step < length) {
            return true;
        }
        let frame = Frame::from_normal(direction);
        let inward = direction * step;
        [frame.s, -frame.s, frame.t, -frame.t].iter().any(|&side| {
            let aside = side * (0.5 * step);
            let (a, b) = (a + inward + aside, b - inward + aside);
            self.inner.visible(a, b) == self.inner.visible(b, a)
        })
    }
}

impl<S: SceneQuery> SceneQuery for CheckedScene<S> {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        self.count(Query::Intersect);
        self.check(
            is_finite3(ray.origin) && is_unit(ray.direction),
            Contract::RayValid,
            || [V(ray.origin), V(ray.direction)],
        );
        let hit = self.inner.intersect(ray, t_max);
        if let Some(hit) = &hit {
            self.count(Query::Hit);
            self.check_hit(ray, t_max, hit);
        }
        hit
    }

    // `x % n == 0` rather than `is_multiple_of` (Rust 1.87) for the
    // workspace's rust-version 1.85.
    #[allow(clippy::manual_is_multiple_of)]
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        let before = self.count(Query::Visible);
        self.check(
            is_finite3(a) && is_finite3(b),
            Contract::SegmentFinite,
            || [V(a), V(b)],
        );
        let forward = self.inner.visible(a, b);
        if before % self.symmetry_period == 0 && forward != self.inner.visible(b, a) {
            if self.symmetric_nearby(a, b) {
                self.asymmetries.fetch_add(1, Relaxed);
            } else {
                self.violate(
                    Contract::VisibleSymmetric,
                    &[V(a), V(b), Value::U32(forward as u32)],
                );
            }
        }
        forward
    }

    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        self.count(Query::SampleEmitter);
        self.check(
            u.iter().all(|x| (0.0..1.0).contains(x)),
            Contract::UniformsInRange,
            || [V(Vec3::from_array(u))],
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
                let id = Value::U32(s.primitive);
                [id, V(s.position), V(s.normal), V(s.radiance), F(s.pdf_area)]
            });
            if valid {
                let pdf = self.inner.emitter_pdf(s.primitive, s.position);
                let agree = (pdf - s.pdf_area).abs() <= PDF_TOLERANCE * s.pdf_area;
                self.check(agree, Contract::EmitterPdfAgrees, || {
                    [Value::U32(s.primitive), F(s.pdf_area), F(pdf)]
                });
            }
        }
        sample
    }

    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
        self.count(Query::EmitterPdf);
        let id = Value::U32(primitive);
        self.check(is_finite3(position), Contract::PdfPositionFinite, || {
            [id, V(position)]
        });
        let pdf = self.inner.emitter_pdf(primitive, position);
        self.check(
            pdf >= 0.0 && pdf.is_finite(),
            Contract::EmitterPdfValue,
            || [id, F(pdf)],
        );
        self.check(
            !(pdf > 0.0 && self.presence.load(Relaxed) == Presence::None as u32),
            Contract::EmitterPdfWithoutEmitters,
            || [id, F(pdf)],
        );
        pdf
    }

    fn emitter_preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        let preimage = self.inner.emitter_preimage(primitive, position)?;
        let (lo, hi) = preimage.select;
        let [u1, u2] = preimage.point;
        let in_cube = 0.0 <= lo && lo < hi && hi <= 1.0 && (0.0..1.0).contains(&u1);
        let in_cube = in_cube && (0.0..1.0).contains(&u2);
        let u0 = 0.5 * (lo + hi);
        let sampled = if in_cube {
            self.inner.sample_emitter([u0, u1, u2])
        } else {
            None
        };
        // A sampler that gives nothing there breaks another contract
        // (`EmitterPresence`), which its own check reports.
        let scale = position.abs().max_element().max(self.inner.ray_epsilon());
        let agree = in_cube
            && sampled.is_none_or(|s| {
                s.primitive == primitive
                    && (s.position - position).abs().max_element() <= 1e-3 * scale
            });
        self.check(agree, Contract::EmitterPreimage, || {
            [
                Value::U32(primitive),
                V(position),
                V(Vec3::new(lo, hi, u1)),
                V(sampled.map_or(Vec3::NAN, |s| s.position)),
            ]
        });
        Some(preimage)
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
            first_stored(&self.epsilon, EPSILON_UNSET, epsilon.to_bits())
        } else {
            self.epsilon.load(Relaxed)
        };
        self.check(
            valid && first == epsilon.to_bits(),
            Contract::RayEpsilon,
            || [F(epsilon), F(f32::from_bits(first))],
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
