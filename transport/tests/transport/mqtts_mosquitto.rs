//! `mqtts://` against a real mosquitto with a TLS listener: a throw-away CA
//! and server certificate made by the `openssl` CLI, a frame through the
//! broker byte for byte, and the errors for an untrusted broker, a missing
//! or garbage CA file and a missing client certificate.
//!
//! Needs `mosquitto` and `openssl` (scripts/test.sh installs both;
//! test_support's rule for a missing one).

use std::net::TcpStream;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use test_support::{free_tcp_port, require_tool, tool, Scratch};
use transport::{topics, MqttLink, MqttOptions, MqttUrl, TransportError};

/// A core-only BSM MessageFrame (the README's `decode` example).
const FRAME_HEX: &str =
    "00142500404080c100005ad2748035a4e900080000000000800000007e7d07d07f80000aaa008008";

/// Hang guard for every connect: far above a loopback handshake, so it
/// only turns a hang into a failure; nothing asserts how fast it was.
const GUARD: Duration = Duration::from_secs(30);

fn frame() -> Vec<u8> {
    (0..FRAME_HEX.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&FRAME_HEX[i..i + 2], 16).unwrap())
        .collect()
}

/// mosquitto and openssl, looked up with test_support's rule (a failure
/// under scripts/test.sh, a SKIPPED line elsewhere); false to skip.
fn peers(test: &str) -> bool {
    require_tool(test, "mosquitto", "mosquitto").is_some()
        && require_tool(test, "openssl", "openssl").is_some()
}

/// A peer [`peers`] found.
fn binary(name: &str) -> PathBuf {
    tool(name).expect("looked up at the test's start")
}

