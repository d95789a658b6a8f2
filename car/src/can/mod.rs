//! CAN output: the frames described in `vehicle/can/vrbridge.dbc`, packed
//! from the parsed DBC, the candump log format and cannelloni's CAN-over-UDP
//! datagrams. Pure; the shells own
//! the sockets and files.

pub mod candump;
pub mod cannelloni;
pub mod dbc;
mod frame;
pub mod messages;

pub use frame::CanFrame;
pub use messages::{checksum, HeadUnitCan, VRBRIDGE_DBC};
