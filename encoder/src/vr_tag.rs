//! The VR packing: a virtual vehicle's BSM carries its coordination data in
//! three fields the car would otherwise ignore (ARCHITECTURE.md, "VR packing"):
//!
//! | BSM field     | carries                                        | scale  | none  |
//! |---------------|------------------------------------------------|--------|-------|
//! | `elev`        | time to merge: merge time minus the secMark    | 0.01 s | -4096 |
//! | `size.length` | distance to the merging zone entry             | 0.1 m  | 4095  |
//! | `size.width`  | control zone id z                              | 1      | 0     |
//!
//! This is the only place that knows the table.

use crate::raw::BsmCoreData;
use serde::Serialize;

const TTM_NONE: i64 = -4096;
const TTM_MIN: i64 = -4095;
const TTM_MAX: i64 = 61439;
const TTM_PER_S: f64 = 100.0;
const DIST_NONE: i64 = 4095;
const DIST_MAX: i64 = 4094;
const DIST_PER_M: f64 = 10.0;
const ZONE_NONE: i64 = 0;
const ZONE_MIN: u16 = 1;
const ZONE_MAX: u16 = 1023;

/// The coordination data a BSM carries for the VD controller.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct VrTag {
    /// Merge time minus the message's own time (its secMark), seconds; may be negative.
    pub time_to_merge_s: Option<f64>,
    /// Distance from the vehicle to the merging zone entry, metres.
    pub distance_to_mz_m: Option<f64>,
    /// The control zone z the vehicle is in (1..=1023).
    pub control_zone: Option<u16>,
}

/// Which values of a tag did not fit and were clamped (never wrapped).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct VrClamps {
    /// `time_to_merge_s` was outside -40.95 s ..= 614.39 s (or not a number).
    pub time_to_merge: bool,
    /// `distance_to_mz_m` was outside 0 ..= 409.4 m (or not a number).
    pub distance_to_mz: bool,
    /// `control_zone` was outside 1 ..= 1023.
    pub control_zone: bool,
}

impl VrClamps {
    /// True when any value was clamped.
    pub fn any(&self) -> bool {
        self.time_to_merge || self.distance_to_mz || self.control_zone
    }
}

/// Quantises `value * per_unit` into `min..=max`; NaN becomes `None`.
fn quantise(value: f64, per_unit: f64, min: i64, max: i64) -> (Option<i64>, bool) {
    if value.is_nan() {
        return (None, true);
    }
    let scaled = (value * per_unit).round();
    if scaled < min as f64 {
        (Some(min), true)
    } else if scaled > max as f64 {
        (Some(max), true)
    } else {
        (Some(scaled as i64), false)
    }
}

impl VrTag {
    /// The tag of a vehicle in no control zone.
    pub const NONE: VrTag = VrTag {
        time_to_merge_s: None,
        distance_to_mz_m: None,
        control_zone: None,
    };

    /// Writes the tag into `elev`, `size.length` and `size.width`.
    pub fn pack_into(&self, core: &mut BsmCoreData) -> VrClamps {
        let mut clamps = VrClamps::default();
        core.elev = match self.time_to_merge_s {
            None => TTM_NONE,
            Some(t) => {
                let (raw, clamped) = quantise(t, TTM_PER_S, TTM_MIN, TTM_MAX);
                clamps.time_to_merge = clamped;
                raw.unwrap_or(TTM_NONE)
            }
        };
        core.size.length = match self.distance_to_mz_m {
            None => DIST_NONE,
            Some(d) => {
                let (raw, clamped) = quantise(d, DIST_PER_M, 0, DIST_MAX);
                clamps.distance_to_mz = clamped;
                raw.unwrap_or(DIST_NONE)
            }
        };
        core.size.width = match self.control_zone {
            None => ZONE_NONE,
            Some(z) => {
                let clamped = z.clamp(ZONE_MIN, ZONE_MAX);
                clamps.control_zone = clamped != z;
                i64::from(clamped)
            }
        };
        clamps
    }

    /// Reads the tag back from `elev`, `size.length` and `size.width`.
    /// Values outside the table's ranges read as clamped into them.
    pub fn unpack(core: &BsmCoreData) -> VrTag {
        VrTag {
            time_to_merge_s: (core.elev != TTM_NONE)
                .then(|| core.elev.clamp(TTM_MIN, TTM_MAX) as f64 / TTM_PER_S),
            distance_to_mz_m: (core.size.length < DIST_NONE)
                .then(|| core.size.length.clamp(0, DIST_MAX) as f64 / DIST_PER_M),
            control_zone: (core.size.width != ZONE_NONE).then(|| {
                core.size
                    .width
                    .clamp(i64::from(ZONE_MIN), i64::from(ZONE_MAX)) as u16
            }),
        }
    }
}
