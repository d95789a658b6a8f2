//! A BSM from the car → the state of its vehicle in the simulator.

use crate::geodesy::{LocalOrigin, Wgs84};
use crate::sim_clock::SimClock;
use j2735::Bsm;
use sim_adapter::{ExternalPosition, ExternalState, VehicleId};

/// Why a car's BSM could not drive its vehicle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntakeError {
    /// The BSM has no position.
    #[error("BSM from {0} has no latitude/longitude")]
    NoPosition(String),
    /// The BSM has no speed.
    #[error("BSM from {0} has no speed")]
    NoSpeed(String),
}

/// The simulator id of a car, from its TemporaryID (stable as long as the
/// car keeps its id).
pub fn external_id(temporary_id: [u8; 4]) -> VehicleId {
    u32::from_be_bytes(temporary_id)
}

/// The car's state as the simulator takes it. The BSM's time is its secMark
/// resolved to the minute nearest `now_s`; a `vr_aware` car's own merge
/// time comes back from its VR tag (secMark time plus time to merge). Any
/// other car's elevation is its elevation, so it brings no merge time.
pub fn car_state(
    bsm: &Bsm,
    vr_aware: bool,
    origin: &LocalOrigin,
    clock: &SimClock,
    now_s: f64,
) -> Result<ExternalState, IntakeError> {
    let who = || hex_id(bsm.temporary_id);
    let (Some(latitude_deg), Some(longitude_deg)) = (bsm.latitude_deg, bsm.longitude_deg) else {
        return Err(IntakeError::NoPosition(who()));
    };
    let speed_mps = bsm.speed_mps.ok_or_else(|| IntakeError::NoSpeed(who()))?;
    let (x_m, y_m) = origin.to_local(Wgs84 {
        latitude_deg,
        longitude_deg,
    });
    let time_s = bsm
        .sec_mark_ms
        .and_then(|ms| clock.resolve(ms, now_s))
        .unwrap_or(now_s);
    let merge_time_s = vr_aware
        .then(|| bsm.vr_tag().time_to_merge_s)
        .flatten()
        .map(|ttm| time_s + ttm);
    Ok(ExternalState {
        position: ExternalPosition::Xy { x_m, y_m },
        speed_mps,
        accel_mps2: bsm.accel_long_mps2.unwrap_or(0.0),
        time_s,
        merge_time_s,
    })
}

/// A TemporaryID as 8 upper-case hex digits.
pub fn hex_id(id: [u8; 4]) -> String {
    format!("{:02X}{:02X}{:02X}{:02X}", id[0], id[1], id[2], id[3])
}
