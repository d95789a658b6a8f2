//! Control zones along SUMO routes: zone status for every vehicle and the VD
//! controller's speed for virtual CAVs (what VISSIM's DriverModel.DLL did in
//! the paper). Pure: time comes in as an argument.
//!
//! Each zone keeps a first-come-first-served queue ([`controller::FcfsQueue`],
//! the built-in corridor's). A vehicle entering a control zone (its route
//! distance crossing the zone's start on its approach) gets its merge time
//! from the vehicle queued before it (Eqs. 7-8); a CAV also gets its passage
//! planned ([`controller::plan_or_delay`] with the free terminal speed: the
//! energy-optimal profile to the assigned merge time, the merge time moved
//! later when no profile keeps the bounds) and is given that
//! profile's speed each step until it reaches the merging zone, where SUMO's
//! own model takes it back.

use std::collections::HashMap;

use controller::{
    plan_or_delay, Bounds, EntrySpeed, EntryState, FcfsQueue, PlanRequest, Profile, Terminal,
    ZoneTiming, PLAN_HORIZON_S,
};

use sim_adapter::ZoneStatus;

/// Where a zone's merging zone starts on one route.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneApproach {
    /// SUMO route id.
    pub route: String,
    /// Merging-zone entry, metres along that route.
    pub merging_zone_start_m: f64,
    /// Approaches with the same lane group are in the same lane (rear-end
    /// spacing, Eq. 7); different groups conflict (Eq. 8).
    pub lane_group: String,
}

/// One conflict scenario z.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneConfig {
    /// Zone id z (1 ..= 1023).
    pub zone_id: u16,
    /// Control-zone length `L_z`, metres.
    pub control_zone_length_m: f64,
    /// Merging-zone length `S_z`, metres.
    pub merging_zone_length_m: f64,
    /// Speed limit inside the control zone, m/s (the CAVs' `v_max`).
    pub speed_limit_mps: f64,
    /// The routes that pass through it.
    pub approaches: Vec<ZoneApproach>,
}

/// Controller parameters shared by every zone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlParams {
    /// Standstill gap `gamma` of `delta(v) = gamma + h v`, metres (min gap
    /// plus vehicle length).
    pub standstill_gap_m: f64,
    /// Time headway `h`, s.
    pub time_headway_s: f64,
    /// Strongest braking, m/s² (negative).
    pub u_min_mps2: f64,
    /// Strongest acceleration, m/s².
    pub u_max_mps2: f64,
}

impl Default for ControlParams {
    /// The paper's table: h = 1.2 s, u in [-3.0, 1.5] m/s²; gamma = 2 m min
    /// gap + 4.3 m vehicle.
    fn default() -> Self {
        ControlParams {
            standstill_gap_m: 6.3,
            time_headway_s: controller::PAPER_TIME_HEADWAY_S,
            u_min_mps2: controller::PAPER_U_MIN_MPS2,
            u_max_mps2: controller::PAPER_U_MAX_MPS2,
        }
    }
}

/// One vehicle as the zone logic sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneInput<'a> {
    /// Snapshot id.
    pub id: u32,
    /// SUMO route id.
    pub route: &'a str,
    /// Front bumper, metres along its route.
    pub route_distance_m: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// True for a virtual CAV the controller drives.
    pub controlled: bool,
    /// A merge time the vehicle chose itself (the real car), used instead
    /// of the queue's.
    pub own_merge_time_s: Option<f64>,
}

/// What to do with a CAV's speed in SUMO.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SpeedCommand {
    /// Nothing changes.
    Keep,
    /// Drive at this speed over the next step (vehicle.setSpeed).
    Set(f64),
    /// Give the speed back to SUMO's model (vehicle.setSpeed(-1)).
    Release,
}

/// Result for one vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoneOutput {
    /// Zone status, while in a control or merging zone.
    pub status: Option<ZoneStatus>,
    /// Speed command for a controlled CAV.
    pub command: SpeedCommand,
}

#[derive(Debug, Clone)]
struct Member {
    zone: usize,
    approach: usize,
    merge_time_s: f64,
    profile: Option<Profile>,
    released: bool,
}

