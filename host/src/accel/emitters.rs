//! Emitter sampling shared by [`super::BvhScene`] and
//! [`super::BruteForceScene`]: one emitter chosen with probability
//! proportional to its power (area × luminance of its emission) by a CDF and a
//! binary search on `u[0]`, then a uniform point on it from `u[1]` and
//! `u[2]`. Keeping the two apart makes a point's draws exactly invertible
//! ([`Emitters::preimage`]): reusing `u[0]` inside its interval, as before,
//! left the point with only log₂(interval width) fewer bits of `u[0]`.

use core::f32::consts::PI;
use glam::Vec3;
use tempera_kernel::{EmitterPreimage, EmitterSample, luminance};

/// The largest f32 below 1.
const ONE_MINUS_EPSILON: f32 = 1.0 - f32::EPSILON / 2.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum EmitterShape {
    /// Vertices in scene coordinates and the unit front normal.
    Triangle {
        v: [Vec3; 3],
        normal: Vec3,
    },
    Sphere {
        center: Vec3,
        radius: f32,
    },
}

impl EmitterShape {
    pub(crate) fn area(&self) -> f64 {
        match *self {
            EmitterShape::Triangle { v, .. } => {
                let e1 = (v[1] - v[0]).as_dvec3();
                let e2 = (v[2] - v[0]).as_dvec3();
                0.5 * e1.cross(e2).length()
            }
            EmitterShape::Sphere { radius, .. } => {
                4.0 * core::f64::consts::PI * f64::from(radius) * f64::from(radius)
            }
        }
    }

    /// The two uniforms that [`EmitterShape::sample`] maps to `p` (a point
    /// on the shape, up to rounding).
    fn preimage(&self, p: Vec3) -> [f32; 2] {
        match *self {
            EmitterShape::Triangle { v, .. } => {
                let (b0, b1) = barycentrics(v, p);
                // Inverts Heitz's map: the branch is the one whose
                // halved coordinate is the smaller barycentric.
                let (u0, u1) = if b0 < b1 {
                    (2.0 * b0, b1 + b0)
                } else {
                    (b0 + b1, 2.0 * b1)
                };
                [clamp_unit(u0), clamp_unit(u1)]
            }
            EmitterShape::Sphere { center, radius } => {
                let n = (p - center) / radius;
                let u0 = 0.5 * (1.0 - n.z);
                let turn = n.y.atan2(n.x) / (2.0 * PI);
                let u1 = if turn < 0.0 { turn + 1.0 } else { turn };
                [clamp_unit(u0), if u1 < 1.0 { clamp_unit(u1) } else { 0.0 }]
            }
        }
    }

