//! Recording and replay of J2735 streams.
//!
//! Everything here is a pure core: bytes in, values out, time as an
//! argument. The CLI shells (`vrbridge decode|replay|record`) own the files,
//! sockets and clocks.
//!
//! - [`Record`]: one captured datagram with its time, direction, transport
//!   and addresses.
//! - Writers: [`PcapngWriter`] (Ethernet/IPv4/UDP packets synthesised around
//!   each datagram) and [`JsonLinesWriter`].
//! - Readers: [`read`] over pcap, pcapng, our JSON lines, hex-per-line text
//!   and the USDOT ODE `bsmTx` / `rxMsg` binary logs; [`detect`] picks the
//!   format from magic bytes and the file name. [`ode`] streams ODE logs
//!   (every layout since 2017, gzip or not) with their own time, position
//!   and security result code.
//! - [`frames_of`]: the J2735 frames inside a record.
//! - [`pacing`]: replay scheduling; [`ifm`]: RSU 4.1 Immediate Forward text.

#![warn(missing_docs)]

mod detect;
mod error;
mod flush;
mod hex_lines;
pub mod ifm;
mod json_lines;
mod line_reader;
mod link;
pub mod ode;
mod ode_detect;
mod ode_error;
mod ode_layout;
mod ode_meta;
mod ode_security;
#[cfg(test)]
mod ode_tests;
mod ode_window;
pub mod pacing;
mod packets;
mod pcap_read;
mod pcapng_read;
mod pcapng_write;
mod record;
mod synth;

pub use detect::{detect, read, Format, Records};
pub use error::ReadError;
pub use flush::FlushPolicy;
pub use json_lines::JsonLinesWriter;
pub use ode::{bsm_tx_record, rx_msg_record};
pub use packets::Skipped;
pub use pcapng_write::PcapngWriter;
pub use record::{frames_of, Direction, Record, Transport, MQTT_PORT};
