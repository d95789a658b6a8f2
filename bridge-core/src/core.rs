//! The bridge loop's pure core: given a time and the frames received from
//! the car since the last step, it drives the car's vehicle in the
//! simulator, advances it, and turns every virtual vehicle into an encoded
//! BSM. No I/O, no clock, no log: the shell does all three, the log from
//! the [`CoreEvent`]s each step hands out.

use crate::broadcast::{BroadcastFilter, Verdict};
use crate::bsm_builder::BsmBuilder;
use crate::car_intake::{car_state, external_id};
use crate::counters::CoreCounters;
use crate::event::CoreEvent;
use crate::geodesy::LocalOrigin;
use crate::sim_area::SimArea;
use crate::sim_clock::SimClock;
use sim_adapter::{SimError, Simulator, Snapshot};
use std::collections::HashMap;

/// Settings of the core.
#[derive(Debug, Clone, PartialEq)]
pub struct CoreConfig {
    /// First byte of every virtual vehicle's TemporaryID (within
    /// [`j2735::VIRTUAL_ID_PREFIXES`]). A received BSM whose id lies in
    /// that reserved range is a virtual vehicle's and is ignored.
    pub id_prefix: u8,
    /// A car not heard from for this long (simulation seconds) is taken
    /// out of the simulator.
    pub car_timeout_s: f64,
    /// Cars in the simulation at most; further TemporaryIDs are dropped.
    pub max_cars: usize,
    /// The simulated area at start; it grows with every virtual vehicle seen.
    pub area: SimArea,
    /// A car is taken in only within this distance of the area, metres.
    pub car_area_margin_m: f64,
    /// Cars whose BSMs carry the VR tag; every other car's elevation and
    /// size are its own, and it brings no merge time.
    pub vr_aware_cars: Vec<[u8; 4]>,
    /// Which virtual vehicles are sent (relevance radius, geofence); the
    /// default sends every one.
    pub broadcast: BroadcastFilter,
}

impl Default for CoreConfig {
    fn default() -> CoreConfig {
        CoreConfig {
            id_prefix: 0x56,
            car_timeout_s: 2.0,
            max_cars: 4,
            area: SimArea::default(),
            car_area_margin_m: 200.0,
            vr_aware_cars: Vec::new(),
            broadcast: BroadcastFilter::default(),
        }
    }
}

/// One encoded BSM to send.
#[derive(Debug, Clone, PartialEq)]
pub struct OutFrame {
    /// The vehicle's TemporaryID (the MQTT topic's id).
    pub temporary_id: [u8; 4],
    /// The bare UPER MessageFrame.
    pub frame: Vec<u8>,
    /// Distance to the nearest car in the simulation, metres (infinite
    /// with no car): over a channel budget the farthest are thinned first.
    pub distance_to_car_m: f64,
}

/// What one step produced.
#[derive(Debug, Clone, PartialEq)]
pub struct StepOutput {
    /// Simulation time of the step, seconds.
    pub time_s: f64,
    /// UTC of the step, ms since the Unix epoch.
    pub unix_ms: i64,
    /// One BSM per virtual vehicle.
    pub frames: Vec<OutFrame>,
    /// What happened since the last step, in order: cars joining and
    /// leaving, frames dropped, BSMs that did not encode.
    pub events: Vec<CoreEvent>,
}

/// What became of one received frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Intake {
    /// It drove the car with this TemporaryID.
    Applied([u8; 4]),
    /// Not a BSM we could decode.
    Undecodable,
    /// A BSM with a TemporaryID in the virtual vehicles' reserved range:
    /// our own coming back, or another bridge's.
    OwnEcho,
    /// A car placed outside the simulated area plus its margin.
    OutsideArea,
    /// A new car while `max_cars` are already in the simulation.
    CarLimit,
    /// A BSM the simulator could not take (no position, bad values).
    Rejected,
}

/// Distance from (`x_m`, `y_m`) to the nearest of `cars_m`, metres;
/// infinite with none.
fn nearest_m(x_m: f64, y_m: f64, cars_m: &[(f64, f64)]) -> f64 {
    cars_m
        .iter()
        .map(|&(cx, cy)| (x_m - cx).hypot(y_m - cy))
        .fold(f64::INFINITY, f64::min)
}

/// A car in the simulation: when and where it was last heard.
#[derive(Debug, Clone, Copy, PartialEq)]
struct CarSeen {
    heard_s: f64,
    x_m: f64,
    y_m: f64,
}

