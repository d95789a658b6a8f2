//! SUMO's network projection read over TraCI (three convertGeo calls) and
//! turned into the core's grid correction: I/O, so it lives in the shell.

use bridge_core::geodesy::{LocalOrigin, Wgs84};
use bridge_core::sumo_grid::{GridCorrection, CALIBRATION_SPAN_M};

/// The tangent-plane origin and grid correction of a geo-referenced SUMO,
/// from three convertGeo calls; `None` when SUMO's network has no projection.
pub(crate) fn calibrate(
    sumo: &mut sumo::SumoSimulator,
    height_m: f64,
) -> Result<Option<(LocalOrigin, GridCorrection)>, sumo::SumoError> {
    let geo = |p: Option<(f64, f64)>| {
        p.map(|(latitude_deg, longitude_deg)| Wgs84 {
            latitude_deg,
            longitude_deg,
        })
    };
    let (Some(o), Some(x), Some(y)) = (
        geo(sumo.lat_lon(0.0, 0.0)?),
        geo(sumo.lat_lon(CALIBRATION_SPAN_M, 0.0)?),
        geo(sumo.lat_lon(0.0, CALIBRATION_SPAN_M)?),
    ) else {
        return Ok(None);
    };
    let origin = LocalOrigin::new(o, height_m);
    Ok(GridCorrection::fit(&origin, x, y).map(|grid| (origin, grid)))
}
