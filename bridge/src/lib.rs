//! The bridge between a traffic simulator and the car (ARCHITECTURE.md).
//!
//! Each step the bridge advances the simulator, turns every virtual vehicle
//! into a J2735 BSM and sends it on every configured transport; every BSM
//! received from the car drives the car's vehicle in the simulator, so the
//! virtual traffic reacts to the real car.
//!
//! - [`BridgeCore`]: the pure loop logic (time in, frames out; no I/O, no clock).
//! - [`BsmBuilder`]: a vehicle's state → its BSM, the VR tag included. The
//!   VR packing puts the tag in elevation and size, so a virtual vehicle's
//!   physical length and width are **not** sent.
//! - [`LocalOrigin`]: local east-north metres ↔ WGS84.
//! - [`SimClock`]: simulation time ↔ UTC through the run's epoch; [`Pacer`]:
//!   wall-clock pacing without catch-up bursts.
//! - [`BridgeConfig`]: the TOML config and its command-line [`Overrides`].
//! - [`run`]: the tokio shell (UDP, MQTT, recording, Ctrl-C, counters).

#![warn(missing_docs)]

mod bsm_builder;
mod car_intake;
mod config;
mod core;
mod counters;
mod error;
pub mod geodesy;
mod pacer;
mod recorder;
mod setup;
mod shell;
mod sim_area;
mod sim_clock;
pub mod sumo_grid;

pub use bsm_builder::{temporary_id, vr_tag_of, BsmBuilder};
pub use car_intake::{car_state, external_id, hex_id, IntakeError};
pub use config::{
    parse_udp_url, BridgeConfig, BsmConfig, ClockConfig, IfmConfig, ListenConfig, MqttConfig,
    ObuConfig, OriginConfig, Overrides, SimKind, SimulatorConfig, MAX_CARS, MAX_DATAGRAMS_PER_STEP,
    MAX_DATAGRAM_BYTES, TX_CHANNELS,
};
pub use core::{BridgeCore, CoreConfig, Intake, OutFrame, StepOutput};
pub use counters::{
    BridgeStats, CoreCounters, DroppedCounts, MqttStats, ReceivedCounts, SentCounts,
};
pub use error::BridgeError;
pub use geodesy::{LocalOrigin, Wgs84};
pub use pacer::{Pacer, Tick};
pub use recorder::Recorder;
pub use setup::{origin, simulator, virtual_epoch_unix_ms, SimSetup};
pub use shell::{run, write_stats, RunOutcome};
pub use sim_area::SimArea;
pub use sim_clock::SimClock;
