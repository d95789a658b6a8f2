//! The in-car head unit of vrbridge (paper, "VD Controller Integration" and
//! "Audi A3 System Architecture").
//!
//! Pure cores, time always an argument:
//! - [`head_unit::HeadUnit`]: zone tracking, leader choice, merge time
//!   (Eqs. 7-8) and the energy-optimal profile, a speed recommendation per cycle;
//! - [`safety::SafetyLayer`]: bounds, rate limits, the rear-end guard
//!   behind the vehicle ahead ([`following`]) and the input watchdog;
//! - [`can`]: the DBC-described frames and the candump log format;
//! - [`gps`]: NMEA 0183 and gpsd JSON decoding;
//! - [`plant::Plant`]: a car model for bench tests;
//! - [`bsm_age::AgeGate`]: every BSM's age against the car's UTC
//!   ([`car_clock`]); old ones and ones from the future are dropped;
//! - [`route`], [`odometry`], [`traffic`], [`own_bsm`], [`config`].
//!
//! [`shell`] holds the thin tokio I/O around them.

#![warn(missing_docs)]

pub mod bsm_age;
pub mod can;
pub mod car_clock;
pub mod config;
pub mod following;
pub mod geodesy;
pub mod gps;
pub mod head_unit;
pub mod odometry;
pub mod own_bsm;
pub mod plant;
pub mod route;
pub mod safety;
pub mod shell;
pub mod traffic;
