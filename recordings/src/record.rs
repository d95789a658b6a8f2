//! One captured datagram: the unit every reader yields and every writer takes.

use std::fmt;
use std::net::{Ipv4Addr, SocketAddr};

/// Port an MQTT broker listens on; used for the synthesised packets of MQTT
/// traffic, which never crossed a UDP socket.
pub const MQTT_PORT: u16 = 1883;

/// Whether we sent the datagram or received it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Sent by the recording process.
    Tx,
    /// Received by the recording process.
    Rx,
}

impl Direction {
    /// `"tx"` or `"rx"`, the form used in comments and JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::Tx => "tx",
            Direction::Rx => "rx",
        }
    }

    /// Parses `"tx"` / `"rx"`.
    pub fn parse(text: &str) -> Option<Direction> {
        match text {
            "tx" => Some(Direction::Tx),
            "rx" => Some(Direction::Rx),
            _ => None,
        }
    }
}

/// How the datagram travelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    /// A UDP datagram (to or from an OBU/RSU).
    Udp,
    /// An MQTT publish payload.
    Mqtt,
    /// A WAVE Short Message captured over the air (802.11p / OCB) or on
    /// the radio's own interface: the payload starts at the WSMP header.
    Wsmp,
}

impl Transport {
    /// `"udp"` or `"mqtt"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Transport::Udp => "udp",
            Transport::Mqtt => "mqtt",
            Transport::Wsmp => "wsmp",
        }
    }

    /// Parses `"udp"` / `"mqtt"`.
    pub fn parse(text: &str) -> Option<Transport> {
        match text {
            "udp" => Some(Transport::Udp),
            "mqtt" => Some(Transport::Mqtt),
            "wsmp" => Some(Transport::Wsmp),
            _ => None,
        }
    }
}

/// One datagram as captured: its payload may hold one J2735 frame, several,
/// or one inside 1609.2 / WSMP envelopes (see [`frames_of`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    /// Capture time, microseconds since the Unix epoch; `None` when the
    /// source had no time (hex lines without a timestamp).
    pub time_unix_us: Option<i64>,
    /// Tx or rx when the source says so; foreign captures don't.
    pub direction: Option<Direction>,
    /// UDP, MQTT or over-the-air WSMP.
    pub transport: Transport,
    /// Sender's address.
    pub src: SocketAddr,
    /// Receiver's address.
    pub dst: SocketAddr,
    /// The datagram's bytes.
    pub payload: Vec<u8>,
    /// The MQTT topic it was published on, for MQTT records that name it.
    pub topic: Option<String>,
}

/// `0.0.0.0:0`: the address of a record whose source gave none.
pub(crate) fn unspecified() -> SocketAddr {
    SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0))
}

impl Record {
    /// A datagram we sent from `local` to `peer`.
    pub fn tx(
        time_unix_us: i64,
        transport: Transport,
        local: SocketAddr,
        peer: SocketAddr,
        payload: Vec<u8>,
    ) -> Record {
        Record {
            time_unix_us: Some(time_unix_us),
            direction: Some(Direction::Tx),
            transport,
            src: local,
            dst: peer,
            payload,
            topic: None,
        }
    }

    /// A datagram we received on `local` from `peer`.
    pub fn rx(
        time_unix_us: i64,
        transport: Transport,
        local: SocketAddr,
        peer: SocketAddr,
        payload: Vec<u8>,
    ) -> Record {
        Record {
            time_unix_us: Some(time_unix_us),
            direction: Some(Direction::Rx),
            transport,
            src: peer,
            dst: local,
            payload,
            topic: None,
        }
    }

    /// The record with the MQTT topic it was published on.
    pub fn with_topic(mut self, topic: impl Into<String>) -> Record {
        self.topic = Some(topic.into());
        self
    }

    /// The other end: the destination of a sent datagram, else the source.
    pub fn peer(&self) -> SocketAddr {
        match self.direction {
            Some(Direction::Tx) => self.dst,
            _ => self.src,
        }
    }

    /// Our end: the source of a sent datagram, else the destination.
    pub fn local(&self) -> SocketAddr {
        match self.direction {
            Some(Direction::Tx) => self.src,
            _ => self.dst,
        }
    }

    /// The addresses written into synthesised packets: MQTT traffic never
    /// crossed a UDP socket, so where an address is missing it becomes
    /// 127.0.0.1 and the broker side gets port 1883.
    pub(crate) fn wire_addresses(&self) -> (SocketAddr, SocketAddr) {
        let fill = |addr: SocketAddr, port: u16| -> SocketAddr {
            if addr.ip().is_unspecified() || addr.port() == 0 {
                SocketAddr::from((
                    Ipv4Addr::LOCALHOST,
                    if addr.port() == 0 { port } else { addr.port() },
                ))
            } else {
                addr
            }
        };
        match self.transport {
            Transport::Udp | Transport::Wsmp => (self.src, self.dst),
            // The broker is the peer; our own end gets an ephemeral-looking port.
            Transport::Mqtt => match self.direction {
                Some(Direction::Rx) => (fill(self.src, MQTT_PORT), fill(self.dst, 49152)),
                _ => (fill(self.src, 49152), fill(self.dst, MQTT_PORT)),
            },
        }
    }
}

impl fmt::Display for Record {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {} {} -> {} ({} bytes)",
            self.direction.map_or("?", Direction::as_str),
            self.transport.as_str(),
            self.src,
            self.dst,
            self.payload.len()
        )
    }
}

/// The J2735 frames in a record's payload, bare or inside 1609.2 / WSMP.
pub fn frames_of(record: &Record) -> j2735::Frames<'_> {
    j2735::frames(&record.payload)
}
