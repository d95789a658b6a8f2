//! Where the MQTT broker is: `embedded`, `mqtt://[user[:pass]@]host[:port]`
//! or `mqtts://[user[:pass]@]host[:port][?ca=FILE][&cert=FILE&key=FILE]`.
//!
//! The `mqtts://` query names PEM files: `ca` the certificates to trust
//! instead of the system's roots, `cert` and `key` a client certificate for
//! mutual TLS. The files are only read when connecting, so a URL parses on a
//! machine that does not hold them (e.g. a config checked elsewhere).

use crate::error::TransportError;
use std::fmt;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::str::FromStr;

/// Which kind of broker address.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MqttScheme {
    /// The process starts its own broker on loopback ([`crate::EmbeddedBroker`]).
    Embedded,
    /// Plain TCP (`mqtt://`).
    Tcp,
    /// TLS (`mqtts://`, rustls with the ring provider).
    Tls,
}

/// A broker address with optional credentials.
#[derive(Clone, PartialEq, Eq)]
pub struct MqttUrl {
    /// Which kind.
    pub scheme: MqttScheme,
    /// Host name or IP (empty for `embedded`).
    pub host: String,
    /// TCP port (0 for `embedded`).
    pub port: u16,
    /// User name, if any.
    pub username: Option<String>,
    /// Password, if any.
    pub password: Option<String>,
    /// `mqtts://` only (`?ca=`): PEM certificates to trust instead of the
    /// system's roots.
    pub ca_file: Option<PathBuf>,
    /// `mqtts://` only (`&cert=`, with `key`): PEM client certificate chain
    /// for mutual TLS.
    pub client_cert: Option<PathBuf>,
    /// `mqtts://` only (`&key=`, with `cert`): PEM private key of the client
    /// certificate.
    pub client_key: Option<PathBuf>,
}

impl MqttUrl {
    /// `mqtt://` to an address (e.g. an [`crate::EmbeddedBroker`]'s).
    pub fn tcp(addr: SocketAddr) -> MqttUrl {
        MqttUrl {
            scheme: MqttScheme::Tcp,
            host: addr.ip().to_string(),
            port: addr.port(),
            username: None,
            password: None,
            ca_file: None,
            client_cert: None,
            client_key: None,
        }
    }

    /// Whether this asks for the embedded broker.
    pub fn is_embedded(&self) -> bool {
        self.scheme == MqttScheme::Embedded
    }
}

impl fmt::Debug for MqttUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // Never print a password.
        write!(f, "MqttUrl({self})")
    }
}

impl fmt::Display for MqttUrl {
    /// The URL with the password elided.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let scheme = match self.scheme {
            MqttScheme::Embedded => return f.write_str("embedded"),
            MqttScheme::Tcp => "mqtt",
            MqttScheme::Tls => "mqtts",
        };
        write!(f, "{scheme}://")?;
        if let Some(user) = &self.username {
            write!(f, "{user}")?;
            if self.password.is_some() {
                write!(f, ":***")?;
            }
            write!(f, "@")?;
        }
        if self.host.contains(':') {
            write!(f, "[{}]:{}", self.host, self.port)?;
        } else {
            write!(f, "{}:{}", self.host, self.port)?;
        }
        // Paths are not secret; escaped so the text parses back to the same URL.
        let mut separator = '?';
        for (key, path) in [
            ("ca", &self.ca_file),
            ("cert", &self.client_cert),
            ("key", &self.client_key),
        ] {
            if let Some(path) = path {
                write!(
                    f,
                    "{separator}{key}={}",
                    percent_encode(&path.to_string_lossy())
                )?;
                separator = '&';
            }
        }
        Ok(())
    }
}

/// Escapes what would end or confuse a query value; `/` and `:` stay
/// readable.
fn percent_encode(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for byte in text.bytes() {
        if byte.is_ascii_alphanumeric() || b"-._~/:".contains(&byte) {
            out.push(byte as char);
        } else {
            out.push_str(&format!("%{byte:02X}"));
        }
    }
    out
}

fn invalid(url: &str, reason: &str) -> TransportError {
    TransportError::InvalidUrl {
        url: redact(url),
        reason: reason.to_string(),
    }
}

/// The URL with anything between `:` and `@` in the authority blanked, for
/// error messages.
fn redact(url: &str) -> String {
    match (url.find("://"), url.rfind('@')) {
        (Some(s), Some(at)) if at > s => {
            let authority = &url[s + 3..at];
            match authority.find(':') {
                Some(colon) => {
                    format!("{}{}:***{}", &url[..s + 3], &authority[..colon], &url[at..])
                }
                None => url.to_string(),
            }
        }
        _ => url.to_string(),
    }
}

