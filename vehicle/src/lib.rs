//! The in-car head unit of vrbridge: the thin tokio shell around the
//! [`car`] crate's [`car::CarComputer`] — GPS sources, BSM input and output
//! through the shared `transport` crate, CAN output (SocketCAN or a candump
//! log), and the main loop ([`shell`]).

#![warn(missing_docs)]

pub mod shell;
