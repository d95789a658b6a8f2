//! Wiedemann 99 psycho-physical car following (VISSIM's freeway model, the
//! paper's baseline driver).
//!
//! The follower sits in one of four regimes decided by thresholds on the gap
//! `dx` and the speed difference `dv = v_leader - v`:
//! - `sdxc = CC0 + CC1 v'` — the desired safe distance (`v'` the slower
//!   relevant speed), `sdxo = sdxc + CC2` — the upper end of following,
//!   `sdxv = sdxo + CC3 (dv - CC4)` — where an approaching driver perceives
//!   the leader;
//! - `sdv = CC6 dx² / 10⁴` — how small a speed difference is perceived at a
//!   distance, `sdvc = CC4 - sdv` (closing) and `sdvo = sdv + CC5` (opening).
//!
//! Regimes: too close (decelerate to increase distance), closing in within
//! perception range (decelerate to match), following (drift by ±CC7), free
//! (accelerate up to CC8 at standstill, CC9 at 80 km/h). The speed is then
//! capped at the desired speed by the caller.

use crate::scenario::W99Spec;

/// 80 km/h, where the free acceleration reaches CC9.
const CC9_SPEED_MPS: f64 = 80.0 / 3.6;

/// Per-step random draws (W99 is stochastic: drivers misjudge the leader's
/// speed and vary their free acceleration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct W99Noise {
    /// In `[-0.5, 0.5)`: misjudgement of a slower leader's speed.
    pub perception: f64,
    /// In `[0, 1)`: extra free acceleration, m/s².
    pub accel_mps2: f64,
}

impl W99Noise {
    /// One step's draw for a driver at `v_mps` (a standing driver does not
    /// misjudge: the largest perception term, so it moves off promptly).
    pub fn draw(rng: &mut crate::rng::SplitMix64, v_mps: f64) -> W99Noise {
        W99Noise {
            perception: if v_mps > 0.0 {
                rng.next_f64() - 0.5
            } else {
                0.5
            },
            accel_mps2: rng.next_f64(),
        }
    }
}

/// The leader as W99 sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct W99Leader {
    /// Bumper-to-bumper gap, metres.
    pub gap_m: f64,
    /// Its speed, m/s.
    pub speed_mps: f64,
    /// Its acceleration, m/s².
    pub accel_mps2: f64,
}

/// Free-road acceleration: CC8 at standstill falling linearly to CC9 at
/// 80 km/h, plus the driver's noise.
pub fn free_accel(p: &W99Spec, v_mps: f64, noise: W99Noise) -> f64 {
    let f = (v_mps / CC9_SPEED_MPS).clamp(0.0, 1.0);
    p.cc8_mps2 + (p.cc9_mps2 - p.cc8_mps2) * f + noise.accel_mps2
}

