//! A zone passage planned from the assigned merge time: the one policy of
//! the built-in corridor's CAVs, SUMO's CAVs and (through the same call) the
//! car's head unit.
//!
//! The FCFS queue ([`crate::FcfsQueue`]) gives a merge time (Eqs. 7-8); the
//! lower level ([`crate::plan`]) plans the energy-optimal profile to it, with
//! the terminal speed chosen per zone (the paper applies "conflict scenario
//! specific terminal conditions" to Eqs. 20-22). A merge time too early for
//! any profile that keeps the bounds moves later, never earlier: an earlier
//! merge would break the spacing the queue asked for.

use crate::bounds::Bounds;
use crate::profile::{
    earliest_feasible_merge_time, earliest_feasible_merge_time_for, feasible_merge_window, plan,
    EntryState, Profile, Terminal,
};

/// How fast the passage enters the merging zone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EntrySpeed {
    /// As fast as the bounds allow, up to `v_max` (a merge or a roundabout).
    Fastest,
    /// No faster than `limit_mps` (a speed reduction zone's speed), found by
    /// a forward search over merge times.
    AtMost {
        /// The merging zone's limit, m/s.
        limit_mps: f64,
    },
    /// This terminal condition exactly: the free terminal speed (the
    /// paper's transversality condition `lambda_v(t_m) = 0`) or a prescribed
    /// merge speed. A merge time without a feasible profile moves to the
    /// earliest feasible one up to `horizon_s` later.
    Given {
        /// The terminal condition of Eqs. 20-22.
        terminal: Terminal,
        /// How far past the assigned merge time to look, s.
        horizon_s: f64,
    },
}

/// How far past the assigned merge time planning may look for a feasible
/// one before giving up, seconds.
pub const PLAN_HORIZON_S: f64 = 120.0;

/// Step of the later-merge-time search for a speed reduction zone (its
/// fixed-terminal-speed profiles have no closed-form window), seconds.
const SRZ_SEARCH_STEP_S: f64 = 0.2;

/// A planning request for one zone passage.
#[derive(Debug, Clone, Copy)]
pub struct PlanRequest {
    /// Where and when planning starts (the control-zone entry, or now).
    pub entry: EntryState,
    /// The merge time the queue assigned, s.
    pub merge_time_s: f64,
    /// Merging-zone entry, metres in the frame of `entry.p0_m`.
    pub merge_position_m: f64,
    /// Speed and control bounds of the passage.
    pub bounds: Bounds,
    /// How fast the passage enters the merging zone.
    pub entry_speed: EntrySpeed,
}

/// A feasible profile and whether its merge time had to move.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The energy-optimal profile to the merging zone.
    pub profile: Profile,
    /// Later than assigned: no profile met the bounds in time.
    pub moved_later: bool,
}

/// A plan must enter the merging zone at least this share of the zone's
/// speed; slower passages are not planned (see [`plan_or_delay`]).
pub const MIN_MERGE_SPEED_SHARE: f64 = 0.5;

/// Step of the search for the highest feasible terminal speed, m/s.
const TERMINAL_SPEED_STEP_MPS: f64 = 0.25;

/// The profile to the merging zone at `t_s` that enters it fastest, no
/// faster than `cap_mps` and no slower than `floor_mps`: the
/// free-terminal-speed optimum, or the fixed-terminal-speed cubic with the
/// highest terminal speed that keeps the bounds, whichever is faster.
fn fastest_entry(req: &PlanRequest, t_s: f64, cap_mps: f64, floor_mps: f64) -> Option<Profile> {
    let b = &req.bounds;
    let free = plan(
        &req.entry,
        t_s,
        req.merge_position_m,
        b,
        Terminal::FreeSpeed,
    )
    .ok()
    .filter(|p| p.speed_at_merge_mps() <= cap_mps + 1e-9);
    let floor = free
        .as_ref()
        .map_or(floor_mps, |p| p.speed_at_merge_mps().max(floor_mps));
    let steps = ((cap_mps - floor) / TERMINAL_SPEED_STEP_MPS)
        .floor()
        .max(0.0) as usize;
    let fixed = (0..=steps).find_map(|k| {
        let v_f = cap_mps - k as f64 * TERMINAL_SPEED_STEP_MPS;
        plan(
            &req.entry,
            t_s,
            req.merge_position_m,
            b,
            Terminal::FixedSpeed { v_f_mps: v_f },
        )
        .ok()
    });
    let best = match (free, fixed) {
        (Some(f), Some(x)) if x.speed_at_merge_mps() > f.speed_at_merge_mps() + 1e-9 => Some(x),
        (Some(f), _) => Some(f),
        (None, x) => x,
    };
    best.filter(|p| p.speed_at_merge_mps() >= floor_mps - 1e-9)
}

