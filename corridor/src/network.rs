//! The corridor as lanes and routes, built from a [`Scenario`].
//!
//! Lane 0 is the test route. Each conflict stream adds an approach lane that
//! ends where it joins lane 0 and an exit lane that starts where it leaves.
//! A vehicle's route is a list of legs (pieces of lanes); its position is the
//! distance of its front bumper along its own route.

use crate::scenario::{Priority, Scenario, ScenarioError, ZoneKind, MPS_PER_MPH};
use geodesy::{Polyline, Pose};

/// Index of the test route's lane.
pub(crate) const MAIN_LANE: usize = 0;

/// How far a stream's approach end (exit start) may lie from the route point
/// it claims to join (leave) at.
const JOIN_TOLERANCE_M: f64 = 1.0;

/// One single-lane road.
#[derive(Debug, Clone)]
pub(crate) struct Lane {
    pub(crate) polyline: Polyline,
    /// `(from_m, limit_mps)`, sorted, the first at 0.
    pub(crate) speed_limits: Vec<(f64, f64)>,
}

impl Lane {
    /// The limit at lane position `pos_m`.
    pub(crate) fn limit_at(&self, pos_m: f64) -> f64 {
        let i = self
            .speed_limits
            .partition_point(|&(from, _)| from <= pos_m);
        self.speed_limits[i.saturating_sub(1)].1
    }
}

/// A piece of a lane on a route.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Leg {
    pub(crate) lane: usize,
    pub(crate) lane_from_m: f64,
    pub(crate) lane_to_m: f64,
    /// Route distance at `lane_from_m`.
    pub(crate) route_from_m: f64,
}

impl Leg {
    pub(crate) fn route_to_m(&self) -> f64 {
        self.route_from_m + (self.lane_to_m - self.lane_from_m)
    }
    pub(crate) fn lane_pos(&self, route_m: f64) -> f64 {
        self.lane_from_m + (route_m - self.route_from_m)
    }
}

/// Where a route passes a zone.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ZoneVisit {
    pub(crate) zone: usize,
    /// Index into the zone's approaches.
    pub(crate) approach: usize,
    /// Route distance of the control-zone entry.
    pub(crate) cz_start_m: f64,
    /// Route distance of the merging-zone entry (the plan's p_z).
    pub(crate) mz_start_m: f64,
    /// Route distance of the merging-zone exit.
    pub(crate) mz_end_m: f64,
}

/// A traffic stream's path through the corridor.
#[derive(Debug, Clone)]
pub(crate) struct StreamRoute {
    pub(crate) name: String,
    pub(crate) flow_veh_per_h: f64,
    pub(crate) legs: Vec<Leg>,
    pub(crate) visits: Vec<ZoneVisit>,
    /// True for the test route, whose vehicles are measured.
    pub(crate) measured: bool,
}

impl StreamRoute {
    pub(crate) fn length_m(&self) -> f64 {
        self.legs.last().map_or(0.0, Leg::route_to_m)
    }

    /// Index of the leg holding route distance `route_m`, searching forward
    /// from `hint` (vehicles only move forward).
    pub(crate) fn leg_at(&self, route_m: f64, hint: usize) -> usize {
        let mut i = hint.min(self.legs.len() - 1);
        while i + 1 < self.legs.len() && route_m >= self.legs[i].route_to_m() {
            i += 1;
        }
        while i > 0 && route_m < self.legs[i].route_from_m {
            i -= 1;
        }
        i
    }

    /// Does this route drive over lane position `pos_m` of `lane`? Returns the
    /// route distance there.
    pub(crate) fn route_m_of(&self, lane: usize, pos_m: f64) -> Option<f64> {
        self.legs
            .iter()
            .find(|l| l.lane == lane && pos_m >= l.lane_from_m && pos_m <= l.lane_to_m)
            .map(|l| l.route_from_m + (pos_m - l.lane_from_m))
    }
}

/// One way into a zone's merging zone.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Approach {
    pub(crate) lane: usize,
    /// Lane position of the merging-zone entry (the yield line).
    pub(crate) node_m: f64,
    /// Human drivers on this approach yield to the other approaches.
    pub(crate) yields: bool,
    /// Speed limit in the control zone on this approach (the plan's v_max).
    pub(crate) limit_mps: f64,
}

