//! The I/O endpoints the CLI names: `udp://`, `mqtt://`, `serial:`,
//! `gpsd://`, `nmea-file:`, `socketcan:`, `candump:`. Parsing only.

use ipnet::IpNet;
use std::net::SocketAddr;
use std::path::PathBuf;
use transport::MqttUrl;

/// An endpoint string that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("bad {what} endpoint {given:?}: {}expected {expected}", reason.as_ref().map(|r| format!("{r}; ")).unwrap_or_default())]
pub struct EndpointError {
    /// Which flag.
    pub what: &'static str,
    /// What was given (an MQTT URL's password elided).
    pub given: String,
    /// What forms are accepted.
    pub expected: &'static str,
    /// What is wrong with it, when known.
    pub reason: Option<String>,
}

/// Where BSMs come from or go to.
#[derive(Debug, Clone, PartialEq)]
pub enum BsmEndpoint {
    /// UDP: bind address for input, destination for output.
    Udp(SocketAddr),
    /// MQTT broker (`embedded` starts one in this process).
    Mqtt(MqttUrl),
}

/// Where GPS comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GpsEndpoint {
    /// NMEA 0183 from a serial device at a baud rate.
    Serial {
        /// Device path.
        path: String,
        /// Baud rate (BU-353-S4: 4800).
        baud: u32,
    },
    /// gpsd's JSON protocol over TCP.
    Gpsd(String),
    /// NMEA sentences from a file, played at their timestamps' pace.
    NmeaFile(PathBuf),
}

/// Where CAN frames go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CanEndpoint {
    /// A SocketCAN interface (`can0`, `vcan0`).
    SocketCan(String),
    /// A candump log file.
    Candump(PathBuf),
    /// cannelloni's CAN over UDP to HOST:PORT (a `cannelloni` on another
    /// machine puts the frames on its bus; a rehearsal's car model reads them).
    Cannelloni(std::net::SocketAddr),
}

/// Default baud rate of a BU-353-S4 class receiver.
pub const DEFAULT_GPS_BAUD: u32 = 4800;

fn parse_bsm(what: &'static str, text: &str) -> Result<BsmEndpoint, EndpointError> {
    let err = || EndpointError {
        what,
        given: text.to_string(),
        expected: "udp://ADDR:PORT, mqtt://HOST[:PORT], mqtts://HOST[:PORT][?ca=FILE] or embedded",
        reason: None,
    };
    if let Some(addr) = text.strip_prefix("udp://") {
        return addr.parse().map(BsmEndpoint::Udp).map_err(|_| err());
    }
    if text.starts_with("mqtt://") || text.starts_with("mqtts://") || text == "embedded" {
        // The URL's own error says what is wrong and never shows a password.
        return text.parse::<MqttUrl>().map(BsmEndpoint::Mqtt).map_err(|e| {
            let (given, reason) = match e {
                transport::TransportError::InvalidUrl { url, reason } => (url, reason),
                other => ("(an MQTT URL)".to_string(), other.to_string()),
            };
            EndpointError {
                given,
                reason: Some(reason),
                ..err()
            }
        });
    }
    Err(err())
}

/// Parses `--bsm-in`.
pub fn parse_bsm_in(text: &str) -> Result<BsmEndpoint, EndpointError> {
    parse_bsm("--bsm-in", text)
}

/// Parses `--bsm-out`.
pub fn parse_bsm_out(text: &str) -> Result<BsmEndpoint, EndpointError> {
    parse_bsm("--bsm-out", text)
}

/// Parses `--gps`.
pub fn parse_gps(text: &str) -> Result<GpsEndpoint, EndpointError> {
    let err = || EndpointError {
        what: "--gps",
        given: text.to_string(),
        expected: "serial:/dev/ttyUSB0[@4800], gpsd://HOST:PORT or nmea-file:PATH",
        reason: None,
    };
    if let Some(rest) = text.strip_prefix("serial:") {
        let (path, baud) = match rest.rsplit_once('@') {
            Some((p, b)) => (p, b.parse::<u32>().map_err(|_| err())?),
            None => (rest, DEFAULT_GPS_BAUD),
        };
        if path.is_empty() || baud == 0 {
            return Err(err());
        }
        return Ok(GpsEndpoint::Serial {
            path: path.to_string(),
            baud,
        });
    }
    if let Some(addr) = text.strip_prefix("gpsd://") {
        if addr.is_empty() {
            return Err(err());
        }
        let addr = if addr.contains(':') {
            addr.to_string()
        } else {
            format!("{addr}:2947")
        };
        return Ok(GpsEndpoint::Gpsd(addr));
    }
    if let Some(path) = text.strip_prefix("nmea-file:") {
        if path.is_empty() {
            return Err(err());
        }
        return Ok(GpsEndpoint::NmeaFile(PathBuf::from(path)));
    }
    Err(err())
}

