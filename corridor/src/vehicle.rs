//! A vehicle's state inside the corridor simulator.

use crate::metrics::TripMetrics;
use crate::rng::SplitMix64;
use crate::w99::W99Noise;
use controller::Profile;
use sim_adapter::{Driver, VehicleId};

/// How a CAV is driven at the moment.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum CavMode {
    /// Car following (IDM) outside control zones.
    CarFollowing,
    /// Following the planned profile to the merging zone.
    Planned(Box<Profile>),
    /// Inside a control zone but off the plan (the safety check braked, or
    /// no profile was feasible yet): car following, replanning every step.
    Recovering,
    /// Inside the merging zone: hold the merge speed.
    Crossing,
}

/// A vehicle's membership of a zone's queue, from control-zone entry to
/// merging-zone exit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ZoneState {
    /// Index into the route's visits.
    pub(crate) visit: usize,
    /// Order of entry into the zone's queue.
    pub(crate) seq: u64,
    /// Assigned (CAV, external) or estimated (human) merge time.
    pub(crate) merge_time_s: f64,
    /// Planned or estimated speed at the merge.
    pub(crate) speed_at_merge_mps: f64,
    /// Front bumper inside the merging zone.
    pub(crate) in_mz: bool,
    /// A yielding human driver has accepted a gap.
    pub(crate) committed: bool,
}

/// Rising-edge trackers of a CAV's bound violations (one event per episode).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(crate) struct ViolationFlags {
    pub(crate) speed_above_max: bool,
    pub(crate) speed_below_min: bool,
    pub(crate) accel_above_max: bool,
    pub(crate) accel_below_min: bool,
}

/// One vehicle.
#[derive(Debug, Clone)]
pub(crate) struct Vehicle {
    pub(crate) id: VehicleId,
    pub(crate) driver: Driver,
    /// Index of its stream route.
    pub(crate) route: usize,
    /// Index of the route leg holding the front bumper.
    pub(crate) leg: usize,
    /// Route distance of the front bumper.
    pub(crate) pos_m: f64,
    pub(crate) v_mps: f64,
    pub(crate) a_mps2: f64,
    pub(crate) length_m: f64,
    pub(crate) width_m: f64,
    /// Desired speed as a multiple of the limit (humans).
    pub(crate) desired_factor: f64,
    /// The driver's own random numbers (W99 noise).
    pub(crate) rng: SplitMix64,
    /// Index of the next route visit not yet entered.
    pub(crate) next_visit: usize,
    pub(crate) zone: Option<ZoneState>,
    pub(crate) mode: CavMode,
    pub(crate) violations: ViolationFlags,
    /// Measured vehicles only.
    pub(crate) trip: Option<Box<TripMetrics>>,
    /// This step's W99 noise (drawn before the drivers decide).
    pub(crate) noise: W99Noise,
    /// Index of its speed trace, when traces are recorded.
    pub(crate) trace: Option<usize>,
    /// Reached the end of its route (or an external was taken out).
    pub(crate) done: bool,
}

impl Vehicle {
    pub(crate) fn is_coordinated(&self) -> bool {
        matches!(self.driver, Driver::Cav | Driver::External)
    }

    /// A key unique across virtual and external vehicles (their ids are
    /// separate name spaces).
    pub(crate) fn key(&self) -> u64 {
        let external = u64::from(self.driver == Driver::External) << 32;
        external | u64::from(self.id)
    }
}
