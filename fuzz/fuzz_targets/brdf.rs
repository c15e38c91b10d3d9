//! `brdf`: arbitrary directions, normals, materials and glossiness scales
//! into the material functions and the vector helpers the kernel feeds them
//! through. What each function must do with degenerate input (decided here,
//! from the kernel's documented contracts):
//!
//! * `math::try_normalize` **rejects** zero, too short (|v|² ≤ 10⁻³⁰),
//!   overflowing or non-finite vectors (`None`) and **normalizes** the rest
//!   to unit length within 4u (u = 2⁻²⁴).
//! * `Vertex::from_hit` **normalizes** the scene's normal (any length) and
//!   **rejects** a zero, tiny or non-finite normal or a non-finite position.
//!   This is how every normal reaches the materials, so the materials may
//!   assume unit normals.
//! * `Material::eval` / `pdf` take unit directions (the kernel only passes
//!   directions made by `path::segment`, `try_normalize` or `sample`). For
//!   *any* input, unit or not, NaN and infinities included, they must not
//!   panic and must **reject** what they cannot evaluate by returning 0:
//!   never NaN, never negative. For unit inputs and a valid material
//!   (finite, non-negative albedos, glossiness·scale > 0 finite) the values
//!   must also be finite, and f > 0 ⇒ pdf > 0.
//! * `Material::sample` returns `None` or a unit direction (within 4·10⁻⁷)
//!   on the side of `wo` whose value and pdf are exactly `eval` and `pdf`
//!   there (pdf > 0 and finite), for any input.
//! * Reciprocity: eval(N, wo, wi) = eval(N, wi, wo) **exactly** (tolerance
//!   0), for any input: every f32 operation of eval is symmetric in (wo, wi)
//!   (wo + wi, N·L·N·V, max(N·L, N·V), V·H = |wo + wi|/2), see the kernel's
//!   `material::tests::reciprocity`.
#![no_main]