/// The bridge's thinking part, over any [`Simulator`].
#[derive(Debug)]
pub struct BridgeCore<S> {
    sim: S,
    clock: SimClock,
    origin: LocalOrigin,
    config: CoreConfig,
    builder: BsmBuilder,
    /// Cars by TemporaryID: when each was last heard, simulation seconds,
    /// and where, local metres.
    cars: HashMap<[u8; 4], CarSeen>,
    /// Whether virtual vehicles' BSMs go out (the kill switch).
    broadcast_on: bool,
    counters: CoreCounters,
    area: SimArea,
    /// Events since the last step handed them out.
    events: Vec<CoreEvent>,
}

impl<S: Simulator> BridgeCore<S> {
    /// A core driving `sim`, placing vehicles through `origin`, with
    /// simulation time 0 at `clock`'s epoch.
    pub fn new(sim: S, clock: SimClock, origin: LocalOrigin, config: CoreConfig) -> BridgeCore<S> {
        BridgeCore {
            sim,
            clock,
            origin,
            builder: BsmBuilder::new(origin, config.id_prefix),
            cars: HashMap::new(),
            broadcast_on: true,
            counters: CoreCounters::default(),
            area: config.area,
            config,
            events: Vec::new(),
        }
    }

    /// The simulator.
    pub fn simulator(&self) -> &S {
        &self.sim
    }

    /// The clock mapping simulation time to UTC.
    pub fn clock(&self) -> &SimClock {
        &self.clock
    }

    /// The local frame's origin.
    pub fn origin(&self) -> &LocalOrigin {
        &self.origin
    }

    /// Counters so far.
    pub fn counters(&self) -> &CoreCounters {
        &self.counters
    }

    /// The simulated area so far (cars are taken in within its margin).
    pub fn area(&self) -> &SimArea {
        &self.area
    }

    /// Cars in the simulation now.
    pub fn car_count(&self) -> usize {
        self.cars.len()
    }

    /// Whether virtual vehicles' BSMs are sent now.
    pub fn broadcast_on(&self) -> bool {
        self.broadcast_on
    }

    /// The kill switch: `false` stops every virtual vehicle's BSM from the
    /// next step on (the simulation keeps running and the cars' BSMs keep
    /// coming in), `true` resumes. A change is counted and comes out as a
    /// [`CoreEvent::BroadcastChanged`]; setting the state it already has
    /// changes nothing. Returns whether it changed.
    pub fn set_broadcast(&mut self, on: bool) -> bool {
        if on == self.broadcast_on {
            return false;
        }
        self.broadcast_on = on;
        if on {
            self.counters.broadcast_resumes += 1;
        } else {
            self.counters.broadcast_stops += 1;
        }
        self.events.push(CoreEvent::BroadcastChanged { on });
        true
    }

    /// The events since the last step (or the last call), taken out: what
    /// [`BridgeCore::take_in`] and [`BridgeCore::frames_of`] saw when called
    /// on their own. [`BridgeCore::step`] hands them out in its output.
    pub fn take_events(&mut self) -> Vec<CoreEvent> {
        std::mem::take(&mut self.events)
    }

    /// One step at simulation time `time_s`: the received frames drive the
    /// car(s), cars gone silent are taken out, the simulator advances, and
    /// every virtual vehicle's BSM comes out, with the events on the way.
    pub fn step(&mut self, time_s: f64, inbound: &[Vec<u8>]) -> Result<StepOutput, SimError> {
        let now_s = self.sim.time_s();
        for frame in inbound {
            self.take_in(frame, now_s);
        }
        self.drop_silent_cars(time_s);
        let snapshot = self.sim.advance_to(time_s)?;
        self.counters.steps += 1;
        let frames = if self.broadcast_on {
            self.frames_of(&snapshot)
        } else {
            self.counters.steps_silenced += 1;
            // The area still grows with the traffic: cars are taken in near it.
            for state in &snapshot.vehicles {
                self.area.include(state.x_m, state.y_m);
            }
            Vec::new()
        };
        Ok(StepOutput {
            time_s: snapshot.time_s,
            unix_ms: self.clock.unix_ms_of(snapshot.time_s),
            frames,
            events: self.take_events(),
        })
    }

