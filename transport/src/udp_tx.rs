//! Sending frames to an OBU/RSU over UDP, one datagram per frame.

use crate::framing::Framing;
use j2735::ifm::{immediate_forward, IfmSettings};
use std::net::SocketAddr;
use tokio::net::UdpSocket;

/// A UDP socket that sends frames to radios.
#[derive(Debug)]
pub struct UdpTx {
    socket: UdpSocket,
    ifm: IfmSettings,
}

impl UdpTx {
    /// Binds the sending socket (`0.0.0.0:0` for any local port).
    pub async fn bind(local: SocketAddr) -> std::io::Result<UdpTx> {
        Ok(UdpTx {
            socket: UdpSocket::bind(local).await?,
            ifm: IfmSettings::default(),
        })
    }

    /// Uses these Immediate Forward settings for [`Framing::Ifm`] (default:
    /// BSM, PSID 0x20, priority 7, continuous, channel 172).
    pub fn with_ifm_settings(mut self, settings: IfmSettings) -> UdpTx {
        self.ifm = settings;
        self
    }

    /// The local address the datagrams leave from.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// The datagram that carries `frame` in `framing`.
    pub fn datagram(&self, frame: &[u8], framing: Framing) -> Vec<u8> {
        match framing {
            Framing::Raw => frame.to_vec(),
            Framing::Ifm => immediate_forward(&self.ifm, frame).into_bytes(),
        }
    }

    /// Sends one bare MessageFrame to `to`, framed as asked.
    pub async fn send_frame(
        &self,
        to: SocketAddr,
        frame: &[u8],
        framing: Framing,
    ) -> std::io::Result<()> {
        match framing {
            Framing::Raw => self.send_datagram(to, frame).await,
            Framing::Ifm => self.send_datagram(to, &self.datagram(frame, framing)).await,
        }
    }

    /// Sends `datagram` as it is.
    pub async fn send_datagram(&self, to: SocketAddr, datagram: &[u8]) -> std::io::Result<()> {
        let sent = self.socket.send_to(datagram, to).await?;
        if sent != datagram.len() {
            return Err(std::io::Error::other(format!(
                "sent {sent} of {} bytes to {to}",
                datagram.len()
            )));
        }
        Ok(())
    }

    /// Sends without waiting: `Ok(false)` when the socket buffer is full
    /// right now (the datagram is dropped, so a slow network never holds up
    /// the simulator step).
    pub fn try_send_datagram(&self, to: SocketAddr, datagram: &[u8]) -> std::io::Result<bool> {
        match self.socket.try_send_to(datagram, to) {
            Ok(_) => Ok(true),
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(false),
            Err(e) => Err(e),
        }
    }
}
