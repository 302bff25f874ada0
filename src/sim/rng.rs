//! Seeded random numbers whose values never change with a crate upgrade.
//!
//! ChaCha8's output stream is specified by rand_chacha and stable across its versions; the
//! conversion to floats is ours (not a `rand` distribution, whose algorithms may change), so a
//! seed in a scene file gives the same frames forever.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

/// Serialised as ChaCha's key, stream and word position: a restored generator continues the
/// same stream.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct SimRng(ChaCha8Rng);

impl SimRng {
    pub fn new(seed: u64) -> Self {
        Self(ChaCha8Rng::seed_from_u64(seed))
    }

    /// Uniform in [0, 1), 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in [−1, 1): Reeves's `Rand()` for `mean + Rand()·variance`.
    pub fn signed(&mut self) -> f64 {
        2.0 * self.unit() - 1.0
    }

    /// `mean + Rand()·variance`.
    pub fn vary(&mut self, mean: f64, variance: f64) -> f64 {
        mean + self.signed() * variance
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_stream_and_range() {
        let mut a = SimRng::new(7);
        let mut b = SimRng::new(7);
        for _ in 0..1000 {
            let x = a.unit();
            assert_eq!(x, b.unit());
            assert!((0.0..1.0).contains(&x));
        }
        assert_ne!(SimRng::new(7).unit(), SimRng::new(8).unit());
    }

    #[test]
    fn mean_of_signed_is_near_zero() {
        let mut r = SimRng::new(1);
        let n = 100_000;
        let mean = (0..n).map(|_| r.signed()).sum::<f64>() / n as f64;
        // Standard error of the mean is 1/sqrt(3n) ≈ 0.0018; 5 sigma.
        assert!(mean.abs() < 0.01, "{mean}");
    }
}
