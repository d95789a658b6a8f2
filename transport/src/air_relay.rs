//! The shell of `vrbridge air`: datagrams taken on one UDP socket pass
//! through an [`air::AirLink`] (which decides their fate, handed each one's
//! arrival time) and leave from another socket when they are due.

use crate::log_limit::LogLimiter;
use air::AirLink;
use std::future::Future;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio::net::UdpSocket;

/// The largest UDP payload.
const MAX_DATAGRAM: usize = 65_507;

/// Why the relay could not start.
#[derive(Debug, thiserror::Error)]
#[error("{flag}: cannot bind udp://{addr}: {source}")]
pub struct RelayBindError {
    /// Which side (`--listen`, `--from`).
    pub flag: &'static str,
    /// The address.
    pub addr: SocketAddr,
    /// The OS error.
    pub source: std::io::Error,
}

/// Both sockets of one direction of the air.
#[derive(Debug)]
pub struct AirRelay {
    rx: UdpSocket,
    tx: UdpSocket,
    to: SocketAddr,
}

impl AirRelay {
    /// Binds `listen` (taking datagrams) and `from` (sending them to `to`).
    pub async fn bind(
        listen: SocketAddr,
        from: SocketAddr,
        to: SocketAddr,
    ) -> Result<AirRelay, RelayBindError> {
        let bind = |flag, addr| async move {
            UdpSocket::bind(addr)
                .await
                .map_err(|source| RelayBindError { flag, addr, source })
        };
        Ok(AirRelay {
            rx: bind("--listen", listen).await?,
            tx: bind("--from", from).await?,
            to,
        })
    }

    /// The address datagrams leave from.
    pub fn sending_from(&self) -> Option<SocketAddr> {
        self.tx.local_addr().ok()
    }

    /// Relays until `stop` completes or `duration` has passed since
    /// `started` (the instant the link's times count from); returns the
    /// count of sends that failed.
    pub async fn run(
        &self,
        link: &mut AirLink,
        started: Instant,
        duration: Option<Duration>,
        stop: impl Future<Output = ()>,
    ) -> u64 {
        let deadline = duration.map(|d| tokio::time::Instant::from_std(started + d));
        let mut send_errors = 0u64;
        let mut send_log = LogLimiter::default();
        let mut recv_log = LogLimiter::default();
        let mut buf = vec![0u8; MAX_DATAGRAM + 1];
        tokio::pin!(stop);
        loop {
            while let Some(bytes) = link.poll(started.elapsed()) {
                if let Err(err) = self.tx.send_to(&bytes, self.to).await {
                    send_errors += 1;
                    if let Some(held) = send_log.allow(Instant::now()) {
                        tracing::warn!(
                            "air: sending to udp://{}: {err} ({held} more not logged)",
                            self.to
                        );
                    }
                }
            }
            let wake = link
                .next_due()
                .map(|due| tokio::time::Instant::from_std(started + due));
            let wake = match (wake, deadline) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            let sleep = async {
                match wake {
                    Some(at) => tokio::time::sleep_until(at).await,
                    None => std::future::pending().await,
                }
            };
            tokio::select! {
                received = self.rx.recv_from(&mut buf) => match received {
                    Ok((len, _)) => link.on_datagram(started.elapsed(), buf[..len].to_vec()),
                    Err(err) => {
                        if let Some(held) = recv_log.allow(Instant::now()) {
                            tracing::warn!("air: receiving: {err} ({held} more not logged)");
                        }
                    }
                },
                () = sleep => {}
                () = &mut stop => return send_errors,
            }
            if deadline.is_some_and(|d| tokio::time::Instant::now() >= d) {
                return send_errors;
            }
        }
    }
}