    /// A uniform point and its unit front normal from two uniforms in [0, 1).
    fn sample(&self, u0: f32, u1: f32) -> (Vec3, Vec3) {
        match *self {
            EmitterShape::Triangle { v, normal } => {
                // Heitz 2019, "A low-distortion map between triangle and
                // square" (as in pbrt-v4's SampleUniformTriangle).
                let (b0, b1) = if u0 < u1 {
                    let b0 = u0 * 0.5;
                    (b0, u1 - b0)
                } else {
                    let b1 = u1 * 0.5;
                    (u0 - b1, b1)
                };
                let b2 = (1.0 - b0 - b1).max(0.0);
                (v[0] * b0 + v[1] * b1 + v[2] * b2, normal)
            }
            EmitterShape::Sphere { center, radius } => {
                let z = 1.0 - 2.0 * u0;
                let r = (1.0 - z * z).max(0.0).sqrt();
                let (sin, cos) = (2.0 * PI * u1).sin_cos();
                let n = Vec3::new(r * cos, r * sin, z);
                (center + n * radius, n)
            }
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Emitter {
    shape: EmitterShape,
    radiance: Vec3,
    /// P(choose this emitter) / area: the density of every point on it.
    pdf_area: f32,
    primitive: u32,
}

/// The emitters of a scene.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Emitters {
    emitters: Vec<Emitter>,
    /// `cdf[i]` is the upper end of emitter `i`'s interval of `u[0]`; the last
    /// entry is exactly 1.
    cdf: Vec<f32>,
    /// Area density by primitive id, 0 for primitives that are never sampled.
    pdf_by_primitive: Vec<f32>,
    /// Index into `emitters` by primitive id, `u32::MAX` for the others.
    index_by_primitive: Vec<u32>,
}

impl Emitters {
    /// `candidates`: (primitive id, shape, emitted radiance) of every valid
    /// primitive with an emissive material; `primitive_count` is T + S.
    pub(crate) fn new(
        candidates: impl IntoIterator<Item = (u32, EmitterShape, Vec3)>,
        primitive_count: usize,
    ) -> Emitters {
        let mut chosen = Vec::new();
        let mut weights = Vec::new();
        for (primitive, shape, radiance) in candidates {
            let area = shape.area();
            let power = area * f64::from(luminance(radiance.max(Vec3::ZERO)));
            if power > 0.0 && power.is_finite() && (area as f32) > 0.0 {
                chosen.push((primitive, shape, radiance, area));
                weights.push(power);
            }
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Emitters::default();
        }
        let mut pdf_by_primitive = vec![0.0; primitive_count];
        let mut index_by_primitive = vec![u32::MAX; primitive_count];
        let mut emitters = Vec::with_capacity(chosen.len());
        let mut cdf = Vec::with_capacity(chosen.len());
        let mut running = 0.0f64;
        let mut lower = 0.0f32;
        let last = chosen.len() - 1;
        for (i, ((primitive, shape, radiance, area), w)) in
            chosen.into_iter().zip(weights).enumerate()
        {
            running += w;
            let upper = if i == last {
                1.0
            } else {
                ((running / total) as f32).clamp(lower, 1.0)
            };
            // The selection probability is the width of the f32 interval the
            // binary search really uses, so that sampling and pdf agree.
            let pdf_area = ((upper - lower) as f64 / area) as f32;
            let pdf_area = if pdf_area.is_finite() { pdf_area } else { 0.0 };
            if let Some(p) = pdf_by_primitive.get_mut(primitive as usize) {
                *p = pdf_area;
                index_by_primitive[primitive as usize] = i as u32;
            }
            emitters.push(Emitter {
                shape,
                radiance,
                pdf_area,
                primitive,
            });
            cdf.push(upper);
            lower = upper;
        }
        Emitters {
            emitters,
            cdf,
            pdf_by_primitive,
            index_by_primitive,
        }
    }

    pub(crate) fn sample(&self, u: [f32; 3]) -> Option<EmitterSample> {
        if self.emitters.is_empty() {
            return None;
        }
        let u0 = clamp_unit(u[0]);
        // First interval whose upper end lies above u0; zero-width intervals
        // (emitters too weak for f32) are never found.
        let i = self
            .cdf
            .partition_point(|&c| c <= u0)
            .min(self.emitters.len() - 1);
        let e = &self.emitters[i];
        if e.pdf_area <= 0.0 {
            return None;
        }
        let (position, normal) = e.shape.sample(clamp_unit(u[1]), clamp_unit(u[2]));
        Some(EmitterSample {
            position,
            normal,
            radiance: e.radiance,
            pdf_area: e.pdf_area,
            primitive: e.primitive,
        })
    }

    /// The draws of [`Emitters::sample`] that give `position` on
    /// `primitive`: `u[0]` in the primitive's interval of the CDF (exactly
    /// the one the binary search uses), `u[1]`, `u[2]` its point's.
    pub(crate) fn preimage(&self, primitive: u32, position: Vec3) -> Option<EmitterPreimage> {
        let i = *self.index_by_primitive.get(primitive as usize)? as usize;
        if i >= self.emitters.len() {
            return None;
        }
        let lower = if i == 0 { 0.0 } else { self.cdf[i - 1] };
        let upper = self.cdf[i];
        (self.emitters[i].pdf_area > 0.0 && lower < upper).then(|| EmitterPreimage {
            select: (lower, upper),
            point: self.emitters[i].shape.preimage(position),
        })
    }

    #[inline]
    pub(crate) fn pdf(&self, primitive: u32) -> f32 {
        self.pdf_by_primitive
            .get(primitive as usize)
            .copied()
            .unwrap_or(0.0)
    }
}

/// (b0, b1) of `p` in the triangle `v` (b2 = 1 − b0 − b1), in f64: the
/// Gram system is ill-conditioned for slivers.
fn barycentrics(v: [Vec3; 3], p: Vec3) -> (f32, f32) {
    let (a, b, c) = (v[0].as_dvec3(), v[1].as_dvec3(), v[2].as_dvec3());
    let (e0, e1, d) = (a - c, b - c, p.as_dvec3() - c);
    let (g00, g01, g11) = (e0.dot(e0), e0.dot(e1), e1.dot(e1));
    let (r0, r1) = (d.dot(e0), d.dot(e1));
    let det = g00 * g11 - g01 * g01;
    if det.is_nan() || det <= 0.0 {
        return (0.0, 0.0);
    }
    let b0 = (g11 * r0 - g01 * r1) / det;
    let b1 = (g00 * r1 - g01 * r0) / det;
    (b0.clamp(0.0, 1.0) as f32, b1.clamp(0.0, 1.0) as f32)
}

/// Clamps into [0, 1), sending NaN to 0.
fn clamp_unit(u: f32) -> f32 {
    if u >= 0.0 {
        u.min(ONE_MINUS_EPSILON)
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sampled point comes back from its preimage: the interval holds
    /// the u[0] that chose it, and u[1], u[2] place it again.
    #[test]
    fn the_preimage_of_a_sample_samples_it_again() {
        let triangle = EmitterShape::Triangle {
            v: [
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(1.0, 2.0, 0.1),
                Vec3::new(0.2, 2.0, 1.0),
            ],
            normal: Vec3::NEG_Y,
        };
        let sliver = EmitterShape::Triangle {
            v: [
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.5, 1e-3, 0.0),
            ],
            normal: Vec3::Z,
        };
        let sphere = EmitterShape::Sphere {
            center: Vec3::new(-0.3, 1.0, 0.2),
            radius: 0.05,
        };
        let emitters = Emitters::new(
            [
                (3, triangle, Vec3::splat(5.0)),
                (7, sliver, Vec3::splat(50.0)),
                (8, sphere, Vec3::new(9.0, 4.0, 1.0)),
            ],
            9,
        );
        let mut rng = tempera_kernel::PcgSampler::new(5, 0);
        let mut worst: f32 = 0.0;
        for _ in 0..20_000 {
            use tempera_kernel::Sampler;
            let u = rng.next_3();
            let Some(s) = emitters.sample(u) else {
                panic!("no sample at {u:?}")
            };
            let p = emitters.preimage(s.primitive, s.position).unwrap();
            assert!(p.select.0 <= u[0] && u[0] < p.select.1, "{u:?} {p:?}");
            let mid = 0.5 * (p.select.0 + p.select.1);
            let again = emitters.sample([mid, p.point[0], p.point[1]]).unwrap();
            assert_eq!(again.primitive, s.primitive);
            worst = worst.max((again.position - s.position).abs().max_element());
        }
        assert!(worst < 1e-5, "{worst}");
        assert!(emitters.preimage(4, Vec3::ZERO).is_none());
    }
}
