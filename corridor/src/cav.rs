//! CAV control around the controller's planned passage
//! ([`controller::plan_or_delay`]): the safety check that guards a planned
//! profile, and car following between zones.

use crate::idm::{self, Leader};
use crate::scenario::CavSpec;
use controller::Profile;

/// Does the next state keep the safety distance to every leader?
///
/// The distance is `min gap + v * time gap` plus the difference of braking
/// distances at full braking `u_min`, so that the CAV can always stop behind
/// a leader that brakes as hard as it can.
pub(crate) fn safe_next(
    spec: &CavSpec,
    leaders: &[Leader],
    dt_s: f64,
    advance_m: f64,
    v_next_mps: f64,
) -> bool {
    let brake = -spec.u_min_mps2;
    leaders.iter().all(|l| {
        let v_l_next = (l.speed_mps + l.accel_mps2 * dt_s).max(0.0);
        let leader_advance = 0.5 * (l.speed_mps.max(0.0) + v_l_next) * dt_s;
        let gap_next = l.gap_m + leader_advance - advance_m;
        let braking = (v_next_mps * v_next_mps - v_l_next * v_l_next).max(0.0) / (2.0 * brake);
        gap_next >= spec.safety_min_gap_m + v_next_mps * spec.safety_time_gap_s + braking
    })
}

/// A vehicle's known future: its planned profile, or a steady speed.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Path<'a> {
    /// Following a planned profile (known to its followers by V2V).
    Profile(&'a Profile),
    /// Holding a speed from a position.
    Steady {
        /// Position now (any frame: only differences are used).
        p_m: f64,
        /// The speed held.
        v_mps: f64,
        /// The time of `p_m`.
        t_s: f64,
    },
}

impl Path<'_> {
    fn at(&self, t_s: f64) -> (f64, f64) {
        match self {
            Path::Profile(p) => {
                let s = p.state_at(t_s);
                (s.p_m, s.v_mps)
            }
            Path::Steady {
                p_m,
                v_mps,
                t_s: t0,
            } => (p_m + v_mps * (t_s - t0), *v_mps),
        }
    }
}

/// Step of the schedule check, seconds.
const SCHEDULE_CHECK_STEP_S: f64 = 0.5;

/// Do two known futures keep the rear-end spacing `min gap + time gap * v`
/// (the paper's constraint, Eq. 4) from now to `horizon_s` ahead?
///
/// A CAV behind a CAV that is slowing on its own profile would fail the
/// braking-distance check of [`safe_next`] although both schedules are
/// consistent; with both futures known, the spacing along them is what
/// counts (a leader that leaves its profile becomes unknown again).
pub(crate) fn schedules_keep_apart(
    spec: &CavSpec,
    follower: Path,
    leader: Path,
    t_s: f64,
    gap_m: f64,
    horizon_s: f64,
    dt_s: f64,
) -> bool {
    let (pf0, _) = follower.at(t_s);
    let (pl0, _) = leader.at(t_s);
    let steps = (horizon_s / SCHEDULE_CHECK_STEP_S).ceil().max(1.0) as usize;
    std::iter::once(dt_s)
        .chain((1..=steps).map(|k| k as f64 * SCHEDULE_CHECK_STEP_S))
        .all(|tau| {
            let (pf, vf) = follower.at(t_s + tau);
            let (pl, _) = leader.at(t_s + tau);
            let gap = gap_m + (pl - pl0) - (pf - pf0);
            gap >= spec.safety_min_gap_m + spec.safety_time_gap_s * vf
        })
}

/// Car-following acceleration of a CAV, inside its control bounds.
pub(crate) fn follow_accel(
    spec: &CavSpec,
    v_mps: f64,
    desired_mps: f64,
    leaders: &[Leader],
) -> f64 {
    let free = idm::accel(&spec.idm, v_mps, desired_mps, None);
    leaders
        .iter()
        .map(|l| idm::accel(&spec.idm, v_mps, desired_mps, Some(l)))
        .fold(free, f64::min)
        .clamp(spec.u_min_mps2, spec.u_max_mps2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    #[test]
    fn safety_check_flags_a_closing_gap() {
        let spec = Scenario::mcity_corridor().cav;
        let slow = [Leader {
            gap_m: 10.0,
            speed_mps: 5.0,
            accel_mps2: 0.0,
        }];
        assert!(!safe_next(&spec, &slow, 0.1, 1.5, 15.0));
        let far = [Leader {
            gap_m: 60.0,
            ..slow[0]
        }];
        assert!(safe_next(&spec, &far, 0.1, 1.5, 15.0));
        // Equal speeds at a 1.2 s headway are safe.
        let platoon = [Leader {
            gap_m: 2.0 + 1.2 * 15.0,
            speed_mps: 15.0,
            accel_mps2: 0.0,
        }];
        assert!(safe_next(&spec, &platoon, 0.1, 1.5, 15.0));
    }

    #[test]
    fn car_following_stays_inside_the_control_bounds() {
        let spec = Scenario::mcity_corridor().cav;
        let stopped = [Leader {
            gap_m: 5.0,
            speed_mps: 0.0,
            accel_mps2: 0.0,
        }];
        assert_eq!(follow_accel(&spec, 15.0, 17.0, &stopped), -3.0);
        assert_eq!(follow_accel(&spec, 0.0, 17.0, &[]), 1.5);
    }
}
