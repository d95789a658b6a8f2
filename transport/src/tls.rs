//! The rustls client configuration for `mqtts://` (ring provider: the
//! aws-lc-rs default would add a long C build for no gain here).
//!
//! Everything read from disk is checked here, before the first connection
//! attempt, so a missing or garbage file is a typed error naming the file
//! rather than a handshake failure retried with backoff.

use crate::error::TransportError;
use crate::mqtt_url::MqttUrl;
use rustls::pki_types::pem::PemObject;
use rustls::pki_types::{CertificateDer, PrivateKeyDer};
use rustls::{ClientConfig, RootCertStore};
use std::path::Path;
use std::sync::Arc;

/// The client configuration for `url`: its `ca` file or the system roots
/// as trust, and its `cert`/`key` pair as client certificate if given.
pub(crate) fn client_config(url: &MqttUrl) -> Result<ClientConfig, TransportError> {
    let roots = match &url.ca_file {
        Some(path) => ca_roots(path)?,
        None => system_roots(url)?,
    };
    // rustls 0.23.48 deprecates the ring provider only because it lacks the
    // post-quantum key exchange that aws-lc-rs has; ring is the choice here
    // to keep aws-lc's C build out, and its classical TLS 1.2/1.3 suites
    // are what brokers such as mosquitto offer.
    #[allow(deprecated)]
    let provider = Arc::new(rustls::crypto::ring::default_provider());
    let builder = ClientConfig::builder_with_provider(provider)
        .with_safe_default_protocol_versions()
        .map_err(|e| setup_error(url, e.to_string()))?
        .with_root_certificates(roots);
    match (&url.client_cert, &url.client_key) {
        (Some(cert), Some(key)) => {
            let chain = certificates(cert, "client certificate")?;
            let key_der = private_key(key)?;
            builder.with_client_auth_cert(chain, key_der).map_err(|e| {
                setup_error(
                    url,
                    format!(
                        "client certificate `{}` with key `{}`: {e}",
                        cert.display(),
                        key.display()
                    ),
                )
            })
        }
        // The URL parser insists on both or neither.
        _ => Ok(builder.with_no_client_auth()),
    }
}

fn setup_error(url: &MqttUrl, reason: String) -> TransportError {
    TransportError::Tls {
        host: url.host.clone(),
        port: url.port,
        reason,
    }
}

fn file_error(role: &'static str, path: &Path, reason: impl ToString) -> TransportError {
    TransportError::TlsFile {
        role,
        path: path.to_path_buf(),
        reason: reason.to_string(),
    }
}

/// Reads the file whole: certificates and keys are small, and reading
/// first lets "cannot read" and "not PEM" be told apart.
fn read(role: &'static str, path: &Path) -> Result<Vec<u8>, TransportError> {
    std::fs::read(path).map_err(|e| file_error(role, path, e))
}

/// Every certificate in a PEM file; at least one, or the file is wrong.
fn certificates(
    path: &Path,
    role: &'static str,
) -> Result<Vec<CertificateDer<'static>>, TransportError> {
    let bytes = read(role, path)?;
    let certs = CertificateDer::pem_slice_iter(&bytes)
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| file_error(role, path, format!("not valid PEM: {e}")))?;
    if certs.is_empty() {
        return Err(file_error(
            role,
            path,
            "no PEM certificate (-----BEGIN CERTIFICATE-----) in it",
        ));
    }
    Ok(certs)
}

/// The CA file's certificates as the only trust anchors.
fn ca_roots(path: &Path) -> Result<RootCertStore, TransportError> {
    let mut roots = RootCertStore::empty();
    for cert in certificates(path, "CA")? {
        roots
            .add(cert)
            .map_err(|e| file_error("CA", path, format!("unusable certificate: {e}")))?;
    }
    Ok(roots)
}

/// The operating system's trust store. A store that cannot be read in part
/// is logged and the rest used; one with nothing usable is an error, since
/// no broker could ever be verified against it.
fn system_roots(url: &MqttUrl) -> Result<RootCertStore, TransportError> {
    let found = rustls_native_certs::load_native_certs();
    for error in &found.errors {
        tracing::debug!(%error, "system CA certificates: skipped");
    }
    let mut roots = RootCertStore::empty();
    let (added, ignored) = roots.add_parsable_certificates(found.certs);
    tracing::debug!(added, ignored, "system CA certificates loaded");
    if roots.is_empty() {
        return Err(setup_error(
            url,
            "no system CA certificates found; install ca-certificates or name the broker's CA with ?ca=FILE".into(),
        ));
    }
    Ok(roots)
}

/// The first private key in a PEM file (PKCS#8, PKCS#1 or SEC1).
fn private_key(path: &Path) -> Result<PrivateKeyDer<'static>, TransportError> {
    let bytes = read("client key", path)?;
    PrivateKeyDer::from_pem_slice(&bytes).map_err(|e| match e {
        rustls::pki_types::pem::Error::NoItemsFound => {
            file_error("client key", path, "no PEM private key in it")
        }
        e => file_error("client key", path, format!("not valid PEM: {e}")),
    })
}