/// Decodes `%XX` escapes (credentials may hold `@` or `:`, file paths `&`
/// or `?`); `what` names the part for the error.
fn percent_decode(text: &str, url: &str, what: &str) -> Result<String, TransportError> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| invalid(url, &format!("bad %-escape in {what}")))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).map_err(|_| invalid(url, &format!("{what} are not UTF-8")))
}

/// The files named in an `mqtts://` query.
#[derive(Default)]
struct TlsFiles {
    ca: Option<PathBuf>,
    cert: Option<PathBuf>,
    key: Option<PathBuf>,
}

/// Parses `ca=FILE&cert=FILE&key=FILE` (any order, each at most once).
fn parse_query(query: &str, url: &str) -> Result<TlsFiles, TransportError> {
    let mut files = TlsFiles::default();
    for pair in query.split('&').filter(|p| !p.is_empty()) {
        let (key, value) = pair.split_once('=').unwrap_or((pair, ""));
        let key = percent_decode(key, url, "query keys")?;
        let slot = match key.as_str() {
            "ca" => &mut files.ca,
            "cert" => &mut files.cert,
            "key" => &mut files.key,
            _ => {
                return Err(invalid(
                    url,
                    &format!("unknown query key `{key}` (expected ca, cert, key)"),
                ))
            }
        };
        let value = percent_decode(value, url, "query values")?;
        if value.is_empty() {
            return Err(invalid(url, &format!("`{key}` needs a file path")));
        }
        if slot.replace(PathBuf::from(value)).is_some() {
            return Err(invalid(url, &format!("`{key}` given twice")));
        }
    }
    if files.cert.is_some() != files.key.is_some() {
        return Err(invalid(
            url,
            "a client certificate needs both `cert` and `key`",
        ));
    }
    Ok(files)
}

impl FromStr for MqttUrl {
    type Err = TransportError;