/// W99 acceleration behind `leader` (None: free road), given the driver's
/// acceleration in the previous step `prev_accel_mps2` (the following regime
/// keeps its sign).
pub fn accel(
    p: &W99Spec,
    v_mps: f64,
    prev_accel_mps2: f64,
    leader: Option<&W99Leader>,
    noise: W99Noise,
) -> f64 {
    let Some(l) = leader else {
        return free_accel(p, v_mps, noise);
    };
    let dx = l.gap_m;
    let dv = l.speed_mps - v_mps;
    let cc0 = p.cc0_m;

    // Safe distance: uses the follower's speed unless the leader is slower
    // and accelerating, when the driver misjudges which speed matters.
    let mut sdxc = cc0;
    if l.speed_mps > 0.0 {
        let v_slower = if dv >= 0.0 || l.accel_mps2 < 1.0 {
            v_mps
        } else {
            l.speed_mps + dv * noise.perception
        };
        sdxc += p.cc1_s * v_slower.max(0.0);
    }
    let sdxo = sdxc + p.cc2_m;
    let sdxv = sdxo + p.cc3_s * (dv - p.cc4_mps);

    let sdv = p.cc6 * dx * dx / 10_000.0;
    let sdvc = if v_mps > 0.0 { p.cc4_mps - sdv } else { 0.0 };
    let sdvo = if l.speed_mps > p.cc5_mps {
        sdv + p.cc5_mps
    } else {
        sdv
    };

    if dv < sdvo && dx <= sdxc {
        // Too close: decelerate to open the gap.
        if l.speed_mps <= 0.0 {
            // Behind a standing vehicle inside the safe distance: the model
            // itself says nothing; the caller's collision guard brings the
            // vehicle to a stop.
            return 0.0;
        }
        let mut a = 0.0;
        if dv < 0.0 {
            a = if dx > cc0 {
                (l.accel_mps2 + dv * dv / (cc0 - dx)).min(0.0)
            } else {
                (l.accel_mps2 + 0.5 * (dv - sdvo)).min(0.0)
            };
        }
        if a > -p.cc7_mps2 {
            -p.cc7_mps2
        } else {
            a.max(-10.0 + 0.5 * v_mps.max(0.0).sqrt())
        }
    } else if dv < sdvc && dx < sdxv {
        // Closing in: decelerate to reach the safe distance at the leader's speed.
        // Here dx > sdxc, so the denominator is negative.
        0.5 * dv * dv / (sdxc - dx - 0.1)
    } else if dv < sdvo && dx < sdxo {
        // Following: keep drifting in the direction of the last step.
        if prev_accel_mps2 <= 0.0 {
            prev_accel_mps2.min(-p.cc7_mps2)
        } else {
            prev_accel_mps2.max(p.cc7_mps2)
        }
    } else if dx > sdxc {
        // Free or catching up with a faster or distant leader.
        let a_max = free_accel(p, v_mps, noise);
        if dx < sdxo {
            (dv * dv / (sdxo - dx)).min(a_max)
        } else {
            a_max
        }
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p() -> W99Spec {
        W99Spec {
            cc0_m: 1.5,
            cc1_s: 1.3,
            cc2_m: 4.0,
            cc3_s: -12.0,
            cc4_mps: -0.25,
            cc5_mps: 0.35,
            cc6: 6.0,
            cc7_mps2: 0.25,
            cc8_mps2: 2.0,
            cc9_mps2: 1.5,
        }
    }

    const QUIET: W99Noise = W99Noise {
        perception: 0.0,
        accel_mps2: 0.0,
    };

    #[test]
    fn free_acceleration_falls_from_cc8_to_cc9() {
        assert_eq!(free_accel(&p(), 0.0, QUIET), 2.0);
        assert!((free_accel(&p(), CC9_SPEED_MPS, QUIET) - 1.5).abs() < 1e-12);
        assert_eq!(accel(&p(), 30.0, 0.0, None, QUIET), 1.5);
    }

    #[test]
    fn closing_fast_on_a_slow_leader_decelerates() {
        let l = W99Leader {
            gap_m: 40.0,
            speed_mps: 5.0,
            accel_mps2: 0.0,
        };
        let a = accel(&p(), 15.0, 0.0, Some(&l), QUIET);
        assert!(a < -0.5, "{a}");
    }

    #[test]
    fn following_at_the_safe_distance_drifts_by_cc7() {
        let v = 15.0;
        let l = W99Leader {
            gap_m: 1.5 + 1.3 * v + 2.0,
            speed_mps: v,
            accel_mps2: 0.0,
        };
        assert_eq!(accel(&p(), v, -0.1, Some(&l), QUIET), -0.25);
        assert_eq!(accel(&p(), v, 0.1, Some(&l), QUIET), 0.25);
    }

    #[test]
    fn platoon_behind_a_constant_speed_leader_settles_without_collision() {
        // Follower starts fast behind a 10 m/s leader; integrate with a cap
        // at the 20 m/s desired speed.
        let (mut gap, mut v, mut a_prev) = (60.0_f64, 20.0_f64, 0.0_f64);
        let mut min_gap = f64::INFINITY;
        for _ in 0..1200 {
            let l = W99Leader {
                gap_m: gap,
                speed_mps: 10.0,
                accel_mps2: 0.0,
            };
            let a = accel(&p(), v, a_prev, Some(&l), QUIET)
                .min((20.0 - v) / 0.1)
                .max(-8.0);
            let v_next = (v + a * 0.1).max(0.0);
            gap += (10.0 - 0.5 * (v + v_next)) * 0.1;
            v = v_next;
            a_prev = a;
            min_gap = min_gap.min(gap);
        }
        assert!(min_gap > 1.0, "min gap {min_gap}");
        assert!((v - 10.0).abs() < 1.5, "speed {v}");
        // Ends inside the following band: between sdxc and a bit beyond sdxo.
        assert!(
            gap > 1.5 + 1.3 * 8.0 && gap < 1.5 + 1.3 * 12.0 + 4.0 + 8.0,
            "{gap}"
        );
    }
}