/// Counters of what the controller could not do.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ZoneCounters {
    /// CAVs that entered a control zone.
    pub cav_entries: u64,
    /// CAVs whose assigned merge time had no feasible profile and that were
    /// given the earliest feasible one instead.
    pub merge_time_moved: u64,
    /// CAVs left to SUMO's model because no profile was feasible at all.
    pub uncontrolled: u64,
    /// Vehicles for which Eqs. 7-8 gave no finite merge time.
    pub unbounded: u64,
}

/// Zone queues and CAV profiles across steps.
#[derive(Debug, Clone)]
pub struct ZoneControl {
    zones: Vec<ZoneConfig>,
    params: ControlParams,
    lane_groups: Vec<Vec<usize>>,
    members: HashMap<u32, Member>,
    queues: Vec<FcfsQueue>,
    counters: ZoneCounters,
}

impl ZoneControl {
    /// Zone logic for these zones.
    pub fn new(zones: Vec<ZoneConfig>, params: ControlParams) -> ZoneControl {
        let lane_groups = zones
            .iter()
            .map(|z| {
                let mut names: Vec<&str> = Vec::new();
                z.approaches
                    .iter()
                    .map(|a| match names.iter().position(|n| *n == a.lane_group) {
                        Some(i) => i,
                        None => {
                            names.push(&a.lane_group);
                            names.len() - 1
                        }
                    })
                    .collect()
            })
            .collect();
        let queues = vec![FcfsQueue::default(); zones.len()];
        ZoneControl {
            zones,
            params,
            lane_groups,
            members: HashMap::new(),
            queues,
            counters: ZoneCounters::default(),
        }
    }

    /// What the controller could not do so far.
    pub fn counters(&self) -> ZoneCounters {
        self.counters
    }

    /// Which zone and approach the position lies in (control or merging
    /// zone), if any.
    fn locate(&self, route: &str, d_m: f64) -> Option<(usize, usize)> {
        self.zones.iter().enumerate().find_map(|(zi, z)| {
            z.approaches.iter().enumerate().find_map(|(ai, a)| {
                let start = a.merging_zone_start_m - z.control_zone_length_m;
                let end = a.merging_zone_start_m + z.merging_zone_length_m;
                (a.route == route && d_m >= start && d_m < end).then_some((zi, ai))
            })
        })
    }

