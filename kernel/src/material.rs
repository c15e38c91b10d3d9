//! Materials of docs/method.md §4: diffuse `k_d / π`, plus Cook–Torrance without
//! Fresnel (eq. 9–11, Beckmann with α = 1/n), plus one-sided emission.
//!
//! Every function takes the [`Relaxation`] of the level it serves: the replica
//! levels evaluate the same material at `n · scale` (docs/method.md §4), so
//! sampling, evaluation and pdf must agree on the scaled value. Level 0, the
//! real scene, passes [`Relaxation::NONE`].
//!
//! Conventions (pbrt's): `wo` points from the surface toward the previous
//! vertex (the viewer on a camera path), `wi` toward the next (the light).
//! Both are unit vectors. `normal` is the geometric normal on either side of
//! the surface: the material is two-sided for reflection and transmits
//! nothing, so `wo` and `wi` on opposite sides give 0.

use crate::math::{Frame, cosine_hemisphere, turn_fraction};
use core::f32::consts::{FRAC_1_PI, PI};
use glam::Vec3;

/// `exp(-x)` for `x` above this is below the smallest normal f32; past it the
/// Beckmann distribution is taken as exactly 0. This also keeps
/// `n² / (π cos⁴θ_h)` finite: with `n ≥ 10⁻²`, `n² tan²θ_h ≤ 80` implies
/// `cos θ_h ≥ 10⁻³`.
const BECKMANN_EXPONENT_CUTOFF: f32 = 80.0;

/// Cosines (N·L, N·V) at or below this count as tangent: f and pdf are both
/// 0 there. Below it the diffuse pdf (1 − p_glossy)·N·L/π, with
/// 1 − p_glossy ≥ 2⁻²⁵, could underflow f32 while f = k_d/π stays positive
/// (`brdf` fuzz finding crash-5e334f5a, N·L = 2·10⁻⁴⁴): a direction no
/// sampler could produce with f > 0. The directions cut off span a solid
/// angle ~10⁻³⁰ sr and carry ~10⁻⁶⁰ of a cosine-weighted lobe.
const MIN_COSINE: f32 = 1e-30;

/// How far a level relaxes the scene's materials: every glossiness n is
/// evaluated at `n · glossiness_scale` (docs/method.md §4), or, blended, as
/// the mixture (1 − w)·lobe(n) + w·lobe(n · glossiness_scale) of the real
/// lobe and the scaled one (§18), w the rough weight. A value rather than
/// a bare `f32`, so that a level's scale cannot be confused with a
/// glossiness, an angle or a probability on its way through the samplers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Relaxation {
    glossiness_scale: f32,
    /// w in [0, 1]: 1 is the paper's relaxation (the scaled lobe alone).
    rough_weight: f32,
}

impl Relaxation {
    /// The real scene (level 0): glossiness unchanged.
    pub const NONE: Relaxation = Relaxation {
        glossiness_scale: 1.0,
        rough_weight: 1.0,
    };

    /// Every glossiness multiplied by `scale` (n_k / n_M for level k). Any
    /// value is kept as given: the materials stay finite for 0, tiny, huge
    /// and NaN scales (tested), and the ladder never makes such values.
    pub const fn with_glossiness_scale(scale: f32) -> Relaxation {
        Relaxation {
            glossiness_scale: scale,
            rough_weight: 1.0,
        }
    }

    /// The real lobe blended with the lobe at `scale` times its
    /// glossiness, `rough_weight` (clamped to [0, 1], NaN read as 1) on
    /// the latter. Neighbouring levels of a blended ladder weigh a path
    /// within a bounded factor per glossy vertex, whatever its geometry
    /// (docs/method.md §18), where scaled levels differ by the square of
    /// their glossiness ratio at every sharp vertex (§17).
    pub fn blend(scale: f32, rough_weight: f32) -> Relaxation {
        let w = if rough_weight.is_nan() {
            1.0
        } else {
            rough_weight.clamp(0.0, 1.0)
        };
        Relaxation {
            glossiness_scale: scale,
            rough_weight: w,
        }
    }

    /// The weight of the scaled lobe: 1 unless blended.
    pub const fn rough_weight(self) -> f32 {
        self.rough_weight
    }

    /// The factor applied to every glossiness.
    pub const fn glossiness_scale(self) -> f32 {
        self.glossiness_scale
    }