/// Plans the passage, never breaking a bound; None when no acceptable
/// profile exists (the CAV then follows traffic and tries again).
///
/// The profile is the energy-optimal one of the controller for the merge
/// time, with the terminal condition chosen to enter the merging zone as
/// fast as the bounds allow, up to the zone's speed (a speed reduction
/// zone's limit, which it must not enter faster than). A merge time too
/// early for any profile moves later. A merge time so late that the vehicle
/// could only crawl in (below [`MIN_MERGE_SPEED_SHARE`] of the zone's speed)
/// is not planned.
///
/// Why not always the free terminal speed: it absorbs a delay by arriving
/// slowly, a slow entry holds the merging zone for `S/v` (Eq. 8) or spaces the
/// next vehicle `delta/v` behind (Eq. 7), so the next vehicle is delayed more
/// and arrives slower still; at the paper's flows the queue then collapses to
/// walking pace. The paper itself uses scenario-specific terminal speeds.
pub fn plan_or_delay(req: &PlanRequest) -> Option<Planned> {
    if let EntrySpeed::Given {
        terminal,
        horizon_s,
    } = req.entry_speed
    {
        return plan_given(req, terminal, horizon_s);
    }
    let v0 = req.entry.v0_mps;
    let b = &req.bounds;
    if !(v0 >= b.v_min_mps && v0 <= b.v_max_mps) || req.merge_position_m < req.entry.p0_m {
        return None;
    }
    let window = feasible_merge_window(&req.entry, req.merge_position_m, b).ok()?;
    let not_before = req.merge_time_s.max(req.entry.t0_s + 1e-3);
    if not_before > window.latest_s {
        return None;
    }
    let cap = match req.entry_speed {
        EntrySpeed::Fastest => b.v_max_mps,
        EntrySpeed::AtMost { limit_mps } => limit_mps.min(b.v_max_mps),
        EntrySpeed::Given { .. } => return None,
    };
    let floor = (MIN_MERGE_SPEED_SHARE * cap).max(b.v_min_mps);
    match req.entry_speed {
        EntrySpeed::Fastest => {
            if let Some(profile) = fastest_entry(req, not_before, cap, floor) {
                return Some(Planned {
                    profile,
                    moved_later: false,
                });
            }
            if not_before >= window.earliest_s {
                // Late, not early: a later merge would only be slower.
                return None;
            }
            let later = earliest_feasible_merge_time(
                &req.entry,
                req.merge_position_m,
                b,
                not_before,
                PLAN_HORIZON_S,
            )?;
            fastest_entry(req, later, cap, floor).map(|profile| Planned {
                profile,
                moved_later: true,
            })
        }
        EntrySpeed::Given { .. } => None,
        EntrySpeed::AtMost { .. } => {
            // Entering at the limit takes longer than the fastest arrival
            // (the vehicle must slow down on the way), and the
            // fixed-terminal-speed profiles have no closed-form window:
            // search forward.
            let first = not_before.max(window.earliest_s);
            let last = (first + PLAN_HORIZON_S).min(window.latest_s);
            let steps = ((last - first) / SRZ_SEARCH_STEP_S).floor().max(0.0) as usize;
            (0..=steps)
                .map(|k| first + k as f64 * SRZ_SEARCH_STEP_S)
                .find_map(|t| {
                    fastest_entry(req, t, cap, floor).map(|profile| Planned {
                        profile,
                        moved_later: t > not_before,
                    })
                })
        }
    }
}

