//! The in-car head unit of vrbridge: the thin tokio shell around the
//! [`car`] crate's [`car::CarComputer`] — GPS sources, BSM input and output
//! through the shared `transport` crate, CAN output (SocketCAN or a candump
//! log), and the main loop ([`shell`]).
//!
//! The car computer's modules are re-exported under their old paths, so
//! `vehicle::config::Config` and the like keep naming the same types.

#![warn(missing_docs)]

pub use car::{
    bsm_age, can, car_clock, computer, config, following, geodesy, gps, head_unit, odometry,
    own_bsm, plant, route, safety, traffic,
};
pub use car::{CarComputer, CarSetup, CarStats, CarTime, Cycle, FrameIntake};

pub mod shell;