    /// The relaxed value of glossiness `n`; of a blend, the glossiness of
    /// the lobe that carries most of the weight (what a perturbation sizes
    /// its angle by: any function of the level keeps the transition
    /// densities symmetric in the two paths).
    pub fn glossiness(self, n: f32) -> f32 {
        if self.rough_weight >= 0.5 {
            n * self.glossiness_scale
        } else {
            n
        }
    }

    /// The glossy lobes as (glossiness, weight): the real one and the
    /// scaled one; a weight of 0 is a lobe not evaluated (the paper's
    /// relaxation has only the scaled one, evaluated exactly as before).
    fn lobes(self, n: f32) -> [(f32, f32); 2] {
        let w = self.rough_weight;
        [(n, 1.0 - w), (n * self.glossiness_scale, w)]
    }

    /// Σ weight · `lobe(glossiness)` over the lobes of weight > 0.
    fn mix(self, n: f32, lobe: impl Fn(f32) -> f32) -> f32 {
        self.lobes(n)
            .iter()
            .filter(|(_, w)| *w > 0.0)
            .map(|&(n, w)| w * lobe(n))
            .sum()
    }
}

/// A surface material. `diffuse + specular ≤ 1` per channel keeps it energy
/// conserving (the scene loader enforces it; the kernel only needs it to be
/// finite and non-negative).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// k_d: diffuse albedo (RGB).
    pub diffuse: Vec3,
    /// k_s: weight of the Cook–Torrance lobe (RGB).
    pub specular: Vec3,
    /// n: Beckmann glossiness (α = 1/n); larger is sharper. Unused when
    /// `specular` is zero.
    pub glossiness: f32,
    /// L_e: radiance emitted from the front face (the side the geometric
    /// normal points to), uniform in direction.
    pub emission: Vec3,
}

/// One direction drawn by [`Material::sample`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialSample {
    /// Unit direction toward the next vertex.
    pub wi: Vec3,
    /// f(wo, wi): the full material value (all lobes), RGB.
    pub value: Vec3,
    /// Mixture density of `wi` with respect to solid angle (all lobes), > 0.
    pub pdf: f32,
}

impl Material {
    /// Absorbs everything and emits nothing.
    pub const BLACK: Material = Material {
        diffuse: Vec3::ZERO,
        specular: Vec3::ZERO,
        glossiness: 1.0,
        emission: Vec3::ZERO,
    };

    /// A Lambertian material of albedo k_d.
    pub const fn diffuse(albedo: Vec3) -> Material {
        Material {
            diffuse: albedo,
            ..Material::BLACK
        }
    }

    /// Diffuse k_d plus a Cook–Torrance lobe of weight k_s and glossiness n (docs/method.md §4).
    pub const fn glossy(diffuse: Vec3, specular: Vec3, glossiness: f32) -> Material {
        Material {
            diffuse,
            specular,
            glossiness,
            emission: Vec3::ZERO,
        }
    }

    /// An emitter that reflects nothing.
    pub const fn emitter(emission: Vec3) -> Material {
        Material {
            emission,
            ..Material::BLACK
        }
    }

    /// True when the front face emits.
    pub fn is_emissive(&self) -> bool {
        self.emission.max_element() > 0.0
    }

    /// True when the material reflects anything (a pure emitter absorbs).
    pub fn reflects(&self) -> bool {
        self.diffuse.max_element() > 0.0 || self.has_glossy_lobe()
    }

    /// True when the Cook–Torrance lobe has weight.
    pub fn has_glossy_lobe(&self) -> bool {
        self.specular.max_element() > 0.0
    }

    /// Radiance leaving the surface toward `w` (unit) given the geometric
    /// normal: `emission` on the front side, zero behind.
    pub fn emitted(&self, normal: Vec3, w: Vec3) -> Vec3 {
        if normal.dot(w) > 0.0 {
            self.emission
        } else {
            Vec3::ZERO
        }
    }

    /// The largest channel of the diffuse reflectance and of the glossy
    /// lobe's (0 without one): the lobes' weights for choosing between them
    /// ([`Material::glossy_lobe_probability`]) and, summed, for continuing a
    /// path (kernel/src/generator.rs, `extend_probability`).
    pub fn lobe_weights(&self) -> (f32, f32) {
        let d = self.diffuse.max_element().max(0.0);
        let s = if self.has_glossy_lobe() {
            self.specular.max_element().max(0.0)
        } else {
            0.0
        };
        (d, s)
    }

