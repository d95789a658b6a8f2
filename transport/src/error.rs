//! Why a transport could not be set up.

/// A transport that could not be set up. Once running, transports never
/// fail on outside input: they count and drop it.
#[derive(Debug, thiserror::Error)]
pub enum TransportError {
    /// The MQTT URL does not parse.
    #[error("invalid MQTT URL `{url}`: {reason}")]
    InvalidUrl {
        /// The URL as given.
        url: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A file named in an `mqtts://` URL (`ca`, `cert`, `key`) cannot be
    /// read or holds no usable PEM item.
    #[error("TLS {role} file `{}`: {reason}", .path.display())]
    TlsFile {
        /// Which file: `CA`, `client certificate` or `client key`.
        role: &'static str,
        /// The path as given in the URL.
        path: std::path::PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// TLS could not be set up for `mqtts://` (no trusted roots, a client
    /// certificate that does not match its key).
    #[error("TLS for MQTT broker {host}:{port}: {reason}")]
    Tls {
        /// Broker host.
        host: String,
        /// Broker port.
        port: u16,
        /// What went wrong.
        reason: String,
    },
    /// `embedded` was passed where a broker address is needed.
    #[error(
        "the URL `embedded` names no broker: start an EmbeddedBroker and connect to its address"
    )]
    EmbeddedNeedsBroker,
    /// The embedded broker did not start.
    #[error("embedded MQTT broker on {addr}: {reason}")]
    Broker {
        /// Where it was to listen.
        addr: std::net::SocketAddr,
        /// What went wrong.
        reason: String,
    },
    /// The broker did not accept the connection in time.
    #[error("MQTT broker {host}:{port}: {reason}")]
    Connect {
        /// Broker host.
        host: String,
        /// Broker port.
        port: u16,
        /// What went wrong.
        reason: String,
    },
    /// A socket operation failed.
    #[error(transparent)]
    Io(#[from] std::io::Error),
}
