//! Helpers shared by the `bridge_*` end-to-end tests: free ports, temp
//! files, running `vrbridge bridge`, reading its counters, decoding what it
//! sends.
#![allow(dead_code)]

use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A UDP port free on loopback right now.
pub fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A TCP port free on loopback right now.
pub fn free_tcp_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A fresh path in the temp dir, unique to this process and `name`.
pub fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("vrbridge-bridge-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Writes a config file and returns its path.
pub fn write_config(name: &str, text: &str) -> PathBuf {
    let path = temp_path(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// `vrbridge bridge ARGS`, logs to a file next to the stats.
pub fn spawn_bridge(args: &[&str], log_name: &str) -> Child {
    let log = std::fs::File::create(temp_path(log_name)).unwrap();
    Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .arg("bridge")
        .args(args)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("vrbridge runs")
}

/// Waits for `child` at most `limit`, killing it past that.
pub fn wait(mut child: Child, limit: Duration, log_name: &str) -> std::process::ExitStatus {
    let deadline = Instant::now() + limit;
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "bridge still running after {limit:?}; log:\n{}",
                log_of(log_name)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The bridge's log.
pub fn log_of(log_name: &str) -> String {
    std::fs::read_to_string(temp_path(log_name)).unwrap_or_default()
}

/// The counters the bridge wrote.
pub fn stats(path: &std::path::Path) -> serde_json::Value {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("stats {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

/// Every datagram arriving on `socket` until none came for `quiet`.
pub fn collect(socket: &UdpSocket, quiet: Duration, limit: Duration) -> Vec<(Instant, Vec<u8>)> {
    socket.set_read_timeout(Some(quiet)).unwrap();
    let deadline = Instant::now() + limit;
    let mut out = Vec::new();
    let mut buf = vec![0u8; 65_536];
    while Instant::now() < deadline {
        match socket.recv_from(&mut buf) {
            Ok((n, _)) => out.push((Instant::now(), buf[..n].to_vec())),
            Err(_) if !out.is_empty() => break,
            Err(_) => {}
        }
    }
    out
}

/// A receiver on a free loopback port with a large buffer.
pub fn receiver() -> (UdpSocket, SocketAddr) {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = socket.local_addr().unwrap();
    (socket, addr)
}

/// The IFM text's fields in order, and its payload.
pub fn parse_ifm(datagram: &[u8]) -> (Vec<(String, String)>, Vec<u8>) {
    let text = std::str::from_utf8(datagram).expect("IFM is ASCII");
    let fields: Vec<(String, String)> = text
        .lines()
        .map(|line| {
            let (k, v) = line.split_once('=').expect("Key=Value");
            (k.to_string(), v.to_string())
        })
        .collect();
    let payload = fields
        .iter()
        .find(|(k, _)| k == "Payload")
        .map(|(_, v)| hex::decode(v).expect("hex payload"))
        .expect("a Payload line");
    (fields, payload)
}

/// A scenario like the built-in one with a denser main route, so that
/// short runs have vehicles close behind one another.
pub fn dense_scenario(name: &str, main_flow_veh_per_h: f64) -> PathBuf {
    let text = sim_adapter_scenario().replacen(
        "flow_veh_per_h = 500.0",
        &format!("flow_veh_per_h = {main_flow_veh_per_h:.1}"),
        1,
    );
    let path = temp_path(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn sim_adapter_scenario() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/corridor/scenarios/mcity-corridor.toml"
    ))
    .expect("the built-in scenario file")
}

/// Where mosquitto is, or a test failure saying how to get it.
pub fn mosquitto_binary() -> PathBuf {
    for dir in std::env::var("PATH")
        .unwrap_or_default()
        .split(':')
        .chain(["/usr/sbin", "/usr/local/sbin"])
    {
        let candidate = PathBuf::from(dir).join("mosquitto");
        if candidate.is_file() {
            return candidate;
        }
    }
    panic!("mosquitto is not installed: run scripts/test.sh (it installs it) or `apt-get install mosquitto`");
}

/// A mosquitto broker on 127.0.0.1:`port`, killed on drop.
pub struct Mosquitto {
    child: Child,
    pub port: u16,
}

impl Mosquitto {
    /// Starts it and waits until it accepts connections.
    pub fn start(port: u16) -> Mosquitto {
        let conf = temp_path(&format!("mosquitto-{port}.conf"));
        std::fs::write(
            &conf,
            // Nagle off, as the bench runs it: timing figures measure the
            // broker, not the delayed ACK.
            format!(
                "listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\n\
                 set_tcp_nodelay true\n"
            ),
        )
        .unwrap();
        let child = Command::new(mosquitto_binary())
            .arg("-c")
            .arg(&conf)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("mosquitto starts");
        let deadline = Instant::now() + Duration::from_secs(5);
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                Instant::now() < deadline,
                "mosquitto did not listen on {port}"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        Mosquitto { child, port }
    }

    /// Kills it (the broker going away mid-run).
    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Mosquitto {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