    /// Probability of choosing the glossy lobe when sampling, proportional to
    /// the lobes' largest channels ([`Material::lobe_weights`]), but below 1
    /// whenever the material has a diffuse lobe: a diffuse weight under
    /// 2⁻²⁴ of the glossy one would round the ratio to 1 and leave the
    /// diffuse lobe, which makes f > 0 over the whole hemisphere, with pdf 0
    /// outside the glossy lobe (found by the `brdf` fuzz target).
    ///
    /// Not the luminance: the pdf of a coloured material is then the pdf of
    /// the grey one of its largest channels, so its f·cos/pdf in any channel
    /// is at most the grey one's. By luminance a saturated diffuse lobe
    /// beside a grey glossy one was drawn as rarely as its luminance says:
    /// the Cornell red (0.63, 0.065, 0.05) under a specular 0.3 weighed 1.8
    /// times the grey bound in red on every diffuse draw
    /// (`coloured_lobes_weigh_no_more_than_their_grey_bound`,
    /// kernel/src/material/tests.rs).
    pub fn glossy_lobe_probability(&self) -> f32 {
        let (d, s) = self.lobe_weights();
        let p = if d + s > 0.0 { s / (d + s) } else { 0.0 };
        if self.diffuse.max_element() > 0.0 {
            p.min(1.0 - f32::EPSILON / 2.0)
        } else {
            p
        }
    }

    /// f(wo, wi), RGB. Zero when the directions are on opposite sides of the
    /// surface or either is tangent (cosine ≤ 10⁻³⁰).
    pub fn eval(&self, normal: Vec3, wo: Vec3, wi: Vec3, relaxation: Relaxation) -> Vec3 {
        let Some(g) = Geometry::new(normal, wo, wi) else {
            return Vec3::ZERO;
        };
        let mut f = self.diffuse * FRAC_1_PI;
        if self.has_glossy_lobe() {
            f += self.specular * relaxation.mix(self.glossiness, |n| g.cook_torrance(n));
        }
        f
    }

    /// Mixture density of sampling `wi` given `wo`, with respect to solid
    /// angle: exactly the density of [`Material::sample`].
    pub fn pdf(&self, normal: Vec3, wo: Vec3, wi: Vec3, relaxation: Relaxation) -> f32 {
        let Some(g) = Geometry::new(normal, wo, wi) else {
            return 0.0;
        };
        let p_glossy = self.glossy_lobe_probability();
        let mut pdf = 0.0;
        if p_glossy < 1.0 {
            pdf += (1.0 - p_glossy) * g.nl * FRAC_1_PI;
        }
        if p_glossy > 0.0 {
            pdf += p_glossy * relaxation.mix(self.glossiness, |n| g.beckmann_reflection_pdf(n));
        }
        pdf
    }

    /// Draws `wi` from the mixture: a lobe with probability proportional to
    /// its largest channel, then cosine-weighted (diffuse) or a Beckmann half
    /// vector with density D(h)(N·H) mirrored about `h` (glossy; of a blend,
    /// the real lobe when u₀ < p_glossy·(1 − w), else the scaled one). `u` are
    /// three independent uniforms in [0, 1). `None` when the draw leaves the
    /// hemisphere or the material does not reflect.
    pub fn sample(
        &self,
        normal: Vec3,
        wo: Vec3,
        u: [f32; 3],
        relaxation: Relaxation,
    ) -> Option<MaterialSample> {
        if !self.reflects() {
            return None;
        }
        let frame = side_frame(normal, wo);
        let p_glossy = self.glossy_lobe_probability();
        let wi = if u[0] < p_glossy {
            let [real, rough] = relaxation.lobes(self.glossiness);
            let n = if u[0] < p_glossy * real.1 {
                real.0
            } else {
                rough.0
            };
            let h = sample_beckmann_half_vector(n, u[1], u[2]);
            let h = frame.to_world(h);
            2.0 * wo.dot(h) * h - wo
        } else {
            frame.to_world(cosine_hemisphere(u[1], u[2]))
        };
        let wi = crate::math::try_normalize(wi)?;
        let pdf = self.pdf(normal, wo, wi, relaxation);
        let value = self.eval(normal, wo, wi, relaxation);
        if pdf > 0.0 && pdf.is_finite() {
            Some(MaterialSample { wi, value, pdf })
        } else {
            None
        }
    }
}