    /// Updates every vehicle at `time_s`; CAV speeds are the profile's at
    /// `next_time_s` (the end of the coming step). Vehicles missing from
    /// `inputs` have left the network and are forgotten.
    pub fn update(
        &mut self,
        time_s: f64,
        next_time_s: f64,
        inputs: &[ZoneInput<'_>],
    ) -> Vec<ZoneOutput> {
        let present: std::collections::HashSet<u32> = inputs.iter().map(|i| i.id).collect();
        self.members.retain(|id, _| present.contains(id));
        inputs
            .iter()
            .map(|v| self.update_one(time_s, next_time_s, v))
            .collect()
    }

    fn update_one(&mut self, time_s: f64, next_time_s: f64, v: &ZoneInput<'_>) -> ZoneOutput {
        let here = self.locate(v.route, v.route_distance_m);
        let was_member = self.members.get(&v.id).map(|m| (m.zone, m.released));
        match (here, was_member) {
            (None, None) => ZoneOutput {
                status: None,
                command: SpeedCommand::Keep,
            },
            (None, Some((_, released))) => {
                self.members.remove(&v.id);
                ZoneOutput {
                    status: None,
                    command: if v.controlled && !released {
                        SpeedCommand::Release
                    } else {
                        SpeedCommand::Keep
                    },
                }
            }
            (Some((zi, ai)), member) => {
                if member.map(|(z, _)| z) != Some(zi) {
                    let m = self.enter(time_s, zi, ai, v);
                    self.members.insert(v.id, m);
                }
                self.status_and_command(next_time_s, v)
            }
        }
    }

    fn enter(&mut self, time_s: f64, zi: usize, ai: usize, v: &ZoneInput<'_>) -> Member {
        let z = &self.zones[zi];
        let a = &z.approaches[ai];
        let lane_group = self.lane_groups[zi][ai];
        let mz_start_m = a.merging_zone_start_m;
        let bounds = Bounds {
            v_min_mps: 0.0,
            // A vehicle already above the limit must not make planning fail.
            v_max_mps: z.speed_limit_mps.max(v.speed_mps),
            u_min_mps2: self.params.u_min_mps2,
            u_max_mps2: self.params.u_max_mps2,
        };
        let timing = ZoneTiming {
            control_zone_length_m: z.control_zone_length_m,
            merging_zone_length_m: z.merging_zone_length_m,
            standstill_gap_m: self.params.standstill_gap_m,
            time_headway_s: self.params.time_headway_s,
        };
        // Entered part-way (first seen inside): the remaining distance is
        // what the vehicle still has to cover.
        let remaining_m = (mz_start_m - v.route_distance_m).max(0.0);
        let timing = ZoneTiming {
            control_zone_length_m: remaining_m.max(1e-3),
            ..timing
        };
        let assigned = self.queues[zi].assign(lane_group, time_s, v.speed_mps, &timing, &bounds);
        // Eqs. 7-8 are unbounded behind a predecessor merging at standstill
        // (v_min = 0); such a vehicle gets the time it needs at the limit.
        let queue_time_s = if assigned.merge_time_s.is_finite() {
            assigned.merge_time_s
        } else {
            self.counters.unbounded += 1;
            time_s + remaining_m / bounds.v_max_mps
        };
        let mut merge_time_s = v.own_merge_time_s.unwrap_or(queue_time_s);
        let mut profile = None;
        if v.controlled && remaining_m > 0.0 {
            self.counters.cav_entries += 1;
            let entry = EntryState {
                t0_s: time_s,
                p0_m: v.route_distance_m,
                v0_mps: v.speed_mps,
            };
            let planned = plan_or_delay(&PlanRequest {
                entry,
                merge_time_s,
                merge_position_m: mz_start_m,
                bounds,
                entry_speed: EntrySpeed::Given {
                    terminal: Terminal::FreeSpeed,
                    horizon_s: PLAN_HORIZON_S,
                },
            });
            match planned {
                Some(p) => {
                    if p.moved_later {
                        self.counters.merge_time_moved += 1;
                        merge_time_s = p.profile.merge_time_s();
                    }
                    profile = Some(p.profile);
                }
                None => self.counters.uncontrolled += 1,
            }
        }
        let speed_at_merge_mps = profile
            .as_ref()
            .map(Profile::speed_at_merge_mps)
            .unwrap_or_else(|| v.speed_mps.min(bounds.v_max_mps))
            // A follower's spacing term divides by this speed.
            .max(MIN_SPEED_AT_MERGE_MPS);
        if merge_time_s.is_finite() {
            self.queues[zi].push(lane_group, merge_time_s, speed_at_merge_mps);
        }
        Member {
            zone: zi,
            approach: ai,
            merge_time_s,
            profile,
            released: false,
        }
    }

    fn status_and_command(&mut self, next_time_s: f64, v: &ZoneInput<'_>) -> ZoneOutput {
        let Some(m) = self.members.get_mut(&v.id) else {
            return ZoneOutput {
                status: None,
                command: SpeedCommand::Keep,
            };
        };
        let z = &self.zones[m.zone];
        let mz_start_m = z.approaches[m.approach].merging_zone_start_m;
        let distance_to_merging_zone_m = (mz_start_m - v.route_distance_m).max(0.0);
        let status = Some(ZoneStatus {
            zone_id: z.zone_id,
            distance_to_merging_zone_m,
            merge_time_s: m.merge_time_s,
        });
        let command = match (&m.profile, v.controlled, m.released) {
            (Some(p), true, false) if distance_to_merging_zone_m > 0.0 => {
                SpeedCommand::Set(p.state_at(next_time_s).v_mps.max(0.0))
            }
            (Some(_), true, false) => {
                m.released = true;
                SpeedCommand::Release
            }
            _ => SpeedCommand::Keep,
        };
        ZoneOutput { status, command }
    }
}

/// Floor of a queued vehicle's speed at the merge as its followers see it,
/// m/s: a human stopped at the yield line would otherwise make every
/// follower's merge time infinite.
const MIN_SPEED_AT_MERGE_MPS: f64 = 1.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn zone() -> ZoneConfig {
        ZoneConfig {
            zone_id: 1,
            control_zone_length_m: 100.0,
            merging_zone_length_m: 30.0,
            speed_limit_mps: 17.88,
            approaches: vec![
                ZoneApproach {
                    route: "main".into(),
                    merging_zone_start_m: 250.0,
                    lane_group: "ramp".into(),
                },
                ZoneApproach {
                    route: "highway".into(),
                    merging_zone_start_m: 400.0,
                    lane_group: "highway".into(),
                },
            ],
        }
    }

