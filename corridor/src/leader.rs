//! Who is ahead of whom: per-lane ordering and the physical leader search.
//!
//! Vehicles do not overtake (single lanes), so each lane's vehicles sorted
//! by position give every vehicle's leader on that lane. A route continues
//! across lanes: at a merge onto the main lane, at a diverge onto an exit
//! lane. A vehicle whose front has crossed onto another lane still covers
//! the old one with its rear, which the search also sees.

use crate::idm::Leader;
use crate::network::{Network, MAIN_LANE};
use crate::vehicle::Vehicle;

/// The nearest vehicle ahead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Found {
    pub(crate) leader: Leader,
    pub(crate) index: usize,
}

/// Vehicles of each lane in order of position.
#[derive(Debug, Clone, Default)]
pub(crate) struct LaneIndex {
    /// Per lane: `(lane position of the front, vehicle index)`, ascending.
    order: Vec<Vec<(f64, usize)>>,
    /// Per vehicle: `(lane, index into that lane's order)`.
    slot: Vec<(usize, usize)>,
}

/// Lane and lane position of a vehicle's front bumper.
pub(crate) fn lane_position(net: &Network, v: &Vehicle) -> (usize, f64) {
    let leg = &net.routes[v.route].legs[v.leg];
    (leg.lane, leg.lane_pos(v.pos_m))
}

impl LaneIndex {
    pub(crate) fn rebuild(&mut self, net: &Network, vehicles: &[Vehicle]) {
        self.order.resize_with(net.lanes.len(), Vec::new);
        for o in &mut self.order {
            o.clear();
        }
        for (i, v) in vehicles.iter().enumerate() {
            let (lane, pos) = lane_position(net, v);
            self.order[lane].push((pos, i));
        }
        self.slot.clear();
        self.slot.resize(vehicles.len(), (0, 0));
        for (lane, o) in self.order.iter_mut().enumerate() {
            // Ties (overlapping vehicles) are broken by index for determinism.
            o.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            for (k, &(_, i)) in o.iter().enumerate() {
                self.slot[i] = (lane, k);
            }
        }
    }

    /// Vehicles on `lane`, ascending by position.
    pub(crate) fn lane(&self, lane: usize) -> &[(f64, usize)] {
        &self.order[lane]
    }

    /// The first vehicle on `lane` at or beyond `pos_m`.
    pub(crate) fn first_from(&self, lane: usize, pos_m: f64) -> Option<(f64, usize)> {
        let o = &self.order[lane];
        o.get(o.partition_point(|&(p, _)| p < pos_m)).copied()
    }

    /// The nearest vehicle ahead of vehicle `i` along its route within
    /// `lookahead_m`, counting rears that still cover its path.
    pub(crate) fn physical_leader(
        &self,
        net: &Network,
        vehicles: &[Vehicle],
        i: usize,
        lookahead_m: f64,
    ) -> Option<Found> {
        let me = &vehicles[i];
        let route = &net.routes[me.route];
        let mut best: Option<Found> = None;
        let consider = |best: &mut Option<Found>, gap_m: f64, j: usize| {
            if best.is_none_or(|b| gap_m < b.leader.gap_m) {
                *best = Some(Found {
                    leader: Leader {
                        gap_m,
                        speed_mps: vehicles[j].v_mps,
                        accel_mps2: vehicles[j].a_mps2,
                    },
                    index: j,
                });
            }
        };
        for (k, leg) in route.legs.iter().enumerate().skip(me.leg) {
            if leg.route_from_m - me.pos_m > lookahead_m {
                break;
            }
            let own_leg = k == me.leg;
            let from_lane_m = if own_leg {
                leg.lane_pos(me.pos_m)
            } else {
                leg.lane_from_m
            };
            let order = &self.order[leg.lane];
            let start = if own_leg {
                self.slot[i].1 + 1
            } else {
                order.partition_point(|&(p, _)| p < leg.lane_from_m)
            };
            if let Some(&(p_j, j)) = order.get(start) {
                // Only the part of j on this lane counts, and only from where
                // this route's leg starts: at a merge, a rear still on the
                // other approach is not in the way (that conflict is the
                // merge's, see `projected_leader`).
                let w = &vehicles[j];
                let w_leg_from = net.routes[w.route].legs[w.leg].lane_from_m;
                let rear = (p_j - w.length_m).max(w_leg_from).max(leg.lane_from_m);
                // Beyond this leg's end the lane is not on the route (a diverge).
                if rear < leg.lane_to_m {
                    consider(
                        &mut best,
                        leg.route_from_m + (rear - leg.lane_from_m) - me.pos_m,
                        j,
                    );
                }
            }
            if leg.lane == MAIN_LANE {
                // A vehicle that has just turned off still covers the main
                // lane with its rear.
                for d in &net.diverges {
                    if d.main_m <= from_lane_m || d.main_m >= leg.lane_to_m {
                        continue;
                    }
                    if let Some(&(p_j, j)) = self.order[d.exit_lane].first() {
                        let len = vehicles[j].length_m;
                        if p_j < len {
                            let rear_main = d.main_m + p_j - len;
                            consider(
                                &mut best,
                                leg.route_from_m + (rear_main - leg.lane_from_m) - me.pos_m,
                                j,
                            );
                        }
                    }
                }
            }
            if best.is_some() {
                break;
            }
        }
        best.filter(|b| b.leader.gap_m <= lookahead_m)
    }
}