/// Where in [`Material::sample`]'s unit cube a direction comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SamplePreimage {
    /// The interval of `u[0]` that picks the lobe.
    pub lobe: (f32, f32),
    /// `u[1]`, `u[2]` of that lobe's map.
    pub u: [f32; 2],
}

impl Material {
    /// The inverse of [`Material::sample`]: draws `u` that give `wi` from
    /// `wo`, from their distribution given `wi` when `u` is uniform. A
    /// direction several lobes can make came from each with probability
    /// its share of pdf(wi) (p_g·p_glossy(wi) for the glossy one, split
    /// between a blend's two lobes by their weights), decided by `choose`
    /// (uniform in [0, 1)). `None` when no lobe makes `wi`, or only a
    /// glossy draw beyond the sampler's clamp of u₁ would.
    pub fn sample_preimage(
        &self,
        normal: Vec3,
        wo: Vec3,
        wi: Vec3,
        relaxation: Relaxation,
        choose: f32,
    ) -> Option<SamplePreimage> {
        let g = Geometry::new(normal, wo, wi)?;
        let p_glossy = self.glossy_lobe_probability();
        let [real, rough] = relaxation.lobes(self.glossiness);
        // The lobes' shares of pdf(wi), and the intervals of u₀ that pick
        // them: [0, p_g·(1 − w)) the real lobe, [p_g·(1 − w), p_g) the
        // scaled one (the whole of [0, p_g) unblended, w = 1).
        let split = p_glossy * real.1;
        let share = |(n, w): (f32, f32)| {
            if p_glossy > 0.0 && w > 0.0 {
                p_glossy * w * g.beckmann_reflection_pdf(n)
            } else {
                0.0
            }
        };
        let (real_share, rough_share) = (share(real), share(rough));
        let glossy = real_share + rough_share;
        let diffuse = if p_glossy < 1.0 {
            (1.0 - p_glossy) * g.nl * FRAC_1_PI
        } else {
            0.0
        };
        let total = glossy + diffuse;
        if !(total > 0.0 && total.is_finite()) {
            return None;
        }
        let frame = side_frame(normal, wo);
        if choose * total < glossy {
            let (n, lobe) = if choose * total < real_share {
                (real.0, (0.0, split))
            } else {
                (rough.0, (split, p_glossy))
            };
            let (_, _, tan2) = g.half?;
            let h = crate::math::try_normalize(wo + wi)?;
            let local = frame.to_local(h);
            // The inverse of tan²θ = −ln(1 − u₁) / n².
            let u1 = -libm::expm1f(-n * n * tan2);
            (u1 <= BECKMANN_U1_CLAMP).then_some(SamplePreimage {
                lobe,
                u: [u1.max(0.0), turn_fraction(local.y, local.x)],
            })
        } else {
            let local = frame.to_local(wi);
            let r2 = (local.x * local.x + local.y * local.y).clamp(0.0, ONE_BELOW);
            Some(SamplePreimage {
                lobe: (p_glossy, 1.0),
                u: [r2, turn_fraction(local.y, local.x)],
            })
        }
    }
}

/// The frame [`Material::sample`] draws in: around the normal turned to
/// the side of `wo`.
fn side_frame(normal: Vec3, wo: Vec3) -> Frame {
    Frame::from_normal(if normal.dot(wo) >= 0.0 {
        normal
    } else {
        -normal
    })
}

/// The largest u₁ [`sample_beckmann_half_vector`] uses.
const BECKMANN_U1_CLAMP: f32 = 0.999_999_9;

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// The cosines of one (wo, wi) pair, oriented to the side of `wo`.
struct Geometry {
    nl: f32,
    nv: f32,
    /// (N·H, V·H, tan²θ_h) of the reflection half vector; `None` when no
    /// glossy reflection maps wo to wi (wo = −wi, or H below the surface).
    half: Option<(f32, f32, f32)>,
}