/// A conflict scenario z.
#[derive(Debug, Clone)]
pub(crate) struct Zone {
    pub(crate) id: u16,
    pub(crate) name: String,
    pub(crate) kind: ZoneKind,
    pub(crate) control_zone_length_m: f64,
    pub(crate) merging_zone_length_m: f64,
    pub(crate) critical_gap_s: f64,
    pub(crate) approaches: Vec<Approach>,
    /// Limit inside the merging zone (the SRZ's terminal speed).
    pub(crate) mz_limit_mps: f64,
    /// Merging-zone span on the main lane.
    pub(crate) mz_from_m: f64,
    pub(crate) mz_to_m: f64,
}

/// Where a stream leaves the main lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Diverge {
    pub(crate) main_m: f64,
    pub(crate) exit_lane: usize,
}

/// The built network.
#[derive(Debug, Clone)]
pub(crate) struct Network {
    pub(crate) lanes: Vec<Lane>,
    pub(crate) routes: Vec<StreamRoute>,
    pub(crate) zones: Vec<Zone>,
    pub(crate) diverges: Vec<Diverge>,
}

fn invalid(field: String, reason: String) -> ScenarioError {
    ScenarioError::Invalid { field, reason }
}

fn polyline(field: &str, points: &[[f64; 2]]) -> Result<Polyline, ScenarioError> {
    Polyline::new(points).map_err(|e| invalid(field.to_string(), e.to_string()))
}

fn near(a: Pose, b: [f64; 2]) -> bool {
    ((a.x_m - b[0]).powi(2) + (a.y_m - b[1]).powi(2)).sqrt() <= JOIN_TOLERANCE_M
}

