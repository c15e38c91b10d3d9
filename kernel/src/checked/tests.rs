use super::*;
use crate::analytic::{AnalyticScene, Sphere, glossy_box};
use crate::material::Material;
use crate::pt::PathTracer;
use crate::sampler::{PcgSampler, Sampler};
use core::cell::Cell;
use glam::Vec2;

/// The glossy box, answering wrongly in the way `flaw` names (one of the
/// scene's contracts), every third call (`visible`: always, upward).
struct Liar {
    scene: AnalyticScene<'static>,
    other_camera: Camera,
    flaw: Contract,
    calls: Cell<u32>,
}

impl Liar {
    fn new(flaw: Contract) -> Liar {
        Liar {
            scene: glossy_box::scene(8, 6).unwrap(),
            other_camera: glossy_box::camera(8, 7).unwrap(),
            flaw,
            calls: Cell::new(0),
        }
    }

    /// True every third call when the flaw is `contract`.
    fn lies(&self, contract: Contract) -> bool {
        let k = self.calls.get();
        self.calls.set(k + 1);
        self.flaw == contract && k % 3 == 2
    }
}

impl SceneQuery for Liar {
    fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
        let mut hit = self.scene.intersect(ray, t_max)?;
        if self.lies(Contract::HitDistance) {
            // On the ray still, at its origin.
            hit.distance = 0.0;
            hit.position = ray.origin;
        }
        if self.lies(Contract::HitFinite) {
            hit.normal.x = f32::NAN;
        }
        if self.lies(Contract::HitOnRay) {
            hit.position += Vec3::Y * 0.01;
        }
        if self.lies(Contract::HitMaterial) {
            hit.material.specular = Vec3::splat(0.5);
            hit.material.glossiness = 0.0;
        }
        Some(hit)
    }
    fn visible(&self, a: Vec3, b: Vec3) -> bool {
        // Asymmetric: lies upward, always (a flaw of the geometry, not of
        // rounding, which the segment next to it would not share).
        let lie = a.y < b.y && self.flaw == Contract::VisibleSymmetric;
        self.scene.visible(a, b) != lie
    }
    fn sample_emitter(&self, u: [f32; 3]) -> Option<EmitterSample> {
        if self.lies(Contract::EmitterPresence) {
            return None;
        }
        let mut s = self.scene.sample_emitter(u)?;
        if self.lies(Contract::EmitterSample) {
            s.radiance = -s.radiance;
        }
        if self.lies(Contract::EmitterPdfAgrees) {
            s.pdf_area *= 2.0;
        }
        Some(s)
    }
    fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
        // Not at the lamp (7), which the wrapper queries at each sample.
        if primitive != 7 && self.lies(Contract::EmitterPdfValue) {
            return -1.0;
        }
        self.scene.emitter_pdf(primitive, position)
    }
    fn emitter_preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        let mut p = self.scene.emitter_preimage(primitive, position)?;
        if self.lies(Contract::EmitterPreimage) {
            // Half the lamp away.
            p.point[0] = (p.point[0] + 0.5) % 1.0;
        }
        Some(p)
    }
    fn camera(&self) -> &Camera {
        if self.lies(Contract::Camera) {
            &self.other_camera
        } else {
            self.scene.camera()
        }
    }
    fn ray_epsilon(&self) -> f32 {
        if self.lies(Contract::RayEpsilon) {
            2e-4
        } else {
            self.scene.ray_epsilon()
        }
    }
}

/// A few thousand path-traced samples and shadow rays through `scene`.
fn exercise<S: SceneQuery>(scene: &S) {
    let mut rng = PcgSampler::new(9, 0);
    let tracer = PathTracer::default();
    for _ in 0..3000 {
        let film = Vec2::new(rng.next_f32() * 8.0, rng.next_f32() * 6.0);
        tracer.sample_film(scene, film, &mut rng);
    }
    for _ in 0..300 {
        let a = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() * 2.0, 0.0);
        let b = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() * 2.0, 0.5);
        scene.visible(a, b);
        scene.emitter_pdf(rng.next_u32() % 8, a);
        if let Some(s) = scene.sample_emitter(rng.next_3()) {
            scene.emitter_preimage(s.primitive, s.position);
        }
    }
}

