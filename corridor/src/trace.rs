//! Speed profiles of the measured vehicles, for plots like the paper's
//! figures (speed against distance along the test route).

use serde::Serialize;
use sim_adapter::{Driver, VehicleId};

/// One vehicle's speed along the route.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedTrace {
    /// Vehicle id.
    pub id: VehicleId,
    /// Who drove it.
    pub driver: Driver,
    /// `[distance along the route m, speed m/s]`, in time order.
    pub points: Vec<[f32; 2]>,
}

/// A zone's extent along the test route, for shading.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZoneSpan {
    /// Zone id z.
    pub id: u16,
    /// Zone name.
    pub name: String,
    /// Control-zone entry, metres along the route.
    pub control_zone_start_m: f64,
    /// Merging-zone entry.
    pub merging_zone_start_m: f64,
    /// Merging-zone exit.
    pub merging_zone_end_m: f64,
}

/// Every measured vehicle's speed profile and the zones to shade.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpeedTraces {
    /// Length of the test route, metres.
    pub route_length_m: f64,
    /// The test route's zones.
    pub zones: Vec<ZoneSpan>,
    /// One trace per measured vehicle.
    pub vehicles: Vec<SpeedTrace>,
}
