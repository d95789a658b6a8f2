//! The radio between the RSU and the OBU, as a user-space impairment stage
//! (this kernel has no netem; a field rehearsal needs the channel's
//! misbehaviour anyway).
//!
//! [`AirLink`] is handed each datagram with the time it arrived and is
//! polled for the datagrams due; it reads no clock and does no I/O (the
//! quinn-proto shape), so one seed gives one run. [`AirProfile`] says what
//! the channel does:
//! - **delay** plus uniform **jitter**, order kept (a broadcast radio has no
//!   retries, so frames do not overtake each other by themselves);
//! - **loss** at a mean rate, in **bursts** of a mean length (a two-state
//!   Gilbert–Elliott channel: interference and shadowing take several frames
//!   in a row, not independent ones);
//! - **duplication** (a frame heard twice, e.g. through two RSUs);
//! - **reordering**: a chosen frame skips the delay and overtakes those in
//!   flight.

#![warn(missing_docs)]

mod burst_loss;
mod counters;
mod link;
mod profile;

pub use burst_loss::BurstLoss;
pub use counters::AirCounters;
pub use link::{AirLink, MAX_IN_FLIGHT};
pub use profile::{parse_duration, parse_probability, AirProfile, ProfileError, ProfileName};