/// The honest scene is clean and every query was counted.
#[test]
fn an_honest_scene_is_clean() {
    let scene = CheckedScene::new(Liar::new(Contract::RayValid));
    exercise(&scene);
    scene.assert_clean();
    let report = scene.report();
    assert_eq!(report.first, None);
    let c = report.calls;
    assert!(
        c.intersect > 3000 && c.hits > 3000 && c.visible > 300,
        "{report}"
    );
    assert!(c.sample_emitter > 1000 && c.emitter_samples == c.sample_emitter);
    assert!(c.emitter_pdf > 300 && c.camera > 0, "{report}");
    assert!(report.to_string().starts_with("0 violations in"));
}

/// Each flaw of the scene is caught as its own contract, and only that
/// one; the first violation names it with the offending values.
#[test]
fn each_flaw_is_caught_as_its_contract() {
    for flaw in Contract::ALL.into_iter().filter(|c| !c.binds_caller()) {
        if flaw == Contract::EmitterPdfWithoutEmitters {
            continue; // below: it needs a scene without emitters
        }
        let scene = CheckedScene::new(Liar::new(flaw));
        exercise(&scene);
        let report = scene.report();
        assert!(report.count(flaw) > 0, "{flaw:?} not caught: {report}");
        assert_eq!(report.total(), report.count(flaw) as u64, "{report}");
        let first = report.first.unwrap();
        assert_eq!(first.contract(), flaw);
        let text = first.to_string();
        assert!(text.starts_with(&format!("{flaw:?} (scene: ")), "{text}");
        let names: Vec<_> = first.values().map(|(name, _)| name).collect();
        assert!(!names.is_empty());
        if flaw == Contract::HitDistance {
            assert_eq!(first.value("distance"), Some(Value::F32(0.0)));
        }
        if flaw == Contract::EmitterPdfAgrees {
            let (Some(Value::F32(sampled)), Some(Value::F32(queried))) =
                (first.value("pdf_area"), first.value("emitter_pdf"))
            else {
                panic!("{first}");
            };
            assert_eq!(sampled, 2.0 * queried);
        }
        assert!(!scene.is_clean());
        let panic = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| scene.assert_clean()))
            .unwrap_err();
        let message = panic.downcast_ref::<std::string::String>().unwrap();
        assert!(message.contains(&format!("{flaw:?}")), "{message}");
    }
}