    fn input(id: u32, route: &str, d: f64, v: f64, controlled: bool) -> ZoneInput<'_> {
        ZoneInput {
            id,
            route,
            route_distance_m: d,
            speed_mps: v,
            controlled,
            own_merge_time_s: None,
        }
    }

    #[test]
    fn outside_zones_nothing_happens() {
        let mut zc = ZoneControl::new(vec![zone()], ControlParams::default());
        let out = zc.update(0.0, 0.1, &[input(1, "main", 100.0, 15.0, true)]);
        assert_eq!(out[0].status, None);
        assert_eq!(out[0].command, SpeedCommand::Keep);
    }

    #[test]
    fn cav_gets_a_merge_time_and_the_profile_speed_then_is_released() {
        let mut zc = ZoneControl::new(vec![zone()], ControlParams::default());
        let out = zc.update(10.0, 10.1, &[input(1, "main", 150.0, 15.0, true)]);
        let s = out[0].status.unwrap();
        assert_eq!(s.zone_id, 1);
        assert_eq!(s.distance_to_merging_zone_m, 100.0);
        // First in queue: its own arrival at entry speed, 100 m / 15 m/s.
        assert!((s.merge_time_s - (10.0 + 100.0 / 15.0)).abs() < 1e-9);
        let SpeedCommand::Set(v) = out[0].command else {
            panic!("{:?}", out[0].command)
        };
        assert!((v - 15.0).abs() < 0.2, "{v}");
        let out = zc.update(17.0, 17.1, &[input(1, "main", 251.0, 15.0, true)]);
        assert_eq!(out[0].command, SpeedCommand::Release);
        assert_eq!(out[0].status.unwrap().distance_to_merging_zone_m, 0.0);
        let out = zc.update(20.0, 20.1, &[input(1, "main", 300.0, 15.0, true)]);
        assert_eq!(out[0].status, None);
        assert_eq!(out[0].command, SpeedCommand::Keep);
    }

    #[test]
    fn conflict_predecessor_delays_the_follower_and_humans_are_not_commanded() {
        let mut zc = ZoneControl::new(vec![zone()], ControlParams::default());
        let out = zc.update(0.0, 0.1, &[input(7, "highway", 300.0, 15.0, false)]);
        let first = out[0].status.unwrap().merge_time_s;
        assert_eq!(out[0].command, SpeedCommand::Keep);
        let out = zc.update(
            0.1,
            0.2,
            &[
                input(7, "highway", 301.5, 15.0, false),
                input(8, "main", 150.0, 17.0, true),
            ],
        );
        let second = out[1].status.unwrap().merge_time_s;
        // Eq. 8: at least S_z / v_{i-1} after the conflicting predecessor.
        assert!(second >= first + 30.0 / 15.0 - 1e-9, "{first} {second}");
        assert!(matches!(out[1].command, SpeedCommand::Set(_)));
        assert_eq!(zc.counters().cav_entries, 1);
    }

    #[test]
    fn own_merge_time_is_kept() {
        let mut zc = ZoneControl::new(vec![zone()], ControlParams::default());
        let mut car = input(3, "main", 160.0, 10.0, false);
        car.own_merge_time_s = Some(42.0);
        let out = zc.update(30.0, 30.1, &[car]);
        assert_eq!(out[0].status.unwrap().merge_time_s, 42.0);
    }
}
