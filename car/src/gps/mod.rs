//! GPS intake: NMEA 0183 (GGA, RMC, VTG) from a serial receiver or a file,
//! and gpsd's JSON protocol. Pure decoders; the shells own the ports.

mod fix;
pub mod gpsd;
mod latest;
pub mod nmea_in;
pub mod nmea_out;

pub use fix::{GpsFix, MPS_PER_KNOT};
pub use latest::GpsLatest;