impl Network {
    /// Builds lanes, routes and zones, checking the geometry.
    pub(crate) fn build(s: &Scenario) -> Result<Network, ScenarioError> {
        let main = polyline("route.points", &s.route.points)?;
        let main_len = main.length_m();
        for (i, l) in s.route.speed_limits.iter().enumerate() {
            if l.from_m >= main_len {
                return Err(invalid(
                    format!("route.speed_limits[{i}].from_m"),
                    format!("beyond the end of the route ({main_len:.1} m)"),
                ));
            }
        }
        let mut lanes = vec![Lane {
            speed_limits: s
                .route
                .speed_limits
                .iter()
                .map(|l| (l.from_m, l.mph * MPS_PER_MPH))
                .collect(),
            polyline: main.clone(),
        }];
        let mut routes = vec![StreamRoute {
            name: s.route.name.clone(),
            flow_veh_per_h: s.route.flow_veh_per_h,
            legs: vec![Leg {
                lane: MAIN_LANE,
                lane_from_m: 0.0,
                lane_to_m: main_len,
                route_from_m: 0.0,
            }],
            visits: Vec::new(),
            measured: true,
        }];
        let mut diverges = Vec::new();
        // For each stream: its approach lane index.
        let mut approach_lane = Vec::new();
        for (i, st) in s.streams.iter().enumerate() {
            let field = |n: &str| format!("streams[{i}].{n}");
            if st.leaves_at_m > main_len {
                return Err(invalid(
                    field("leaves_at_m"),
                    format!("beyond the end of the route ({main_len:.1} m)"),
                ));
            }
            let approach = polyline(&field("approach_points"), &st.approach_points)?;
            let exit = polyline(&field("exit_points"), &st.exit_points)?;
            let join = main.pose_at(st.joins_at_m);
            let last = approach.points()[approach.points().len() - 1];
            if !near(join, last) {
                return Err(invalid(
                    field("approach_points"),
                    format!(
                        "must end at the route point at joins_at_m ({:.2}, {:.2})",
                        join.x_m, join.y_m
                    ),
                ));
            }
            let leave = main.pose_at(st.leaves_at_m);
            if !near(leave, exit.points()[0]) {
                return Err(invalid(
                    field("exit_points"),
                    format!(
                        "must start at the route point at leaves_at_m ({:.2}, {:.2})",
                        leave.x_m, leave.y_m
                    ),
                ));
            }
            let limit = st.speed_limit_mph * MPS_PER_MPH;
            let a_len = approach.length_m();
            let e_len = exit.length_m();
            let a_lane = lanes.len();
            lanes.push(Lane {
                polyline: approach,
                speed_limits: vec![(0.0, limit)],
            });
            let e_lane = lanes.len();
            lanes.push(Lane {
                polyline: exit,
                speed_limits: vec![(0.0, limit)],
            });
            approach_lane.push((a_lane, a_len));
            diverges.push(Diverge {
                main_m: st.leaves_at_m,
                exit_lane: e_lane,
            });
            let shared = st.leaves_at_m - st.joins_at_m;
            routes.push(StreamRoute {
                name: st.name.clone(),
                flow_veh_per_h: st.flow_veh_per_h,
                legs: vec![
                    Leg {
                        lane: a_lane,
                        lane_from_m: 0.0,
                        lane_to_m: a_len,
                        route_from_m: 0.0,
                    },
                    Leg {
                        lane: MAIN_LANE,
                        lane_from_m: st.joins_at_m,
                        lane_to_m: st.leaves_at_m,
                        route_from_m: a_len,
                    },
                    Leg {
                        lane: e_lane,
                        lane_from_m: 0.0,
                        lane_to_m: e_len,
                        route_from_m: a_len + shared,
                    },
                ],
                visits: Vec::new(),
                measured: false,
            });
        }

        let mut zones = Vec::new();
        for (zi, z) in s.zones.iter().enumerate() {
            let field = |n: &str| format!("zones[{zi}].{n}");
            let mz_from = z.merging_zone_start_m;
            let mz_to = mz_from + z.merging_zone_length_m;
            if mz_to > main_len {
                return Err(invalid(
                    field("merging_zone_length_m"),
                    format!("the merging zone ends beyond the route ({main_len:.1} m)"),
                ));
            }
            let main_limit = lanes[MAIN_LANE].limit_at(mz_from - z.control_zone_length_m);
            let mut approaches = Vec::new();
            let mut yields_main = false;
            let mut stream_index = None;
            if z.kind == ZoneKind::Merge {
                // Validation guarantees the stream exists.
                let si = s
                    .streams
                    .iter()
                    .position(|st| Some(&st.name) == z.stream.as_ref())
                    .ok_or_else(|| invalid(field("stream"), "unknown stream".into()))?;
                let (a_lane, a_len) = approach_lane[si];
                if a_len < z.control_zone_length_m {
                    return Err(invalid(
                        format!("streams[{si}].approach_points"),
                        format!(
                            "the approach ({a_len:.1} m) is shorter than zone `{}`'s control zone",
                            z.name
                        ),
                    ));
                }
                yields_main = s.streams[si].priority == Priority::Stream;
                stream_index = Some(si);
                approaches.push(Approach {
                    lane: a_lane,
                    node_m: a_len,
                    yields: !yields_main,
                    limit_mps: lanes[a_lane].limit_at(a_len - z.control_zone_length_m),
                });
            }
            approaches.insert(
                0,
                Approach {
                    lane: MAIN_LANE,
                    node_m: mz_from,
                    yields: yields_main,
                    limit_mps: main_limit,
                },
            );
            zones.push(Zone {
                id: z.id,
                name: z.name.clone(),
                kind: z.kind,
                control_zone_length_m: z.control_zone_length_m,
                merging_zone_length_m: z.merging_zone_length_m,
                critical_gap_s: z.critical_gap_s.unwrap_or(0.0),
                approaches,
                mz_limit_mps: lanes[MAIN_LANE].limit_at(mz_from),
                mz_from_m: mz_from,
                mz_to_m: mz_to,
            });
            // Visits: every route passing this zone's merging zone.
            for (ri, r) in routes.iter_mut().enumerate() {
                let via_approach = match stream_index {
                    Some(si) if ri == si + 1 => Some(1),
                    _ => None,
                };
                let approach = match via_approach {
                    Some(a) => a,
                    None => {
                        // On the main lane: the route must cover the control zone
                        // and the merging zone there.
                        let covers = r.legs.iter().any(|l| {
                            l.lane == MAIN_LANE
                                && l.lane_from_m <= mz_from - z.control_zone_length_m
                                && l.lane_to_m >= mz_to
                        });
                        if !covers {
                            continue;
                        }
                        0
                    }
                };
                let ap = zones[zi].approaches[approach];
                let Some(node_route) = r.route_m_of(ap.lane, ap.node_m) else {
                    continue;
                };
                r.visits.push(ZoneVisit {
                    zone: zi,
                    approach,
                    cz_start_m: node_route - z.control_zone_length_m,
                    mz_start_m: node_route,
                    mz_end_m: node_route + z.merging_zone_length_m,
                });
            }
        }
        for r in &mut routes {
            r.visits
                .sort_by(|a, b| a.cz_start_m.total_cmp(&b.cz_start_m));
        }
        // A stream that crosses a zone's control zone on the main lane without
        // using its merging zone would be invisible to that zone's queue.
        for (zi, z) in zones.iter().enumerate() {
            let cz_from = z.mz_from_m - z.control_zone_length_m;
            for (si, st) in s.streams.iter().enumerate() {
                let joins_inside = st.joins_at_m > cz_from && st.joins_at_m < z.mz_from_m;
                let leaves_inside = st.leaves_at_m > cz_from && st.leaves_at_m < z.mz_to_m;
                if joins_inside || leaves_inside {
                    return Err(invalid(
                        format!("streams[{si}].joins_at_m"),
                        format!(
                            "stream `{}` joins or leaves inside zone `{}`'s control or merging zone",
                            st.name, s.zones[zi].name
                        ),
                    ));
                }
            }
        }
        Ok(Network {
            lanes,
            routes,
            zones,
            diverges,
        })
    }

