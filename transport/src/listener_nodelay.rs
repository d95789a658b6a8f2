//! TCP_NODELAY for the embedded broker's connections.
//!
//! rumqttd 0.20 accepts connections without TCP_NODELAY and offers no hook
//! to set it, so every small PUBLISH it forwards waits for the subscriber's
//! delayed ACK (≈40 ms on Linux) whenever an earlier one is unacknowledged.
//! On Linux an accepted socket inherits TCP_NODELAY from its listening
//! socket, and the broker runs in this process: finding its listener among
//! our own file descriptors and setting the option there gives every
//! connection accepted afterwards TCP_NODELAY.

use socket2::SockRef;
use std::net::SocketAddr;
use std::os::fd::{BorrowedFd, RawFd};

/// Sets TCP_NODELAY on every socket of this process bound to `addr` that has
/// no peer (the listener), and returns how many it set. Connected sockets on
/// that address (accepted before this call) are set too.
pub(crate) fn set_on_listener(addr: SocketAddr) -> std::io::Result<usize> {
    let mut set = 0;
    for entry in std::fs::read_dir("/proc/self/fd")? {
        let Some(fd) = entry?
            .file_name()
            .to_str()
            .and_then(|name| name.parse::<RawFd>().ok())
        else {
            continue;
        };
        // SAFETY: the descriptor is only borrowed for the calls below. If
        // another thread closes it meanwhile, the calls fail with EBADF; if
        // the number is reused, the address check below runs on the new
        // socket, and setting TCP_NODELAY on a socket bound to the broker's
        // address is what we want anyway.
        #[allow(unsafe_code)]
        let borrowed = unsafe { BorrowedFd::borrow_raw(fd) };
        let socket = SockRef::from(&borrowed);
        let Ok(local) = socket.local_addr() else {
            continue; // not a socket
        };
        if local.as_socket() != Some(addr) {
            continue;
        }
        // A socket closed meanwhile (EBADF) is no longer ours to set.
        if socket.set_tcp_nodelay(true).is_ok() {
            set += 1;
        }
    }
    Ok(set)
}

/// Every socket of this process bound to `addr`: its peer (none for the
/// listener) and its TCP_NODELAY.
#[cfg(test)]
pub(crate) fn sockets_at(addr: SocketAddr) -> Vec<(Option<SocketAddr>, bool)> {
    let mut found = Vec::new();
    for entry in std::fs::read_dir("/proc/self/fd").unwrap() {
        let Ok(fd) = entry
            .unwrap()
            .file_name()
            .to_string_lossy()
            .parse::<RawFd>()
        else {
            continue;
        };
        // SAFETY: as in `set_on_listener`; only read.
        #[allow(unsafe_code)]
        let borrowed = unsafe { BorrowedFd::borrow_raw(fd) };
        let socket = SockRef::from(&borrowed);
        if socket.local_addr().ok().and_then(|a| a.as_socket()) == Some(addr) {
            let peer = socket.peer_addr().ok().and_then(|a| a.as_socket());
            found.push((peer, socket.tcp_nodelay().unwrap_or(false)));
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::{TcpListener, TcpStream};

    fn nodelay(stream: &TcpStream) -> bool {
        stream.nodelay().unwrap()
    }

    #[test]
    fn connections_accepted_after_inherit_nodelay() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        let _before_client = TcpStream::connect(addr).unwrap();
        let (before, _) = listener.accept().unwrap();
        assert!(!nodelay(&before), "the default is Nagle on");

        let set = set_on_listener(addr).unwrap();
        // The listener and the connection accepted before.
        assert_eq!(set, 2);
        assert!(nodelay(&before));

        let _client = TcpStream::connect(addr).unwrap();
        let (after, _) = listener.accept().unwrap();
        assert!(nodelay(&after));
    }

    #[test]
    fn other_sockets_are_left_alone() {
        let ours = TcpListener::bind("127.0.0.1:0").unwrap();
        let other = TcpListener::bind("127.0.0.1:0").unwrap();
        let _c = TcpStream::connect(other.local_addr().unwrap()).unwrap();
        let (accepted, _) = other.accept().unwrap();
        assert_eq!(set_on_listener(ours.local_addr().unwrap()).unwrap(), 1);
        assert!(!nodelay(&accepted));
    }
}