/// A scene whose `sample_emitter` is `None` but whose `emitter_pdf` is not 0.
#[test]
fn a_density_without_emitters_is_caught() {
    struct Phantom(AnalyticScene<'static>);
    impl SceneQuery for Phantom {
        fn intersect(&self, ray: &Ray, t_max: f32) -> Option<Hit> {
            self.0.intersect(ray, t_max)
        }
        fn visible(&self, a: Vec3, b: Vec3) -> bool {
            self.0.visible(a, b)
        }
        fn sample_emitter(&self, _: [f32; 3]) -> Option<EmitterSample> {
            None
        }
        fn emitter_pdf(&self, primitive: u32, position: Vec3) -> f32 {
            self.0.emitter_pdf(primitive, position)
        }
        fn camera(&self) -> &Camera {
            self.0.camera()
        }
    }
    let scene = CheckedScene::new(Phantom(glossy_box::scene(8, 6).unwrap()));
    exercise(&scene);
    let report = scene.report();
    assert!(
        report.count(Contract::EmitterPdfWithoutEmitters) > 0,
        "{report}"
    );
    assert_eq!(
        report.total(),
        report.count(Contract::EmitterPdfWithoutEmitters) as u64
    );
}

/// The caller's side: a ray that is not unit or starts at NaN, shadow-ray
/// ends and densities at non-finite points, uniforms outside [0, 1) are
/// the caller's violations, recorded without disturbing the answers.
#[test]
fn the_callers_side_is_checked_too() {
    let plain = glossy_box::scene(8, 6).unwrap();
    let scene = CheckedScene::new(plain);
    let ray = Ray::new(Vec3::new(0.0, 1.0, 3.6), Vec3::new(0.0, 0.0, -2.0));
    assert_eq!(
        scene.intersect(&ray, f32::INFINITY),
        plain.intersect(&ray, f32::INFINITY)
    );
    let nan = Vec3::splat(f32::NAN);
    scene.intersect(&Ray::new(nan, Vec3::Z), 1.0);
    scene.visible(nan, Vec3::ONE);
    assert_eq!(
        scene.sample_emitter([1.0, 0.5, 0.5]),
        plain.sample_emitter([1.0, 0.5, 0.5])
    );
    scene.emitter_pdf(7, nan);
    let report = scene.report();
    let expected = [
        (Contract::RayValid, 2),
        (Contract::SegmentFinite, 1),
        (Contract::UniformsInRange, 1),
        (Contract::PdfPositionFinite, 1),
    ];
    for (contract, n) in expected {
        assert!(contract.binds_caller());
        assert_eq!(report.count(contract), n, "{report}");
    }
    assert_eq!(report.total(), 5, "{report}");
    let first = report.first.unwrap();
    assert_eq!(first.contract(), Contract::RayValid);
    let direction = Vec3::new(0.0, 0.0, -2.0);
    assert_eq!(first.value("direction"), Some(Value::Vec3(direction)));
    assert!(first.to_string().contains("(caller: "));
}

/// Through the wrapper the render is the render without it, bit for bit;
/// the wrapper is `Sync` and can wrap a reference.
#[test]
fn the_wrapper_changes_nothing() {
    fn sync<T: Sync>(_: &T) {}
    fn render<S: SceneQuery>(scene: &S) -> Vec<(u32, [u32; 3])> {
        let mut out = Vec::new();
        let mut sampler = PcgSampler::new(5, 0);
        PathTracer::default().render_pixels(scene, &mut sampler, 16, 0..48, |pixel, rgb| {
            out.push((pixel, rgb.to_array().map(f32::to_bits)))
        });
        out
    }
    let scene = glossy_box::scene(8, 6).unwrap();
    let checked = CheckedScene::new(&scene);
    sync(&checked);
    assert_eq!(render(&scene), render(&checked));
    checked.assert_clean();
    assert_eq!(checked.into_inner(), &scene);
}

/// Counts saturate instead of wrapping to "clean", and the first violation
/// stays the first.
#[test]
fn counts_saturate_and_the_first_stays() {
    let scene = CheckedScene::new(glossy_box::scene(8, 6).unwrap());
    scene.violations[Contract::HitOnRay as usize].store(u32::MAX - 1, Relaxed);
    scene.sample_emitter([2.0, 0.0, 0.0]);
    for _ in 0..3 {
        scene.violate(Contract::HitOnRay, &[]);
    }
    let report = scene.report();
    assert_eq!(report.count(Contract::HitOnRay), u32::MAX);
    assert_eq!(report.first.unwrap().contract(), Contract::UniformsInRange);
    let u = Vec3::new(2.0, 0.0, 0.0);
    assert_eq!(report.first.unwrap().value("u"), Some(Value::Vec3(u)));
    assert!(!report.is_clean());
}

/// An asymmetric answer that rounding decided (a shadow ray grazing a
/// sphere 5·10⁻⁷ off its surface, found in the near-mirror room) is counted
/// but is no violation: the segment next to it is symmetric.
#[test]
fn rounding_asymmetries_are_counted_not_violations() {
    let mirror = Material::glossy(Vec3::splat(0.05), Vec3::splat(0.9), 1e5);
    let sphere = [Sphere::new(Vec3::new(-0.45, 0.45, -0.35), 0.45, mirror)];
    let scene = AnalyticScene::new(&sphere, &[], glossy_box::camera(8, 6).unwrap());
    let a = Vec3::new(-2.9467762e-2, 1e-4, -2.832912e-1);
    let b = Vec3::new(5.132915e-2, 1.9799, -1.2483411e-1);
    assert_ne!(scene.visible(a, b), scene.visible(b, a));
    let checked = CheckedScene::new(scene);
    checked.visible(a, b);
    let report = checked.report();
    assert_eq!(report.asymmetric_visible, 1);
    assert!(
        report.to_string().contains("1 asymmetric visible"),
        "{report}"
    );
    checked.assert_clean();
}

/// Checking every n-th call only: the calls between go unchecked.
#[test]
fn symmetry_checks_can_be_sampled() {
    let (a, b) = (Vec3::new(0.1, 0.2, 0.3), Vec3::new(-0.2, 1.5, 0.1));
    for (every, caught) in [(3, 100), (0, 300), (1, 300)] {
        let liar = Liar::new(Contract::VisibleSymmetric);
        let scene = CheckedScene::new(liar).checking_symmetry_every(every);
        for _ in 0..300 {
            scene.visible(a, b);
        }
        let report = scene.report();
        assert_eq!(report.count(Contract::VisibleSymmetric), caught, "{report}");
        assert_eq!((report.calls.visible, report.asymmetric_visible), (300, 0));
        let first = report.first.unwrap();
        assert_eq!(first.value("a"), Some(Value::Vec3(a)));
        assert!(
            first.to_string().contains("b = (-2e-1, 1.5e0, 1e-1)"),
            "{first}"
        );
    }
}
