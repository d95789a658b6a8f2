//! The bundled corridor scenario: the paper's corridor as SUMO plain XML
//! (`sumo/scenarios/`), its network built with `netconvert` on first use
//! into a cache directory (the `.net.xml` is never committed), and its
//! control zones.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::process::Command;

use super::error::SumoError;
use super::process::{unique_suffix, DEBIAN_SUMO_HOME};
use super::zones::{ZoneApproach, ZoneConfig};

const NODES: &str = include_str!("../scenarios/corridor.nod.xml");
const EDGES: &str = include_str!("../scenarios/corridor.edg.xml");
const ROUTES: &str = include_str!("../scenarios/corridor.rou.xml");
const CONFIG: &str = include_str!("../scenarios/corridor.sumocfg");

/// The test route's id in the bundled scenario.
pub const BUNDLED_TEST_ROUTE: &str = "main";
/// The virtual CAVs' vType in the bundled scenario.
pub const BUNDLED_CAV_TYPE: &str = "cav";
/// The real car's vType in the bundled scenario.
pub const BUNDLED_EXTERNAL_TYPE: &str = "ego";

/// Writes the bundled corridor into `cache_dir/sumo-corridor/`, builds its
/// network with `netconvert` unless an up-to-date one is there, and returns
/// the `.sumocfg` path.
pub fn bundled_scenario(cache_dir: &Path) -> Result<PathBuf, SumoError> {
    let dir = cache_dir.join("sumo-corridor");
    let file_err = |path: &Path| {
        let path = path.to_path_buf();
        move |source| SumoError::File { path, source }
    };
    std::fs::create_dir_all(&dir).map_err(file_err(&dir))?;
    let mut hasher = DefaultHasher::new();
    (NODES, EDGES, ROUTES, CONFIG).hash(&mut hasher);
    let stamp = format!("{:016x}\n", hasher.finish());
    let stamp_path = dir.join("inputs.stamp");
    let net_path = dir.join("corridor.net.xml");
    let cfg_path = dir.join("corridor.sumocfg");
    let fresh = || {
        net_path.is_file()
            && cfg_path.is_file()
            && std::fs::read_to_string(&stamp_path).ok().as_deref() == Some(stamp.as_str())
    };
    if fresh() {
        return Ok(cfg_path);
    }
    // One build at a time in this process: callers that waited find the
    // network fresh and reuse it instead of building (and replacing) it again.
    static BUILDING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = BUILDING
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if fresh() {
        return Ok(cfg_path);
    }
    for (name, text) in [
        ("corridor.nod.xml", NODES),
        ("corridor.edg.xml", EDGES),
        ("corridor.rou.xml", ROUTES),
        ("corridor.sumocfg", CONFIG),
    ] {
        write_atomically(&dir.join(name), text.as_bytes())?;
    }
    // Build under a private name and rename, so parallel callers never see
    // a half-written network.
    let tmp_net = dir.join(format!("corridor.net.xml.{}.tmp", private_suffix()));
    let mut cmd = Command::new("netconvert");
    cmd.current_dir(&dir)
        .args([
            "--node-files",
            "corridor.nod.xml",
            "--edge-files",
            "corridor.edg.xml",
            // Keep the corridor's own metres: the nodes file's location
            // element carries the projection, and normalising the offset
            // would shift every coordinate away from it.
            "--offset.disable-normalization",
            "true",
            "--no-turnarounds",
            "true",
            "-o",
        ])
        .arg(&tmp_net);
    if std::env::var_os("SUMO_HOME").is_none() && Path::new(DEBIAN_SUMO_HOME).is_dir() {
        cmd.env("SUMO_HOME", DEBIAN_SUMO_HOME);
    }
    let out = cmd.output().map_err(|source| SumoError::Spawn {
        program: "netconvert".into(),
        source,
    })?;
    if !out.status.success() {
        let _ = std::fs::remove_file(&tmp_net);
        return Err(SumoError::Netconvert {
            status: out.status.to_string(),
            stderr: String::from_utf8_lossy(&out.stderr).trim().to_string(),
        });
    }
    std::fs::rename(&tmp_net, &net_path).map_err(file_err(&net_path))?;
    write_atomically(&stamp_path, stamp.as_bytes())?;
    Ok(cfg_path)
}

/// Distinct per process and per call, so concurrent builders (test threads,
/// parallel test binaries) never share a temporary file.
fn private_suffix() -> String {
    format!("{}-{}", std::process::id(), unique_suffix())
}

fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SumoError> {
    let tmp = path.with_extension(format!("{}.tmp", private_suffix()));
    let err = |source| SumoError::File {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// The bundled corridor's control zones (paper: 100 m control zones ending
/// at each merging zone), on the routes of `corridor.rou.xml`. Distances are
/// along each route's polyline: the highway joins the test route's 250 m
/// point after 400 m of its own, the circulating stream the 1250 m point
/// after 200 m.
pub fn bundled_zones() -> Vec<ZoneConfig> {
    let approach = |route: &str, mz: f64, group: &str| ZoneApproach {
        route: route.into(),
        merging_zone_start_m: mz,
        lane_group: group.into(),
    };
    vec![
        ZoneConfig {
            zone_id: 1,
            control_zone_length_m: 100.0,
            merging_zone_length_m: 30.0,
            speed_limit_mps: MPH_40_MPS,
            approaches: vec![
                approach("main", 250.0, "ramp"),
                approach("highway", 400.0, "highway"),
            ],
        },
        ZoneConfig {
            zone_id: 2,
            control_zone_length_m: 100.0,
            merging_zone_length_m: 125.0,
            speed_limit_mps: MPH_40_MPS,
            // Same lane from the merge on: rear-end spacing only.
            approaches: vec![
                approach("main", 800.0, "shared"),
                approach("highway", 950.0, "shared"),
            ],
        },
        ZoneConfig {
            zone_id: 3,
            control_zone_length_m: 100.0,
            merging_zone_length_m: 20.0,
            speed_limit_mps: MPH_25_MPS,
            approaches: vec![
                approach("main", 1250.0, "approach"),
                approach("circulating", 200.0, "circulating"),
            ],
        },
    ]
}

/// 40 mph in m/s.
const MPH_40_MPS: f64 = 17.8816;
/// 25 mph in m/s.
const MPH_25_MPS: f64 = 11.176;
