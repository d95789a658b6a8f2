//! A small seeded random number generator (SplitMix64).
//!
//! The simulator must give identical results run to run and machine to
//! machine for a given seed, so it carries its own generator rather than a
//! crate whose algorithm may change between versions. Every random decision
//! draws from a generator derived from `(seed, purpose, index)`: a vehicle's
//! attributes then do not depend on how many numbers other vehicles drew, and
//! the baseline and optimal runs of one seed see the same arrivals and the
//! same drivers (common random numbers).

/// SplitMix64 (Steele, Lea, Flood 2014): 64-bit state, full period, passes
/// BigCrush; ample for traffic simulation.
#[derive(Debug, Clone)]
pub struct SplitMix64 {
    state: u64,
}

const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl SplitMix64 {
    /// A generator started from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64 { state: seed }
    }

    /// An independent generator for one purpose (`purpose`, e.g. "arrivals of
    /// stream 2") and one item (`index`, e.g. the 17th vehicle).
    pub fn derive(seed: u64, purpose: u64, index: u64) -> Self {
        let a = mix(seed ^ mix(purpose.wrapping_add(GOLDEN_GAMMA)));
        SplitMix64::new(mix(a ^ mix(index
            .wrapping_mul(GOLDEN_GAMMA)
            .wrapping_add(1))))
    }

    /// Next raw 64-bit value.
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        mix(self.state)
    }

    /// Uniform in `[0, 1)` with 53 bits of precision.
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[low, high)`; `low` when the range is empty.
    pub fn uniform(&mut self, low: f64, high: f64) -> f64 {
        if high <= low {
            return low;
        }
        low + (high - low) * self.next_f64()
    }

    /// Exponentially distributed with the given mean (0 when `mean <= 0`).
    pub fn exponential(&mut self, mean: f64) -> f64 {
        if mean <= 0.0 {
            return 0.0;
        }
        // 1 - u lies in (0, 1], so the logarithm is finite.
        -mean * (1.0 - self.next_f64()).ln()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence_and_streams_differ() {
        let mut a = SplitMix64::derive(7, 1, 3);
        let mut b = SplitMix64::derive(7, 1, 3);
        let mut c = SplitMix64::derive(7, 1, 4);
        let xa: Vec<u64> = (0..5).map(|_| a.next_u64()).collect();
        let xb: Vec<u64> = (0..5).map(|_| b.next_u64()).collect();
        let xc: Vec<u64> = (0..5).map(|_| c.next_u64()).collect();
        assert_eq!(xa, xb);
        assert_ne!(xa, xc);
    }

    #[test]
    fn uniform_and_exponential_have_the_right_means() {
        let mut r = SplitMix64::new(42);
        let n = 200_000;
        let u: f64 = (0..n).map(|_| r.next_f64()).sum::<f64>() / n as f64;
        assert!((u - 0.5).abs() < 0.005, "{u}");
        let e: f64 = (0..n).map(|_| r.exponential(3.0)).sum::<f64>() / n as f64;
        assert!((e - 3.0).abs() < 0.05, "{e}");
        assert!((0..1000).all(|_| (2.0..5.0).contains(&r.uniform(2.0, 5.0))));
    }
}
