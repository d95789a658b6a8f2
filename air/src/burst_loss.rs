//! Loss in bursts: the two-state Gilbert–Elliott channel.

use rand::Rng;

/// A channel that is either good (every frame passes) or bad (every frame
/// is lost), switching between the two with fixed probabilities per frame.
/// Chosen from the mean loss rate and the mean burst length, so a user
/// states what they measured rather than transition probabilities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BurstLoss {
    /// Probability that a good channel turns bad before the next frame.
    pub good_to_bad: f64,
    /// Probability that a bad channel turns good before the next frame.
    pub bad_to_good: f64,
    bad: bool,
}

impl BurstLoss {
    /// Mean loss `rate` (0 ≤ rate < 1) in bursts of `mean_burst_frames`
    /// (≥ 1; 1 = single losses, never two in a row).
    ///
    /// In the stationary state P(bad) = g→b / (g→b + b→g); with b→g =
    /// 1 / mean burst, setting P(bad) = rate gives g→b.
    pub fn new(rate: f64, mean_burst_frames: f64) -> BurstLoss {
        let bad_to_good = 1.0 / mean_burst_frames.max(1.0);
        let good_to_bad = if rate <= 0.0 {
            0.0
        } else {
            (rate * bad_to_good / (1.0 - rate)).min(1.0)
        };
        BurstLoss {
            good_to_bad,
            bad_to_good,
            bad: false,
        }
    }

    /// Whether the next frame is lost.
    pub fn lose(&mut self, rng: &mut impl Rng) -> bool {
        let flip = if self.bad {
            self.bad_to_good
        } else {
            self.good_to_bad
        };
        if flip > 0.0 && rng.gen_bool(flip) {
            self.bad = !self.bad;
        }
        self.bad
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn run(rate: f64, burst: f64, frames: usize) -> (f64, f64) {
        let mut loss = BurstLoss::new(rate, burst);
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut lost, mut bursts, mut previous) = (0usize, 0usize, false);
        for _ in 0..frames {
            let now = loss.lose(&mut rng);
            lost += now as usize;
            bursts += (now && !previous) as usize;
            previous = now;
        }
        (
            lost as f64 / frames as f64,
            lost as f64 / bursts.max(1) as f64,
        )
    }

    #[test]
    fn mean_rate_and_burst_length_are_what_was_asked() {
        let (rate, burst) = run(0.05, 4.0, 400_000);
        assert!((rate - 0.05).abs() < 0.005, "rate {rate}");
        assert!((burst - 4.0).abs() < 0.3, "burst {burst}");
    }

    #[test]
    fn burst_of_one_is_single_losses() {
        let (rate, burst) = run(0.10, 1.0, 400_000);
        assert!((rate - 0.10).abs() < 0.005, "rate {rate}");
        assert_eq!(burst, 1.0);
    }

    #[test]
    fn no_loss_loses_nothing() {
        assert_eq!(run(0.0, 3.0, 10_000).0, 0.0);
    }
}