fn openssl(dir: &Path, args: &[&str]) {
    let out = Command::new(binary("openssl"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("openssl runs");
    assert!(
        out.status.success(),
        "openssl {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A throw-away CA, a server certificate for 127.0.0.1/localhost and a
/// client certificate, all signed by it (P-256 keys: quick to make).
struct Pki {
    dir: Scratch,
}

impl Pki {
    fn new() -> Pki {
        let dir = Scratch::new("mqtts-pki");
        let d = dir.path();
        let ec = [
            "-newkey",
            "ec",
            "-pkeyopt",
            "ec_paramgen_curve:prime256v1",
            "-nodes",
        ];
        let mut ca = vec!["req", "-x509"];
        ca.extend(ec);
        ca.extend([
            "-keyout",
            "ca.key",
            "-out",
            "ca.pem",
            "-days",
            "2",
            "-subj",
            "/CN=vrbridge test CA",
            "-addext",
            "basicConstraints=critical,CA:TRUE",
            "-addext",
            "keyUsage=critical,keyCertSign,cRLSign",
        ]);
        openssl(d, &ca);
        for (name, cn, ext) in [
            (
                "server",
                "/CN=localhost",
                "subjectAltName=IP:127.0.0.1,DNS:localhost\nbasicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth\n",
            ),
            (
                "client",
                "/CN=vrbridge test client",
                "basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature\nextendedKeyUsage=clientAuth\n",
            ),
        ] {
            let (key, csr, pem, extfile) = (
                format!("{name}.key"),
                format!("{name}.csr"),
                format!("{name}.pem"),
                format!("{name}.ext"),
            );
            std::fs::write(d.join(&extfile), ext).unwrap();
            let mut req = vec!["req"];
            req.extend(ec);
            req.extend(["-keyout", &key, "-out", &csr, "-subj", cn]);
            openssl(d, &req);
            openssl(
                d,
                &[
                    "x509", "-req", "-in", &csr, "-CA", "ca.pem", "-CAkey", "ca.key",
                    "-set_serial", "2", "-days", "2", "-out", &pem, "-extfile", &extfile,
                ],
            );
            // openssl writes keys owner-only; mosquitto started as root
            // reads its files after dropping to the `mosquitto` user. These
            // keys are throw-away, so let anyone read them.
            std::fs::set_permissions(d.join(&key), std::fs::Permissions::from_mode(0o644))
                .unwrap();
        }
        Pki { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

/// mosquitto with one TLS listener on 127.0.0.1, killed on drop.
struct Mosquitto {
    child: Child,
    port: u16,
}

impl Mosquitto {
    /// Starts it and waits until it accepts TCP connections;
    /// `require_certificate` makes clients present one signed by the CA.
    fn start_tls(pki: &Pki, require_certificate: bool) -> Mosquitto {
        let port = free_tcp_port();
        let conf = pki.path(&format!("mosquitto-{port}.conf"));
        let log = pki.path(&format!("mosquitto-{port}.log"));
        std::fs::write(
            &conf,
            format!(
                "listener {port} 127.0.0.1\n\
                 cafile {}\ncertfile {}\nkeyfile {}\n\
                 require_certificate {require_certificate}\n\
                 allow_anonymous true\npersistence false\nset_tcp_nodelay true\n",
                pki.path("ca.pem").display(),
                pki.path("server.pem").display(),
                pki.path("server.key").display(),
            ),
        )
        .unwrap();
        let child = Command::new(binary("mosquitto"))
            .arg("-c")
            .arg(&conf)
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&log).unwrap())
            .spawn()
            .expect("mosquitto starts");
        let mut broker = Mosquitto { child, port };
        let deadline = Instant::now() + Duration::from_secs(10);
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            let exited = broker.child.try_wait().ok().flatten();
            assert!(
                exited.is_none() && Instant::now() < deadline,
                "mosquitto did not listen on {port} ({exited:?}): {}",
                std::fs::read_to_string(&log).unwrap_or_default()
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        broker
    }

    fn url(&self, query: &str) -> MqttUrl {
        format!("mqtts://127.0.0.1:{}{query}", self.port)
            .parse()
            .unwrap()
    }
}

impl Drop for Mosquitto {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `?ca=FILE` with the path escaped for the URL.
fn ca_query(path: &Path) -> String {
    let mut url = MqttUrl::tcp("127.0.0.1:1".parse().unwrap());
    url.scheme = transport::MqttScheme::Tls;
    url.ca_file = Some(path.to_path_buf());
    let shown = url.to_string();
    shown[shown.find('?').unwrap()..].to_string()
}

async fn connect(
    url: &MqttUrl,
    id: &str,
    subscribe: &[String],
) -> Result<MqttLink, TransportError> {
    let options = MqttOptions {
        connect_timeout: Duration::from_secs(5),
        ..Default::default()
    };
    tokio::time::timeout(GUARD, MqttLink::connect_with(url, id, subscribe, options))
        .await
        .expect("connect returns instead of hanging")
}

/// Publishes the frame until one arrives (QoS 0 promises nothing, so one
/// lost message must not fail the test) and checks it byte for byte.
async fn frame_goes_through(url: &MqttUrl) {
    let mut car = connect(url, "car", &[topics::virtual_filter("t")])
        .await
        .expect("subscriber connects over TLS");
    let bridge = connect(url, "bridge", &[])
        .await
        .expect("publisher connects over TLS");
    let id = [0xde, 0xad, 0xbe, 0xef];
    let mut received = None;
    for _ in 0..50 {
        assert!(bridge.publish(topics::virtual_bsm("t", id), frame()));
        if let Ok(message) = tokio::time::timeout(Duration::from_millis(200), car.recv()).await {
            received = message;
            break;
        }
    }
    let (topic, payload) = received.expect("a frame through the TLS broker");
    assert_eq!(topic, "t/bsm/virtual/DEADBEEF");
    assert_eq!(topics::id_of(&topic), Some(id));
    assert_eq!(payload, frame());
    assert!(bridge.is_connected() && car.is_connected());
    assert_eq!(car.counters().connects, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_frame_crosses_mosquitto_over_tls_byte_for_byte() {
    if !peers("a_frame_crosses_mosquitto_over_tls_byte_for_byte") {
        return;
    }
    let pki = Pki::new();
    let broker = Mosquitto::start_tls(&pki, false);
    frame_goes_through(&broker.url(&ca_query(&pki.path("ca.pem")))).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mutual_tls_with_a_client_certificate() {
    if !peers("mutual_tls_with_a_client_certificate") {
        return;
    }
    let pki = Pki::new();
    let broker = Mosquitto::start_tls(&pki, true);
    let ca = pki.path("ca.pem");
    let with_cert = broker.url(&format!(
        "?ca={}&cert={}&key={}",
        ca.display(),
        pki.path("client.pem").display(),
        pki.path("client.key").display()
    ));
    frame_goes_through(&with_cert).await;

    // Without one the broker refuses the handshake: an error, not a hang.
    let err = connect(&broker.url(&format!("?ca={}", ca.display())), "anon", &[])
        .await
        .unwrap_err();
    assert!(matches!(err, TransportError::Connect { .. }), "{err}");
    assert!(err.to_string().contains("&cert=FILE&key=FILE"), "{err}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_broker_the_system_roots_do_not_trust_is_refused_clearly() {
    if !peers("a_broker_the_system_roots_do_not_trust_is_refused_clearly") {
        return;
    }
    let pki = Pki::new();
    let broker = Mosquitto::start_tls(&pki, false);
    let err = connect(&broker.url(""), "x", &[]).await.unwrap_err();
    let text = err.to_string();
    match &err {
        // The usual case: the throw-away CA is in no system store.
        TransportError::Connect { .. } => {
            assert!(text.contains("certificate"), "{text}");
            assert!(text.contains("?ca=FILE"), "{text}");
        }
        // A machine without any CA certificates says that instead.
        TransportError::Tls { .. } => assert!(text.contains("CA"), "{text}"),
        other => panic!("unexpected error: {other}"),
    }
    assert!(text.contains(&broker.port.to_string()), "{text}");
}

#[tokio::test]
async fn a_missing_or_garbage_ca_file_is_named() {
    let dir = Scratch::new("mqtts-ca-file");
    let missing = dir.join("no-such-ca.pem");
    // Port 1: nothing is ever reached, the file is checked first.
    let url: MqttUrl = format!("mqtts://127.0.0.1:1{}", ca_query(&missing))
        .parse()
        .unwrap();
    let err = connect(&url, "x", &[]).await.unwrap_err();
    assert!(
        matches!(err, TransportError::TlsFile { role: "CA", .. }),
        "{err}"
    );
    assert!(
        err.to_string().contains(&missing.display().to_string()),
        "{err}"
    );

    let garbage = dir.join("garbage.pem");
    std::fs::write(&garbage, "this is not a certificate\n").unwrap();
    let url: MqttUrl = format!("mqtts://127.0.0.1:1{}", ca_query(&garbage))
        .parse()
        .unwrap();
    let err = connect(&url, "x", &[]).await.unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, TransportError::TlsFile { role: "CA", .. }),
        "{text}"
    );
    assert!(text.contains(&garbage.display().to_string()), "{text}");
    assert!(text.contains("no PEM certificate"), "{text}");

    let broken = dir.join("broken.pem");
    std::fs::write(&broken, "-----BEGIN CERTIFICATE-----\n!!!!\n").unwrap();
    let url: MqttUrl = format!("mqtts://127.0.0.1:1{}", ca_query(&broken))
        .parse()
        .unwrap();
    let err = connect(&url, "x", &[]).await.unwrap_err();
    assert!(
        matches!(err, TransportError::TlsFile { role: "CA", .. }),
        "{err}"
    );
}