use arbitrary::Arbitrary;
use glam::Vec3;
use libfuzzer_sys::fuzz_target;
use tempera_kernel::Relaxation;
use tempera_kernel::path_space::Vertex;
use tempera_kernel::path_space::{is_finite3, try_normalize};
use tempera_kernel::{Hit, Material};

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Dir {
    /// Raw f32 components: anything, NaN and denormals included.
    Raw([f32; 3]),
    /// A unit direction at polar angle θ = π·t/2³² from the normal (both
    /// hemispheres), azimuth φ.
    Angles { theta: u32, phi: u32 },
    /// Grazing: cos θ = ±10^(−9 c/65535) (down to 10⁻⁹).
    Grazing { log_cos: u16, phi: u16, below: bool },
    /// Near the mirror image of wo (or, for wo itself, the normal): at angle
    /// 10^(−8 + 8 a/65535) rad, i.e. from 10⁻⁸ rad to 1 rad.
    NearMirror { log_angle: u16, phi: u16 },
    /// Nearly opposite the other direction: V·H → 0.
    Opposite { log_dev: u16, phi: u16 },
    /// Special vectors: 0, ±N, NaN, ∞, tiny, huge.
    Special(u8),
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum MaterialInput {
    /// k_d, k_s ∈ [0, 1] per channel, glossiness log-uniform in [10⁻², 10⁶].
    Valid {
        diffuse: [u8; 3],
        specular: [u8; 3],
        glossiness: u32,
        tiny: u8,
    },
    /// Anything: only "no panic" (and the sampling contract) is checked.
    Raw {
        diffuse: [f32; 3],
        specular: [f32; 3],
        glossiness: f32,
    },
}

#[derive(Arbitrary, Debug)]
struct Input {
    material: MaterialInput,
    /// Glossiness scale 10^(−6 s/65535) ∈ [10⁻⁶, 1] (the ladder's n_k/n_M
    /// is ≥ 2·10⁻⁶), or raw.
    scale: Result<u16, f32>,
    normal: Dir,
    wo: Dir,
    wi: Dir,
    u: [u32; 3],
}

/// f64 unit vector helpers.
type D3 = [f64; 3];
fn dot(a: D3, b: D3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: D3, b: D3) -> D3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn scale(a: D3, k: f64) -> D3 {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn add(a: D3, b: D3) -> D3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn normalize(a: D3) -> D3 {
    let l = dot(a, a).sqrt();
    if l > 0.0 && l.is_finite() {
        scale(a, 1.0 / l)
    } else {
        [0.0, 0.0, 1.0]
    }
}
fn basis(n: D3) -> (D3, D3) {
    let a = if n[0].abs() < 0.6 {
        [1.0, 0.0, 0.0]
    } else {
        [0.0, 1.0, 0.0]
    };
    let s = normalize(cross(n, a));
    (s, cross(n, s))
}
fn around(axis: D3, theta: f64, phi: f64) -> D3 {
    let (s, t) = basis(axis);
    add(
        scale(axis, theta.cos()),
        add(
            scale(s, phi.cos() * theta.sin()),
            scale(t, phi.sin() * theta.sin()),
        ),
    )
}
fn f32v(a: D3) -> Vec3 {
    Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32)
}
fn d64(v: Vec3) -> D3 {
    [v.x as f64, v.y as f64, v.z as f64]
}

/// The direction described by `d`, relative to unit `n`; `reference` is the
/// other direction (for NearMirror / Opposite).
fn direction(d: Dir, n: D3, reference: Option<D3>) -> Vec3 {
    let tau = 2.0 * std::f64::consts::PI;
    match d {
        Dir::Raw(v) => Vec3::from_array(v),
        Dir::Angles { theta, phi } => f32v(around(
            n,
            std::f64::consts::PI * theta as f64 / 4_294_967_296.0,
            tau * phi as f64 / 4_294_967_296.0,
        )),
        Dir::Grazing {
            log_cos,
            phi,
            below,
        } => {
            let c = 10f64.powf(-9.0 * log_cos as f64 / 65535.0);
            let theta = if below {
                std::f64::consts::PI - c.acos()
            } else {
                c.acos()
            };
            f32v(around(n, theta, tau * phi as f64 / 65536.0))
        }
        Dir::NearMirror { log_angle, phi } => {
            let axis = match reference {
                Some(wo) => normalize(add(scale(n, 2.0 * dot(n, wo)), scale(wo, -1.0))),
                None => n,
            };
            let a = 10f64.powf(-8.0 + 8.0 * log_angle as f64 / 65535.0);
            f32v(around(axis, a, tau * phi as f64 / 65536.0))
        }
        Dir::Opposite { log_dev, phi } => {
            let axis = reference.map_or(n, |r| scale(r, -1.0));
            let a = 10f64.powf(-8.0 + 6.0 * log_dev as f64 / 65535.0);
            f32v(around(axis, a, tau * phi as f64 / 65536.0))
        }
        Dir::Special(k) => {
            let nf = f32v(n);
            match k % 10 {
                0 => Vec3::ZERO,
                1 => nf,
                2 => -nf,
                3 => Vec3::splat(f32::NAN),
                4 => Vec3::new(f32::INFINITY, 0.0, 0.0),
                5 => nf * 1e-25,
                6 => nf * 1e25,
                7 => Vec3::new(-0.0, 0.0, -0.0),
                8 => Vec3::new(f32::MIN_POSITIVE, 0.0, 0.0),
                _ => nf * 3.0,
            }
        }
    }
}

/// The kernel's sampling density (its lobe probability, the cosine and the
/// Beckmann half-vector densities, the same cut-off at n² tan²θ_h = 80)
/// evaluated in f64 on the normalized inputs.
fn pdf64(m: &Material, n: Vec3, wo: Vec3, wi: Vec3, gscale: f32) -> f64 {
    let (n, wo, wi) = (normalize(d64(n)), normalize(d64(wo)), normalize(d64(wi)));
    let nv = dot(n, wo);
    let n = if nv >= 0.0 { n } else { scale(n, -1.0) };
    let (nv, nl) = (nv.abs(), dot(n, wi));
    if !(nv > 0.0 && nl > 0.0) {
        return 0.0;
    }
    let pg = m.glossy_lobe_probability() as f64;
    let mut p = (1.0 - pg) * nl / std::f64::consts::PI;
    let sum = add(wo, wi);
    let len = dot(sum, sum).sqrt();
    if pg > 0.0 && len > 0.0 {
        let h = scale(sum, 1.0 / len);
        let nh = dot(n, h);
        let c = cross(n, h);
        let tan2 = dot(c, c) / (nh * nh);
        let g = (m.glossiness * gscale) as f64;
        let e = g * g * tan2;
        if nh > 0.0 && e <= 80.0 {
            let d = g * g / (std::f64::consts::PI * nh.powi(4)) * (-e).exp();
            p += pg * d * nh / (2.0 * len);
        }
    }
    p
}

fn is_unit(v: Vec3) -> bool {
    v.is_finite() && (d64(v).iter().map(|c| c * c).sum::<f64>().sqrt() - 1.0).abs() <= 1e-6
}

fn unit_float(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

fuzz_target!(|input: Input| {
    let (material, valid) = match input.material {
        MaterialInput::Valid {
            diffuse,
            specular,
            glossiness,
            tiny,
        } => {
            let unit = |b: [u8; 3]| Vec3::new(b[0] as f32, b[1] as f32, b[2] as f32) / 255.0;
            let n = 10f64.powf(-2.0 + 8.0 * glossiness as f64 / u32::MAX as f64) as f32;
            let mut m = Material::glossy(unit(diffuse), unit(specular), n);
            // Tiny albedos (down to denormals) in one channel.
            if tiny & 1 != 0 {
                m.diffuse.z = f32::from_bits(1 + (tiny as u32) * 0x0010_0000);
            }
            if tiny & 2 != 0 {
                m.specular.x = f32::from_bits(1 + (tiny as u32) * 0x0010_0000);
            }
            (m, true)
        }
        MaterialInput::Raw {
            diffuse,
            specular,
            glossiness,
        } => (
            Material::glossy(
                Vec3::from_array(diffuse),
                Vec3::from_array(specular),
                glossiness,
            ),
            false,
        ),
    };
    let (gscale, valid_scale) = match input.scale {
        Ok(s) => (10f64.powf(-6.0 * s as f64 / 65535.0) as f32, true),
        Err(raw) => (raw, false),
    };
    let valid = valid && valid_scale;

    // The normal as the kernel would get it: through Vertex::from_hit.
    let normal_raw = direction(input.normal, [0.0, 0.0, 1.0], None);
    let hit = Hit {
        distance: 1.0,
        position: Vec3::ONE,
        normal: normal_raw,
        material,
        primitive: 0,
    };
    let vertex = Vertex::from_hit(&hit);
    let normalized = try_normalize(normal_raw);
    assert_eq!(
        vertex.map(|v| v.normal),
        normalized,
        "from_hit must normalize like try_normalize"
    );
    match normalized {
        Some(n) => assert!(
            (n.length() - 1.0).abs() <= 4.0 * 5.96e-8,
            "try_normalize: |{n}| != 1"
        ),
        None => {
            let l2 = normal_raw.length_squared();
            assert!(
                !(l2.is_finite() && l2 > 1e-30),
                "try_normalize rejected {normal_raw}"
            );
        }
    }
    // Materials get unit normals only; with a degenerate one, take +z and
    // also feed the raw one (must still not panic or give NaN).
    let normal = normalized.unwrap_or(Vec3::Z);
    let n64 = normalize(d64(normal));
    let wo = direction(input.wo, n64, None);
    let wi = direction(input.wi, n64, Some(normalize(d64(wo))));
    let unit_inputs = is_unit(wo) && is_unit(wi);

    for (nrm, strict) in [(normal, true), (normal_raw, false)] {
        let f = material.eval(nrm, wo, wi, Relaxation::with_glossiness_scale(gscale));
        let p = material.pdf(nrm, wo, wi, Relaxation::with_glossiness_scale(gscale));
        let f_rev = material.eval(nrm, wi, wo, Relaxation::with_glossiness_scale(gscale));
        if valid {
            assert!(
                !f.is_nan() && f.min_element() >= 0.0,
                "eval = {f} is NaN or negative: {material:?} n={nrm} wo={wo} wi={wi} scale={gscale}"
            );
            assert!(!p.is_nan() && p >= 0.0, "pdf = {p} is NaN or negative");
            assert!(
                f.to_array().map(f32::to_bits) == f_rev.to_array().map(f32::to_bits),
                "reciprocity: f(wo, wi) = {f} but f(wi, wo) = {f_rev}: {material:?} n={nrm} wo={wo} wi={wi}"
            );
            if strict && unit_inputs {
                assert!(
                    is_finite3(f),
                    "eval = {f} not finite for unit inputs: {material:?} n={nrm} wo={wo} wi={wi} scale={gscale}"
                );
                assert!(
                    p.is_finite(),
                    "pdf = {p} not finite for unit inputs: {material:?} n={nrm} wo={wo} wi={wi} scale={gscale}"
                );
                // pdf > 0 wherever f > 0, unless the pdf itself is so small
                // (< 10⁻³⁰ in f64, e.g. at N·L ~ 10⁻³⁷) that f32 products
                // may underflow to 0 on the way.
                if f.max_element() > 0.0 && pdf64(&material, nrm, wo, wi, gscale) >= 1e-30 {
                    assert!(
                        p > 0.0,
                        "f = {f} > 0 but pdf = 0: {material:?} n={nrm} wo={wo} wi={wi} scale={gscale}"
                    );
                }
            }
        }
        let u = input.u.map(unit_float);
        if let Some(s) = material.sample(nrm, wo, u, Relaxation::with_glossiness_scale(gscale)) {
            assert!(
                s.pdf.is_finite() && s.pdf > 0.0,
                "sampled pdf {} not > 0 and finite",
                s.pdf
            );
            assert!(
                (s.wi.length() - 1.0).abs() <= 4e-7,
                "sampled direction {} is not unit",
                s.wi
            );
            assert_eq!(
                s.pdf.to_bits(),
                material
                    .pdf(nrm, wo, s.wi, Relaxation::with_glossiness_scale(gscale))
                    .to_bits(),
                "sampled pdf is not pdf() at the sampled direction"
            );
            let value = material.eval(nrm, wo, s.wi, Relaxation::with_glossiness_scale(gscale));
            assert!(
                s.value.to_array().map(f32::to_bits) == value.to_array().map(f32::to_bits),
                "sampled value {} is not eval() = {value}",
                s.value
            );
            if valid {
                assert!(
                    is_finite3(s.value) && s.value.min_element() >= 0.0,
                    "sampled value {}",
                    s.value
                );
            }
            if s.value.max_element() > 0.0 {
                // Signs, not the product, which underflows for tiny normals.
                let (a, b) = (nrm.dot(s.wi), nrm.dot(wo));
                assert!(
                    (a > 0.0 && b > 0.0) || (a < 0.0 && b < 0.0),
                    "sampled direction {} with f > 0 on the other side of {nrm} from {wo}",
                    s.wi
                );
            }
        }
    }
});
