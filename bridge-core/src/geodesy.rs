//! Local metres ↔ WGS84: the shared `geodesy` crate's one [`Origin`] (built
//! once, with the site's height), so the simulators, the bridge and the head
//! unit put a position at the same latitude and longitude.

pub use ::geodesy::{Origin, Origin as LocalOrigin, Wgs84};
