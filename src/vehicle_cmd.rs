//! `vrbridge vehicle`: the in-car head unit. Reads a config TOML (route,
//! zones, tuning), lets flags override its I/O, runs until `--duration`
//! passes and optionally writes the run's counters as JSON.

use anyhow::Context as _;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;
use vehicle::config::Config;
use vehicle::shell::endpoints::{parse_bsm_in, parse_bsm_out, parse_can, parse_gps};
use vehicle::shell::{run_blocking, Framing, RunOptions};

/// Arguments of `vrbridge vehicle`.
#[derive(clap::Args)]
pub struct VehicleArgs {
    /// Config TOML: the route with its zones and the tuning
    /// (see vehicle/examples/mcity.toml).
    #[arg(long)]
    config: PathBuf,
    /// Virtual vehicles' BSMs: udp://ADDR:PORT (from the OBU), mqtt://HOST[:PORT],
    /// mqtts://HOST[:PORT][?ca=FILE] or embedded.
    #[arg(long)]
    bsm_in: Option<String>,
    /// The car's own BSM: udp://HOST:PORT (to the OBU) or mqtt(s)://HOST[:PORT] / embedded.
    #[arg(long)]
    bsm_out: Option<String>,
    /// UDP output framing: raw (bare UPER MessageFrame) or ifm (RSU Immediate Forward text).
    #[arg(long)]
    framing: Option<String>,
    /// GPS: serial:/dev/ttyUSB0[@4800], gpsd://HOST:PORT or nmea-file:PATH.
    #[arg(long)]
    gps: Option<String>,
    /// CAN output: socketcan:IFACE or candump:PATH.
    #[arg(long)]
    can: Option<String>,
    /// Stop after this many seconds (default: run until killed).
    #[arg(long)]
    duration: Option<f64>,
    /// Write the run's counters and latencies as JSON to this file.
    #[arg(long)]
    stats_json: Option<PathBuf>,
}

/// Runs the subcommand.
pub fn run(args: VehicleArgs) -> anyhow::Result<ExitCode> {
    let text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    let config = Config::parse(&text).with_context(|| format!("in {}", args.config.display()))?;
    let io = &config.io;
    let pick = |flag: &Option<String>, file: &Option<String>| flag.clone().or_else(|| file.clone());
    let bsm_in = pick(&args.bsm_in, &io.bsm_in)
        .map(|s| parse_bsm_in(&s))
        .transpose()?;
    let bsm_out = pick(&args.bsm_out, &io.bsm_out)
        .map(|s| parse_bsm_out(&s))
        .transpose()?;
    let gps = pick(&args.gps, &io.gps)
        .map(|s| parse_gps(&s))
        .transpose()?;
    let can = pick(&args.can, &io.can)
        .map(|s| parse_can(&s))
        .transpose()?;
    let framing = args
        .framing
        .clone()
        .unwrap_or_else(|| io.framing.clone())
        .parse::<Framing>()
        .map_err(|e| anyhow::anyhow!("--framing: {e}"))?;
    let duration = match args.duration {
        Some(s) if s.is_finite() && s >= 0.0 => Some(Duration::from_secs_f64(s)),
        Some(s) => anyhow::bail!("--duration must be a non-negative number of seconds, not {s}"),
        None => None,
    };
    if gps.is_none() {
        eprintln!("warning: no --gps: the watchdog keeps the command in safe mode");
    }
    let stats = run_blocking(RunOptions {
        config,
        bsm_in,
        bsm_out,
        framing,
        gps,
        can,
        duration,
    })
    .context("running the head unit")?;
    eprintln!(
        "vehicle: {} cycles, {} CAN frames, {} GPS fixes, {} BSM frames ({} dropped), {} own BSMs; cycle p99 {} µs",
        stats.cycles,
        stats.can_frames,
        stats.gps_fixes,
        stats.bsm_frames,
        stats.bsm_dropped + stats.bsm_undecodable,
        stats.own_bsm_sent,
        stats.cycle_us.p99
    );
    if let Some(path) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json + "\n").with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}