impl Geometry {
    fn new(normal: Vec3, wo: Vec3, wi: Vec3) -> Option<Geometry> {
        let nv_raw = normal.dot(wo);
        let n = if nv_raw >= 0.0 { normal } else { -normal };
        let nv = nv_raw.abs();
        let nl = n.dot(wi);
        if !(nv > MIN_COSINE && nl > MIN_COSINE) {
            return None;
        }
        let sum = wo + wi;
        let len2 = sum.length_squared();
        let half = if len2.is_finite() && len2 > 1e-30 {
            let len = libm::sqrtf(len2);
            let h = sum * (1.0 / len);
            let nh = n.dot(h);
            // V·H = |wo + wi| / 2 for unit wo, wi. Unlike wo·h it is exactly
            // symmetric in (wo, wi), so eval is exactly reciprocal, and it
            // keeps its relative accuracy as V·H → 0, where wo·h cancels and
            // the inputs' ~u deviation from unit length alone puts a relative
            // error of u / (2 (V·H)²) on it.
            let vh = 0.5 * len;
            // tan² from |N×H|² / (N·H)² keeps its relative accuracy as
            // θ_h → 0, where 1 − (N·H)² cancels to 0 in f32.
            let tan2 = n.cross(h).length_squared() / (nh * nh);
            (nh > 0.0 && vh > 0.0 && tan2.is_finite()).then_some((nh, vh, tan2))
        } else {
            None // wo = −wi: no half vector
        };
        Some(Geometry { nl, nv, half })
    }

    /// D · G_c / (4 (N·L)(N·V)) for glossiness `n` (eq. 9–11), written as
    /// D · min(1/(4 N·L N·V), N·H / (2 V·H max(N·L, N·V))) so that no factor
    /// overflows at grazing angles.
    fn cook_torrance(&self, n: f32) -> f32 {
        let Some((nh, vh, tan2)) = self.half else {
            return 0.0;
        };
        let d = beckmann_d(n, nh, tan2);
        if d == 0.0 {
            return 0.0;
        }
        let shadowing = (0.25 / (self.nl * self.nv)).min(nh / (2.0 * vh * self.nl.max(self.nv)));
        let f = d * shadowing;
        // Only reachable at the measure-zero singularity wo ≈ −wi, both tangent.
        if f.is_finite() { f } else { 0.0 }
    }

    /// Density of wi when h is drawn with density D(h)(N·H): the Jacobian of
    /// the reflection h → wi is 1 / (4 V·H).
    fn beckmann_reflection_pdf(&self, n: f32) -> f32 {
        let Some((nh, vh, tan2)) = self.half else {
            return 0.0;
        };
        // The Jacobian factor first: nh / (4 V·H) ≤ 5·10¹⁴ (|wo + wi|² >
        // 10⁻³⁰), so the one remaining product underflows or overflows only
        // when the density itself does; D · N·H first can underflow on the
        // way to a density well inside f32's range.
        let p = beckmann_d(n, nh, tan2) * (nh / (4.0 * vh));
        if p.is_finite() { p } else { 0.0 }
    }
}

/// Beckmann normal distribution D(h) of eq. (11) for glossiness `n`, given
/// cos θ_h and tan² θ_h. Zero past the exponent cut-off.
pub fn beckmann_d(n: f32, cos_h: f32, tan2_h: f32) -> f32 {
    let e = n * n * tan2_h;
    if !(e <= BECKMANN_EXPONENT_CUTOFF) || cos_h <= 0.0 {
        return 0.0;
    }
    let c2 = cos_h * cos_h;
    // Grouped as (n² / π cos²θ) · (e⁻ᵉ / cos²θ): below the cut-off
    // n² / cos²θ = e + n² ≤ 80 + n², so the first factor stays near 1 and
    // the second is at least e⁻⁸⁰ ≈ 1.8·10⁻³⁵, a normal f32. The product
    // n² · e⁻ᵉ first underflowed for rough relaxed levels (n·scale ≈ 4·10⁻⁸
    // at a grazing half vector), where D itself is ~10⁻¹⁴ (`brdf` fuzz
    // finding, tests/tests/fuzz_regressions.rs).
    (n * n / (PI * c2)) * (libm::expf(-e) / c2)
}

/// Half vector around +z with density D(h) cos θ_h (solid angle) for
/// glossiness `n`: tan²θ = −ln(1 − u₁) / n².
pub fn sample_beckmann_half_vector(n: f32, u1: f32, u2: f32) -> Vec3 {
    let tan2 = -libm::log1pf(-u1.min(BECKMANN_U1_CLAMP)) / (n * n);
    let cos = 1.0 / libm::sqrtf(1.0 + tan2);
    // sin = tan · cos keeps precision when θ is tiny (n up to 10⁶).
    let sin = libm::sqrtf(tan2) * cos;
    let phi = 2.0 * PI * u2;
    Vec3::new(sin * libm::cosf(phi), sin * libm::sinf(phi), cos)
}

#[cfg(test)]
mod tests;
