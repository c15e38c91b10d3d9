//! Sources of uniform random numbers. The generators read their numbers
//! through [`Sampler`] so that the same code can draw from a PCG stream (path
//! tracing, path-space Metropolis) or from a stored sample vector (primary
//! sample space Metropolis).

use crate::math::u32_to_unit_f32;
use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg32;

/// A source of uniform numbers in [0, 1).
pub trait Sampler {
    /// A uniform number in [0, 1).
    fn next_f32(&mut self) -> f32;

    /// Three uniforms in [0, 1), in order.
    fn next_3(&mut self) -> [f32; 3] {
        [self.next_f32(), self.next_f32(), self.next_f32()]
    }
}

/// A PCG32 stream: one per thread or chain, all derived from one user seed.
#[derive(Clone, Debug)]
pub struct PcgSampler {
    rng: Pcg32,
}

impl PcgSampler {
    /// Stream number `stream` of the family picked by `seed`. Different
    /// streams of one seed are statistically independent (PCG's stream
    /// selector), so threads never share numbers.
    pub fn new(seed: u64, stream: u64) -> Self {
        PcgSampler {
            rng: Pcg32::new(splitmix64(seed ^ 0x7e3a_9d1c_55b2_c401), stream),
        }
    }

    /// A stream from a 64-bit seed alone (for single-stream uses).
    pub fn from_seed_u64(seed: u64) -> Self {
        PcgSampler {
            rng: Pcg32::seed_from_u64(seed),
        }
    }

    /// The next 32 random bits.
    pub fn next_u32(&mut self) -> u32 {
        self.rng.next_u32()
    }
}

impl Sampler for PcgSampler {
    fn next_f32(&mut self) -> f32 {
        u32_to_unit_f32(self.rng.next_u32())
    }
}

/// SplitMix64 finalizer: spreads nearby user seeds (0, 1, 2…) over the state
/// space so their streams do not start correlated.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}
