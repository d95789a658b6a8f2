//! The recordings crate's tests (readers, damage, tshark, tcpdump): one test binary.

mod common;
mod damage;
mod pcapng_tshark;
mod readers;
mod tcpdump_capture;
