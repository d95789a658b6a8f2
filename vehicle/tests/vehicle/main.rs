//! The head unit shell's tests (the corridor bench, MQTT, NMEA, the watchdog): one test binary.

mod common;
mod corridor;
mod mqtt;
mod nmea;
mod watchdog;