/// Parses `--can`.
pub fn parse_can(text: &str) -> Result<CanEndpoint, EndpointError> {
    let err = || EndpointError {
        what: "--can",
        given: text.to_string(),
        expected: "socketcan:IFACE, candump:PATH or cannelloni://HOST:PORT",
        reason: None,
    };
    if let Some(iface) = text.strip_prefix("socketcan:") {
        // Linux interface names are at most 15 bytes.
        if iface.is_empty() || iface.len() > 15 {
            return Err(err());
        }
        return Ok(CanEndpoint::SocketCan(iface.to_string()));
    }
    if let Some(path) = text.strip_prefix("candump:") {
        if path.is_empty() {
            return Err(err());
        }
        return Ok(CanEndpoint::Candump(PathBuf::from(path)));
    }
    if let Some(host_port) = text.strip_prefix("cannelloni://") {
        use std::net::ToSocketAddrs;
        let addr = host_port
            .to_socket_addrs()
            .ok()
            .and_then(|mut addrs| addrs.next())
            .ok_or_else(err)?;
        return Ok(CanEndpoint::Cannelloni(addr));
    }
    Err(err())
}

/// Parses one allow-list entry: an address (`192.168.1.20`, `::1`) or a
/// network (`192.168.1.0/24`).
pub fn parse_allow_entry(text: &str) -> Result<IpNet, EndpointError> {
    let text = text.trim();
    car::config::parse_allow_entry(text).map_err(|_| EndpointError {
        what: "--bsm-in-allow",
        given: text.to_string(),
        expected: "IP addresses or networks (ADDR or ADDR/PREFIX), comma-separated",
        reason: None,
    })
}

/// Parses `--bsm-in-allow ADDR,NET/PREFIX,...`.
pub fn parse_allow(text: &str) -> Result<Vec<IpNet>, EndpointError> {
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(parse_allow_entry)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_documented_form_parses() {
        assert_eq!(
            parse_bsm_in("udp://0.0.0.0:5398").unwrap(),
            BsmEndpoint::Udp("0.0.0.0:5398".parse().unwrap())
        );
        assert!(matches!(
            parse_bsm_out("mqtt://localhost:1883"),
            Ok(BsmEndpoint::Mqtt(_))
        ));
        assert!(matches!(parse_bsm_in("embedded"), Ok(BsmEndpoint::Mqtt(_))));
        assert_eq!(
            parse_gps("serial:/dev/ttyUSB0").unwrap(),
            GpsEndpoint::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 4800
            }
        );
        assert_eq!(
            parse_gps("serial:/dev/ttyUSB0@9600").unwrap(),
            GpsEndpoint::Serial {
                path: "/dev/ttyUSB0".into(),
                baud: 9600
            }
        );
        assert_eq!(
            parse_gps("gpsd://127.0.0.1").unwrap(),
            GpsEndpoint::Gpsd("127.0.0.1:2947".into())
        );
        assert_eq!(
            parse_gps("nmea-file:a.nmea").unwrap(),
            GpsEndpoint::NmeaFile("a.nmea".into())
        );
        assert_eq!(
            parse_can("socketcan:vcan0").unwrap(),
            CanEndpoint::SocketCan("vcan0".into())
        );
        assert_eq!(
            parse_can("candump:x.log").unwrap(),
            CanEndpoint::Candump("x.log".into())
        );
    }

    #[test]
    fn malformed_forms_are_errors() {
        for bad in ["udp://nope", "tcp://1.2.3.4:5", ""] {
            assert!(parse_bsm_in(bad).is_err(), "{bad}");
        }
        for bad in ["serial:", "serial:/dev/x@fast", "gpsd://", "file:x"] {
            assert!(parse_gps(bad).is_err(), "{bad}");
        }
        for bad in ["socketcan:", "socketcan:averyveryverylongname", "can0"] {
            assert!(parse_can(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn allow_lists_take_addresses_and_networks() {
        let list = parse_allow("127.0.0.2, 10.0.0.0/8,::1").unwrap();
        let shown: Vec<String> = list.iter().map(ToString::to_string).collect();
        assert_eq!(shown, ["127.0.0.2/32", "10.0.0.0/8", "::1/128"]);
        for bad in ["127.0.0.300", "10.0.0.0/33", "obu"] {
            let e = parse_allow(bad).unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains("ADDR/PREFIX"), "{e}");
        }
    }

    #[test]
    fn a_bad_mqtt_url_says_why_and_hides_the_password() {
        let e = parse_bsm_in("mqtts://car:s3cret@broker:8883?cafile=ca.pem").unwrap_err();
        let text = e.to_string();
        assert!(text.contains("cafile"), "{text}");
        assert!(!text.contains("s3cret"), "{text}");
    }
}
