//! Small geometric helpers shared by every module: rays, orthonormal frames,
//! luminance. Everything here is total: degenerate input yields a defined
//! value (documented per function), never a panic.

use glam::Vec3;

/// A ray `origin + t * direction`, `t > 0`. `direction` is unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where the ray starts.
    pub origin: Vec3,
    /// Unit direction.
    pub direction: Vec3,
}

impl Ray {
    /// A ray from `origin` along unit `direction`.
    pub const fn new(origin: Vec3, direction: Vec3) -> Self {
        Ray { origin, direction }
    }

    /// The point at distance `t`.
    pub fn at(&self, t: f32) -> Vec3 {
        self.origin + self.direction * t
    }
}

/// Rec. 709 luminance: the scalar target of every Metropolis chain (f* in
/// docs/method.md §3) and the weight that chooses between material lobes.
pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}

/// True when every component is finite.
pub fn is_finite3(v: Vec3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

/// Normalizes `v`, or returns `None` when it is zero, denormal-short or not
/// finite, so that callers must decide what a degenerate direction means.
pub fn try_normalize(v: Vec3) -> Option<Vec3> {
    let len2 = v.length_squared();
    if len2.is_finite() && len2 > 1e-30 {
        Some(v * (1.0 / libm::sqrtf(len2)))
    } else {
        None
    }
}

/// An orthonormal basis around a unit normal, built without branches on the
/// normal's orientation (Duff et al. 2017, "Building an orthonormal basis,
/// revisited"), so it is continuous everywhere except the measure-zero seam.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    /// First tangent.
    pub s: Vec3,
    /// Second tangent.
    pub t: Vec3,
    /// The normal.
    pub n: Vec3,
}

impl Frame {
    /// An orthonormal frame around unit normal `n`.
    pub fn from_normal(n: Vec3) -> Self {
        let sign = libm::copysignf(1.0, n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        let s = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = Vec3::new(b, sign + n.y * n.y * a, -n.y);
        Frame { s, t, n }
    }

    /// Local (s, t, n) coordinates to world.
    pub fn to_world(&self, v: Vec3) -> Vec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }

    /// World to local (s, t, n) coordinates.
    pub fn to_local(&self, v: Vec3) -> Vec3 {
        Vec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }
}

/// Cosine-weighted direction on the hemisphere around +z (local frame).
/// Density cos θ / π with respect to solid angle.
pub fn cosine_hemisphere(u1: f32, u2: f32) -> Vec3 {
    let r = libm::sqrtf(u1);
    let phi = 2.0 * core::f32::consts::PI * u2;
    let z = libm::sqrtf((1.0 - u1).max(0.0));
    Vec3::new(r * libm::cosf(phi), r * libm::sinf(phi), z)
}

/// atan2(y, x) as a fraction of a turn in [0, 1): the u of φ = 2πu.
pub fn turn_fraction(y: f32, x: f32) -> f32 {
    let t = libm::atan2f(y, x) / (2.0 * core::f32::consts::PI);
    let t = if t < 0.0 { t + 1.0 } else { t };
    if t < 1.0 { t.max(0.0) } else { 0.0 }
}

/// Power heuristic with β = 2 (Veach 1997), for two one-sample techniques:
/// a² / (a² + b²), evaluated as 1 / (1 + (b/a)²) so that it depends only on
/// the ratio: squaring the densities themselves overflows f32 above ~10¹⁹
/// (a sharp lobe at grazing angles gets there) and underflows below ~10⁻²³,
/// and then both weights of a pair came out 0. Returns 0 when `pdf_a` is 0,
/// negative or NaN (the sample could not have been made by technique a) or
/// `pdf_b` is NaN; 1 when `pdf_b` is 0; ½ when both are infinite, so the two
/// weights of a pair always sum to 1.
pub fn power_heuristic(pdf_a: f32, pdf_b: f32) -> f32 {
    if !(pdf_a > 0.0) || pdf_b.is_nan() {
        return 0.0;
    }
    if !(pdf_b > 0.0) {
        return 1.0;
    }
    let r = pdf_b / pdf_a;
    if r.is_nan() {
        return 0.5; // both infinite
    }
    1.0 / (1.0 + r * r)
}

/// Maps a uniform `u32` to `[0, 1)` using its top 24 bits, which are exactly
/// representable in an f32.
pub fn u32_to_unit_f32(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
mod tests;
