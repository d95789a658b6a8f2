//! Local metres ↔ WGS84: the shared `geodesy` crate, so the bridge and the
//! head unit put a position at the same latitude and longitude.

pub use ::geodesy::*;
