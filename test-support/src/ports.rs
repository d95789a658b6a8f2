//! Loopback ports free right now (the OS picks; another process may take
//! one before it is used, which on a test machine is rare enough).

use std::net::{TcpListener, UdpSocket};

/// A UDP port free on 127.0.0.1.
pub fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a loopback UDP port")
        .port()
}

/// A TCP port free on 127.0.0.1.
pub fn free_tcp_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a loopback TCP port")
        .port()
}
