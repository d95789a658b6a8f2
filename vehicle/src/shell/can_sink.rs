//! CAN output: a SocketCAN interface, a candump log file or cannelloni over
//! UDP.

use super::endpoints::CanEndpoint;
use car::can::candump::log_line;
use car::can::cannelloni;
use car::can::CanFrame;
use std::io::Write;

/// An open CAN output.
pub enum CanSink {
    /// A SocketCAN raw socket, non-blocking: a full TX queue drops the frame
    /// (counted) rather than stalling the control cycle.
    SocketCan(socketcan::CanSocket),
    /// A candump log.
    Candump {
        /// The file, buffered.
        file: std::io::BufWriter<std::fs::File>,
        /// Interface name written on each line.
        interface: String,
    },
    /// cannelloni datagrams, one per frame so none waits for the next
    /// cycle; non-blocking, so a full buffer drops the frame (counted).
    Cannelloni {
        /// Connected to the receiver.
        socket: std::net::UdpSocket,
        /// The datagrams' sequence number.
        seq: u8,
    },
}

/// Why the output could not be opened or written.
#[derive(Debug, thiserror::Error)]
pub enum CanSinkError {
    /// Opening the interface or file failed.
    #[error("cannot open {what}: {source}")]
    Open {
        /// Interface or path.
        what: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Writing failed.
    #[error("CAN write failed: {0}")]
    Write(#[from] std::io::Error),
    /// The frame's identifier does not fit its format.
    #[error("CAN id {0:#x} does not fit")]
    BadId(u32),
}

impl CanSink {
    /// Opens the endpoint; `interface` names the bus in candump lines.
    pub fn open(endpoint: &CanEndpoint, interface: &str) -> Result<CanSink, CanSinkError> {
        match endpoint {
            CanEndpoint::SocketCan(iface) => {
                use socketcan::Socket;
                let socket =
                    socketcan::CanSocket::open(iface).map_err(|source| CanSinkError::Open {
                        what: format!("SocketCAN interface {iface}"),
                        source,
                    })?;
                socket
                    .set_nonblocking(true)
                    .map_err(|source| CanSinkError::Open {
                        what: format!("SocketCAN interface {iface}"),
                        source,
                    })?;
                Ok(CanSink::SocketCan(socket))
            }
            CanEndpoint::Candump(path) => {
                let file = std::fs::File::create(path).map_err(|source| CanSinkError::Open {
                    what: path.display().to_string(),
                    source,
                })?;
                Ok(CanSink::Candump {
                    file: std::io::BufWriter::new(file),
                    interface: interface.to_string(),
                })
            }
            CanEndpoint::Cannelloni(to) => {
                let open = |source| CanSinkError::Open {
                    what: format!("cannelloni://{to}"),
                    source,
                };
                let any: std::net::SocketAddr = if to.is_ipv4() {
                    ([0, 0, 0, 0], 0).into()
                } else {
                    (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
                };
                let socket = std::net::UdpSocket::bind(any).map_err(open)?;
                socket.connect(to).map_err(open)?;
                socket.set_nonblocking(true).map_err(open)?;
                Ok(CanSink::Cannelloni { socket, seq: 0 })
            }
        }
    }

    /// Sends one frame stamped `unix_us`.
    pub fn send(&mut self, frame: &CanFrame, unix_us: i64) -> Result<(), CanSinkError> {
        match self {
            CanSink::SocketCan(socket) => {
                use socketcan::{EmbeddedFrame, ExtendedId, Socket, StandardId};
                let data = frame.payload();
                let out = if frame.extended {
                    let id = ExtendedId::new(frame.id).ok_or(CanSinkError::BadId(frame.id))?;
                    socketcan::CanFrame::new(id, data)
                } else {
                    let id = u16::try_from(frame.id)
                        .ok()
                        .and_then(StandardId::new)
                        .ok_or(CanSinkError::BadId(frame.id))?;
                    socketcan::CanFrame::new(id, data)
                };
                let out = out.ok_or(CanSinkError::BadId(frame.id))?;
                socket.write_frame(&out)?;
                Ok(())
            }
            CanSink::Candump { file, interface } => {
                writeln!(file, "{}", log_line(frame, interface, unix_us))?;
                Ok(())
            }
            CanSink::Cannelloni { socket, seq } => {
                let datagram = cannelloni::encode(*seq, std::slice::from_ref(frame));
                *seq = seq.wrapping_add(1);
                socket.send(&datagram)?;
                Ok(())
            }
        }
    }

    /// Flushes buffered log lines.
    pub fn flush(&mut self) -> Result<(), CanSinkError> {
        if let CanSink::Candump { file, .. } = self {
            file.flush()?;
        }
        Ok(())
    }
}