/// [`EntrySpeed::Given`]: the terminal condition as given, at the merge time
/// or the earliest feasible later one.
fn plan_given(req: &PlanRequest, terminal: Terminal, horizon_s: f64) -> Option<Planned> {
    let (entry, mz, b) = (&req.entry, req.merge_position_m, &req.bounds);
    if let Ok(profile) = plan(entry, req.merge_time_s, mz, b, terminal) {
        return Some(Planned {
            profile,
            moved_later: false,
        });
    }
    let later =
        earliest_feasible_merge_time_for(entry, mz, b, terminal, req.merge_time_s, horizon_s)?;
    plan(entry, later, mz, b, terminal)
        .ok()
        .map(|profile| Planned {
            profile,
            moved_later: true,
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(v_max: f64) -> Bounds {
        Bounds {
            v_min_mps: 1.0,
            v_max_mps: v_max,
            u_min_mps2: -3.0,
            u_max_mps2: 1.5,
        }
    }

    fn check_bounds(p: &Profile, b: &Bounds) {
        let t0 = p.entry().t0_s;
        let tm = p.merge_time_s();
        let n = 400;
        for k in 0..=n {
            let s = p.state_at(t0 + (tm - t0) * k as f64 / n as f64);
            assert!(
                s.v_mps <= b.v_max_mps + 1e-9 && s.v_mps >= b.v_min_mps - 1e-9,
                "{s:?}"
            );
            assert!(s.u_mps2 <= b.u_max_mps2 + 1e-9 && s.u_mps2 >= b.u_min_mps2 - 1e-9);
        }
    }

    #[test]
    fn a_too_early_merge_time_moves_later_instead_of_breaking_a_bound() {
        let req = PlanRequest {
            entry: EntryState {
                t0_s: 100.0,
                p0_m: 150.0,
                v0_mps: 10.0,
            },
            // 100 m in 4 s would need 25 m/s on average.
            merge_time_s: 104.0,
            merge_position_m: 250.0,
            bounds: bounds(17.88),
            entry_speed: EntrySpeed::Fastest,
        };
        let planned = plan_or_delay(&req).unwrap();
        assert!(planned.moved_later);
        assert!(planned.profile.merge_time_s() > 104.0);
        check_bounds(&planned.profile, &req.bounds);
    }

    #[test]
    fn srz_passage_enters_at_most_at_the_zone_limit() {
        let v_f = 18.6 * 0.44704;
        for t_m in [105.0, 108.0, 112.0] {
            let req = PlanRequest {
                entry: EntryState {
                    t0_s: 100.0,
                    p0_m: 700.0,
                    v0_mps: 17.88,
                },
                merge_time_s: t_m,
                merge_position_m: 800.0,
                bounds: bounds(17.88),
                entry_speed: EntrySpeed::AtMost { limit_mps: v_f },
            };
            let planned = plan_or_delay(&req).unwrap_or_else(|| panic!("no plan for {t_m}"));
            assert!(planned.profile.merge_time_s() >= t_m);
            let v_m = planned.profile.speed_at_merge_mps();
            assert!(v_m <= v_f + 1e-9 && v_m >= 0.5 * v_f - 1e-9, "{v_m}");
            check_bounds(&planned.profile, &req.bounds);
        }
        // 25 s for 100 m: only a crawl would do; the CAV queues instead.
        let late = PlanRequest {
            entry: EntryState {
                t0_s: 100.0,
                p0_m: 700.0,
                v0_mps: 17.88,
            },
            merge_time_s: 125.0,
            merge_position_m: 800.0,
            bounds: bounds(17.88),
            entry_speed: EntrySpeed::AtMost { limit_mps: v_f },
        };
        assert!(plan_or_delay(&late).is_none());
    }

    #[test]
    fn a_delayed_merge_still_enters_fast() {
        // 3 s later than cruising through: the free terminal speed would
        // arrive at (3D/T - v0)/2 = 8.5 m/s; the chosen profile is faster.
        let req = PlanRequest {
            entry: EntryState {
                t0_s: 0.0,
                p0_m: 0.0,
                v0_mps: 17.88,
            },
            merge_time_s: 100.0 / 17.88 + 3.0,
            merge_position_m: 100.0,
            bounds: bounds(17.88),
            entry_speed: EntrySpeed::Fastest,
        };
        let planned = plan_or_delay(&req).unwrap();
        assert!(!planned.moved_later);
        assert!(planned.profile.speed_at_merge_mps() > 10.0);
        check_bounds(&planned.profile, &req.bounds);
        // Far too late: only a crawl would do, so no plan.
        let late = PlanRequest {
            merge_time_s: 60.0,
            ..req
        };
        assert!(plan_or_delay(&late).is_none());
    }

    #[test]
    fn a_given_terminal_speed_is_kept_and_an_early_merge_moves_later() {
        let req = PlanRequest {
            entry: EntryState {
                t0_s: 0.0,
                p0_m: 0.0,
                v0_mps: 15.0,
            },
            merge_time_s: 100.0 / 15.0,
            merge_position_m: 100.0,
            bounds: bounds(17.88),
            entry_speed: EntrySpeed::Given {
                terminal: Terminal::FreeSpeed,
                horizon_s: PLAN_HORIZON_S,
            },
        };
        // Cruising through: the free terminal speed holds 15 m/s.
        let p = plan_or_delay(&req).unwrap();
        assert!(!p.moved_later);
        assert!((p.profile.speed_at_merge_mps() - 15.0).abs() < 1e-6);
        // 100 m in 4 s is beyond the bounds: later, never earlier.
        let early = PlanRequest {
            merge_time_s: 4.0,
            ..req
        };
        let p = plan_or_delay(&early).unwrap();
        assert!(p.moved_later && p.profile.merge_time_s() > 4.0);
        check_bounds(&p.profile, &early.bounds);
    }
}