    /// The limit on a route at a route distance.
    pub(crate) fn limit_on_route(&self, route: usize, leg: usize, route_m: f64) -> f64 {
        let l = &self.routes[route].legs[leg];
        self.lanes[l.lane].limit_at(l.lane_pos(route_m))
    }

    /// Calls `visit(distance_m, limit_mps)` for every limit change ahead on
    /// a route within `horizon_m` (including a new lane's limit where a leg
    /// starts), so a driver can slow down for it in time.
    pub(crate) fn for_each_limit_ahead(
        &self,
        route: usize,
        leg: usize,
        route_m: f64,
        horizon_m: f64,
        mut visit: impl FnMut(f64, f64),
    ) {
        let r = &self.routes[route];
        for l in &r.legs[leg..] {
            if l.route_from_m > route_m + horizon_m {
                break;
            }
            let lane = &self.lanes[l.lane];
            if l.route_from_m > route_m {
                visit(l.route_from_m - route_m, lane.limit_at(l.lane_from_m));
            }
            for &(from, v) in &lane.speed_limits {
                if from <= l.lane_from_m || from >= l.lane_to_m {
                    continue;
                }
                let d = l.route_from_m + (from - l.lane_from_m) - route_m;
                if d > 0.0 && d <= horizon_m {
                    visit(d, v);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_corridor_builds_with_expected_routes_and_visits() {
        let s = Scenario::mcity_corridor();
        let n = Network::build(&s).unwrap();
        assert_eq!(n.lanes.len(), 5);
        let main = &n.routes[0];
        assert!((main.length_m() - 1500.0).abs() < 0.1);
        let zone_ids: Vec<u16> = main.visits.iter().map(|v| n.zones[v.zone].id).collect();
        assert_eq!(zone_ids, vec![1, 2, 3]);
        // Highway: approach, merge through the SRZ, exit.
        let hw = &n.routes[1];
        let hw_zones: Vec<(u16, usize)> = hw
            .visits
            .iter()
            .map(|v| (n.zones[v.zone].id, v.approach))
            .collect();
        assert_eq!(hw_zones, vec![(1, 1), (2, 0)]);
        assert!((hw.visits[0].mz_start_m - 400.0).abs() < 0.1);
        // Circulating: only the roundabout.
        let circ = &n.routes[2];
        assert_eq!(circ.visits.len(), 1);
        assert_eq!(n.zones[circ.visits[0].zone].id, 3);
        // The SRZ's terminal speed is its limit.
        assert!((n.zones[1].mz_limit_mps - 18.6 * MPS_PER_MPH).abs() < 1e-9);
        // Test-route drivers yield at both merges.
        assert!(n.zones[0].approaches[0].yields && !n.zones[0].approaches[1].yields);
    }

    #[test]
    fn misplaced_join_is_an_error_naming_the_stream_field() {
        let mut s = Scenario::mcity_corridor();
        s.streams[0].joins_at_m = 260.0;
        s.zones[0].merging_zone_start_m = 260.0;
        match Network::build(&s) {
            Err(ScenarioError::Invalid { field, .. }) => {
                assert_eq!(field, "streams[0].approach_points")
            }
            other => panic!("{other:?}"),
        }
    }
}
