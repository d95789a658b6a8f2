//! The SocketCAN output on a real interface: `vrbridge vehicle --can
//! socketcan:IFACE` while can-utils' `candump -L` listens on it. Needs a
//! `vcan0` or `can0`; tries to create `vcan0` (root, vcan module), and
//! otherwise prints "SKIPPED: …: no CAN interface".

use car::can::candump::parse_line;
use car::can::{checksum, VRBRIDGE_DBC};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn interface() -> Option<String> {
    let exists = |i: &str| Path::new("/sys/class/net").join(i).exists();
    if !exists("vcan0") {
        // Best effort: works as root where the vcan module is available.
        let _ = Command::new("ip")
            .args(["link", "add", "dev", "vcan0", "type", "vcan"])
            .stderr(Stdio::null())
            .status();
        let _ = Command::new("ip")
            .args(["link", "set", "up", "vcan0"])
            .stderr(Stdio::null())
            .status();
    }
    ["vcan0", "can0"]
        .into_iter()
        .find(|i| exists(i))
        .map(String::from)
}

#[test]
fn speed_commands_reach_a_socketcan_interface() {
    let Some(iface) = interface() else {
        test_support::skip(
            "speed_commands_reach_a_socketcan_interface",
            "no CAN interface (vcan0/can0 missing and vcan cannot be loaded here)",
        );
        return;
    };
    let Some(candump) = test_support::require_tool(
        "speed_commands_reach_a_socketcan_interface",
        "candump",
        "can-utils",
    ) else {
        return;
    };
    let mut dump = Command::new(candump)
        .args(["-L", &iface])
        .stdout(Stdio::piped())
        .spawn()
        .expect("candump runs");
    std::thread::sleep(Duration::from_millis(300));
    let status = Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .arg("vehicle")
        .arg("--config")
        .arg(Path::new(ROOT).join("vehicle/examples/mcity.toml"))
        .arg("--can")
        .arg(format!("socketcan:{iface}"))
        .args(["--duration", "1"])
        .status()
        .expect("vrbridge runs");
    std::thread::sleep(Duration::from_millis(200));
    let _ = dump.kill();
    let out = dump.wait_with_output().unwrap();
    assert!(status.success());
    let db = car::can::dbc::Database::parse(VRBRIDGE_DBC).unwrap();
    let frames: Vec<_> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter_map(parse_line)
        .map(|(_, _, f)| f)
        .filter(|f| db.message_by_id(f.id).is_some())
        .collect();
    assert!(
        frames.len() >= 80,
        "about 2 x 50 frames in 1 s: {}",
        frames.len()
    );
    assert!(frames.iter().all(|f| f.data[7] == checksum(f)));
}