    /// Takes one received bare frame at simulation time `now_s`.
    pub fn take_in(&mut self, frame: &[u8], now_s: f64) -> Intake {
        self.counters.inbound_frames += 1;
        let bsm = match j2735::Bsm::decode(frame) {
            Ok(bsm) => bsm,
            Err(error) => {
                self.counters.inbound_undecodable += 1;
                self.events.push(CoreEvent::Undecodable {
                    error: error.to_string(),
                });
                return Intake::Undecodable;
            }
        };
        let id = bsm.temporary_id;
        if j2735::is_virtual_id(id) {
            self.counters.inbound_own_echo += 1;
            if !self.builder.assigned(id) {
                // Not one of ours: another bridge's virtual vehicle, or a car
                // configured into the reserved range, which never joins.
                self.counters.inbound_unassigned_virtual += 1;
                self.events.push(CoreEvent::UnassignedVirtual { id });
            }
            return Intake::OwnEcho;
        }
        let vr_aware = self.config.vr_aware_cars.contains(&id);
        let state = match car_state(&bsm, vr_aware, &self.origin, &self.clock, now_s) {
            Ok(state) => state,
            Err(error) => return self.reject(error.to_string()),
        };
        if let sim_adapter::ExternalPosition::Xy { x_m, y_m } = state.position {
            if !self.area.contains(x_m, y_m, self.config.car_area_margin_m) {
                self.counters.inbound_outside_area += 1;
                self.events.push(CoreEvent::OutsideArea {
                    car: id,
                    x_m,
                    y_m,
                    area_m: self.area.bounds_m(),
                    margin_m: self.config.car_area_margin_m,
                });
                return Intake::OutsideArea;
            }
        }
        let (x_m, y_m) = match state.position {
            sim_adapter::ExternalPosition::Xy { x_m, y_m } => (x_m, y_m),
            _ => (f64::NAN, f64::NAN),
        };
        let known = self.cars.contains_key(&id);
        if !known && self.cars.len() >= self.config.max_cars {
            self.counters.inbound_car_limit += 1;
            self.events.push(CoreEvent::CarLimit {
                car: id,
                max_cars: self.config.max_cars,
            });
            return Intake::CarLimit;
        }
        let applied = self
            .sim
            .set_external(external_id(id), state)
            .map_err(|e| e.to_string());
        match applied {
            Ok(()) => {
                self.counters.car_bsms_applied += 1;
                self.cars.insert(
                    id,
                    CarSeen {
                        heard_s: now_s,
                        x_m,
                        y_m,
                    },
                );
                if !known {
                    self.counters.cars_joined += 1;
                    self.events.push(CoreEvent::CarJoined { car: id });
                }
                Intake::Applied(id)
            }
            Err(error) => self.reject(error),
        }
    }

    fn reject(&mut self, error: String) -> Intake {
        self.counters.inbound_rejected += 1;
        self.events.push(CoreEvent::Rejected { error });
        Intake::Rejected
    }

    fn drop_silent_cars(&mut self, time_s: f64) {
        let timeout = self.config.car_timeout_s;
        let silent: Vec<[u8; 4]> = self
            .cars
            .iter()
            .filter(|(_, seen)| time_s - seen.heard_s > timeout)
            .map(|(id, _)| *id)
            .collect();
        for id in silent {
            self.cars.remove(&id);
            // The simulator may already have dropped it at the route's end.
            let _ = self.sim.remove_external(external_id(id));
            self.counters.cars_left += 1;
            self.events.push(CoreEvent::CarLeft { car: id });
        }
    }

    /// Every virtual vehicle of `snapshot` that the broadcast filter lets
    /// through (within the geofence, within the radius of a car) as an
    /// encoded BSM; the others are counted by why they were left out.
    pub fn frames_of(&mut self, snapshot: &Snapshot) -> Vec<OutFrame> {
        let mut frames = Vec::with_capacity(snapshot.vehicles.len());
        let cars: Vec<(f64, f64)> = self
            .cars
            .values()
            .filter(|c| c.x_m.is_finite() && c.y_m.is_finite())
            .map(|c| (c.x_m, c.y_m))
            .collect();
        for state in &snapshot.vehicles {
            self.area.include(state.x_m, state.y_m);
            match self.config.broadcast.verdict(state.x_m, state.y_m, &cars) {
                Verdict::Send => {}
                Verdict::OutsideGeofence => {
                    self.counters.thinned_geofence += 1;
                    continue;
                }
                Verdict::OutOfRange => {
                    self.counters.thinned_out_of_range += 1;
                    continue;
                }
            }
            let (bsm, clamps) = self.builder.build(state, snapshot.time_s, &self.clock);
            if clamps.any() {
                self.counters.vr_clamps += 1;
            }
            match bsm.encode() {
                Ok(frame) => frames.push(OutFrame {
                    temporary_id: bsm.temporary_id,
                    frame,
                    distance_to_car_m: nearest_m(state.x_m, state.y_m, &cars),
                }),
                Err(error) => {
                    self.counters.encode_errors += 1;
                    self.events.push(CoreEvent::EncodeFailed {
                        vehicle: state.id,
                        error: error.to_string(),
                    });
                }
            }
        }
        self.counters.bsms_built += frames.len() as u64;
        // Vehicles that left the network: forget their counters now and then.
        if self.counters.steps.is_multiple_of(100) {
            let present: std::collections::HashSet<_> =
                snapshot.vehicles.iter().map(|v| v.id).collect();
            self.builder.retain(|id| present.contains(&id));
        }
        frames
    }
}