    fn from_str(url: &str) -> Result<MqttUrl, TransportError> {
        let url = url.trim();
        if url.eq_ignore_ascii_case("embedded") {
            return Ok(MqttUrl {
                scheme: MqttScheme::Embedded,
                host: String::new(),
                port: 0,
                username: None,
                password: None,
                ca_file: None,
                client_cert: None,
                client_key: None,
            });
        }
        let (scheme, rest, default_port) = if let Some(rest) = url.strip_prefix("mqtt://") {
            (MqttScheme::Tcp, rest, 1883)
        } else if let Some(rest) = url.strip_prefix("mqtts://") {
            (MqttScheme::Tls, rest, 8883)
        } else {
            return Err(invalid(
                url,
                "expected `embedded`, mqtt://HOST:PORT or mqtts://HOST:PORT",
            ));
        };
        // The authority ends at the first `/` or `?` (RFC 3986): a `?` in a
        // password must be written `%3F`, like a `/`.
        let authority_end = rest.find(['/', '?']).unwrap_or(rest.len());
        let authority = &rest[..authority_end];
        let query = rest[authority_end..]
            .split_once('?')
            .map(|(_, q)| q.split('#').next().unwrap_or_default());
        let files = match query {
            None => TlsFiles::default(),
            Some(q) if scheme == MqttScheme::Tls => parse_query(q, url)?,
            Some("") => TlsFiles::default(),
            Some(_) => {
                return Err(invalid(
                    url,
                    "query options (ca, cert, key) are TLS settings: use mqtts://",
                ))
            }
        };
        let (credentials, host_port) = match authority.rfind('@') {
            Some(at) => (Some(&authority[..at]), &authority[at + 1..]),
            None => (None, authority),
        };
        let (username, password) = match credentials {
            None => (None, None),
            Some(c) => match c.split_once(':') {
                Some((u, p)) => (
                    Some(percent_decode(u, url, "credentials")?),
                    Some(percent_decode(p, url, "credentials")?),
                ),
                None => (Some(percent_decode(c, url, "credentials")?), None),
            },
        };
        let (host, port_text) = if let Some(v6) = host_port.strip_prefix('[') {
            let end = v6
                .find(']')
                .ok_or_else(|| invalid(url, "unclosed `[` in host"))?;
            let after = &v6[end + 1..];
            let port = match after.strip_prefix(':') {
                Some(p) => Some(p),
                None if after.is_empty() => None,
                None => return Err(invalid(url, "junk after `]`")),
            };
            (&v6[..end], port)
        } else {
            match host_port.rsplit_once(':') {
                Some((h, p)) => (h, Some(p)),
                None => (host_port, None),
            }
        };
        if host.is_empty() {
            return Err(invalid(url, "no host"));
        }
        let port = match port_text {
            None => default_port,
            Some(p) => p
                .parse::<u16>()
                .ok()
                .filter(|&p| p != 0)
                .ok_or_else(|| invalid(url, "port must be 1..=65535"))?,
        };
        Ok(MqttUrl {
            scheme,
            host: host.to_string(),
            port,
            username,
            password,
            ca_file: files.ca,
            client_cert: files.cert,
            client_key: files.key,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_forms() {
        let e: MqttUrl = "embedded".parse().unwrap();
        assert!(e.is_embedded());
        let u: MqttUrl = "mqtt://bob:s%40cret@broker.local:1884".parse().unwrap();
        assert_eq!(u.scheme, MqttScheme::Tcp);
        assert_eq!(u.host, "broker.local");
        assert_eq!(u.port, 1884);
        assert_eq!(u.username.as_deref(), Some("bob"));
        assert_eq!(u.password.as_deref(), Some("s@cret"));
        assert_eq!(u.to_string(), "mqtt://bob:***@broker.local:1884");
        let d: MqttUrl = "mqtt://127.0.0.1".parse().unwrap();
        assert_eq!(d.port, 1883);
        let t: MqttUrl = "mqtts://[::1]".parse().unwrap();
        assert_eq!(
            (t.scheme, t.host.as_str(), t.port),
            (MqttScheme::Tls, "::1", 8883)
        );
    }

    #[test]
    fn mqtts_takes_tls_files_in_the_query() {
        let t: MqttUrl =
            "mqtts://bob:pw@broker:8884?ca=/etc/ca%20dir/ca.pem&cert=/c.pem&key=/c.key"
                .parse()
                .unwrap();
        assert_eq!(
            (t.scheme, t.host.as_str(), t.port),
            (MqttScheme::Tls, "broker", 8884)
        );
        assert_eq!(t.password.as_deref(), Some("pw"));
        assert_eq!(t.ca_file, Some(PathBuf::from("/etc/ca dir/ca.pem")));
        assert_eq!(t.client_cert, Some(PathBuf::from("/c.pem")));
        assert_eq!(t.client_key, Some(PathBuf::from("/c.key")));
        let shown = t.to_string();
        assert_eq!(
            shown,
            "mqtts://bob:***@broker:8884?ca=/etc/ca%20dir/ca.pem&cert=/c.pem&key=/c.key"
        );
        // What Display shows parses back to the same files.
        let again: MqttUrl = shown.parse().unwrap();
        assert_eq!(again.ca_file, t.ca_file);
        assert_eq!(again.client_key, t.client_key);

        let d: MqttUrl = "mqtts://h?ca=ca.pem".parse().unwrap();
        assert_eq!((d.port, d.ca_file), (8883, Some(PathBuf::from("ca.pem"))));
        let v6: MqttUrl = "mqtts://[::1]:9883/?ca=/a%26b.pem".parse().unwrap();
        assert_eq!((v6.host.as_str(), v6.port), ("::1", 9883));
        assert_eq!(v6.ca_file, Some(PathBuf::from("/a&b.pem")));
        let plain: MqttUrl = "mqtts://h".parse().unwrap();
        assert_eq!((plain.ca_file, plain.client_cert), (None, None));
    }

    #[test]
    fn bad_queries_say_what_is_wrong() {
        for (bad, says) in [
            ("mqtts://h?ca=/a&cafile=/b", "unknown query key `cafile`"),
            ("mqtts://h?ca=", "`ca` needs a file path"),
            ("mqtts://h?ca=/a&ca=/b", "`ca` given twice"),
            ("mqtts://h?cert=/c.pem", "both `cert` and `key`"),
            ("mqtts://h?key=/c.key", "both `cert` and `key`"),
            ("mqtts://h?ca=/a%zz", "bad %-escape in query values"),
            ("mqtt://h?ca=/a", "use mqtts://"),
        ] {
            let err = bad.parse::<MqttUrl>().unwrap_err();
            assert!(matches!(err, TransportError::InvalidUrl { .. }), "{err}");
            assert!(err.to_string().contains(says), "{bad}: {err}");
        }
        let err = "mqtts://u:pw@h?nope=1"
            .parse::<MqttUrl>()
            .unwrap_err()
            .to_string();
        assert!(!err.contains("pw@"), "{err}");
    }

    #[test]
    fn rejects_bad_ones_without_leaking_the_password() {
        for bad in [
            "http://x",
            "mqtt://",
            "mqtt://h:0",
            "mqtt://h:99999",
            "mqtt://u:pw@h:x",
        ] {
            let err = bad.parse::<MqttUrl>().unwrap_err().to_string();
            assert!(!err.contains("pw@"), "{err}");
        }
    }
}
