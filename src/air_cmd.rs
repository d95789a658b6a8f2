//! `vrbridge air`: the radio between an RSU and an OBU as a user-space
//! impairment stage between real devices (or emulated hosts on loopback):
//! datagrams taken on one address are passed on to another with the
//! channel's delay, jitter, loss, duplication and reordering.

use air::{parse_duration, parse_probability, AirCounters, AirLink, AirProfile, ProfileName};
use anyhow::Context;
use serde::Serialize;
use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};
use transport::AirRelay;

/// Arguments of `vrbridge air`.
#[derive(clap::Args)]
pub(crate) struct AirArgs {
    /// Take datagrams on udp://ADDR:PORT.
    #[arg(long)]
    listen: String,
    /// Pass them on to udp://HOST:PORT.
    #[arg(long)]
    to: String,
    /// Send from udp://ADDR:PORT [default: the listen address's IP, any port].
    #[arg(long)]
    from: Option<String>,
    /// A named channel to start from: clean, lossy or harsh [default: a
    /// perfect one]; the flags below override its values.
    #[arg(long)]
    profile: Option<ProfileName>,
    /// Every datagram's base delay (e.g. 20ms).
    #[arg(long, value_parser = parse_duration)]
    delay: Option<Duration>,
    /// Extra delay, uniform in 0..=JITTER, order kept (e.g. 10ms).
    #[arg(long, value_parser = parse_duration)]
    jitter: Option<Duration>,
    /// Mean fraction lost (e.g. 5%).
    #[arg(long, value_parser = parse_probability)]
    loss: Option<f64>,
    /// Mean length of a loss burst in datagrams (1 = single losses).
    #[arg(long)]
    burst: Option<f64>,
    /// Fraction delivered twice (e.g. 1%).
    #[arg(long, value_parser = parse_probability)]
    duplicate: Option<f64>,
    /// Fraction that skip the delay and overtake those in flight (e.g. 1%).
    #[arg(long, value_parser = parse_probability)]
    reorder: Option<f64>,
    /// Seed of the channel's randomness: one seed, one run.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Stop after this long (e.g. 60s) [default: until Ctrl-C].
    #[arg(long, value_parser = parse_duration)]
    duration: Option<Duration>,
    /// Write the counters as JSON to FILE at exit.
    #[arg(long)]
    stats_json: Option<PathBuf>,
}

impl AirArgs {
    fn profile(&self) -> anyhow::Result<AirProfile> {
        let mut p = self
            .profile
            .map(ProfileName::profile)
            .unwrap_or(AirProfile::PERFECT);
        p.delay = self.delay.unwrap_or(p.delay);
        p.jitter = self.jitter.unwrap_or(p.jitter);
        p.loss = self.loss.unwrap_or(p.loss);
        p.burst_frames = self.burst.unwrap_or(p.burst_frames);
        p.duplicate = self.duplicate.unwrap_or(p.duplicate);
        p.reorder = self.reorder.unwrap_or(p.reorder);
        p.validate().context("the air link's channel")?;
        Ok(p)
    }
}

/// What the run did (the `--stats-json` file).
#[derive(Debug, Serialize)]
struct AirStats {
    listen: String,
    to: String,
    profile: AirProfile,
    seed: u64,
    duration_s: f64,
    #[serde(flatten)]
    counters: AirCounters,
    /// Datagrams still in flight at exit (never sent).
    in_flight_at_exit: usize,
    /// Sends that failed (the peer's port closed, a full buffer).
    send_errors: u64,
}

fn udp_addr(flag: &str, text: &str) -> anyhow::Result<SocketAddr> {
    bridge::parse_udp_url(text).with_context(|| format!("--{flag}"))
}

/// Runs the subcommand.
pub(crate) fn run(args: AirArgs) -> anyhow::Result<ExitCode> {
    let profile = args.profile()?;
    let listen = udp_addr("listen", &args.listen)?;
    let to = udp_addr("to", &args.to)?;
    let from = match &args.from {
        Some(text) => udp_addr("from", text)?,
        None => SocketAddr::new(listen.ip(), 0),
    };
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("starting the async runtime")?;
    let mut link = AirLink::new(profile, args.seed)?;
    let started = Instant::now();
    let result = runtime.block_on(async {
        let relay = AirRelay::bind(listen, from, to).await?;
        let p = link.profile();
        tracing::info!(
            "air: udp://{listen} → udp://{to} (from {}), delay {:?} + jitter {:?}, loss {:.1} % in bursts of {}, duplicate {:.1} %, reorder {:.1} %",
            relay.sending_from().unwrap_or(from),
            p.delay,
            p.jitter,
            p.loss * 100.0,
            p.burst_frames,
            p.duplicate * 100.0,
            p.reorder * 100.0
        );
        let ctrl_c = async {
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        };
        Ok::<u64, anyhow::Error>(relay.run(&mut link, started, args.duration, ctrl_c).await)
    });
    let stats = AirStats {
        listen: args.listen.clone(),
        to: args.to.clone(),
        profile,
        seed: args.seed,
        duration_s: started.elapsed().as_secs_f64(),
        counters: link.counters(),
        in_flight_at_exit: link.in_flight(),
        send_errors: result.as_ref().map_or(0, |errors| *errors),
    };
    // The stats on every way out, a failed run's included.
    let c = stats.counters;
    tracing::info!(
        "air: {} received, {} lost, {} duplicated, {} reordered, {} delivered, {} send errors",
        c.received,
        c.lost,
        c.duplicated,
        c.reordered,
        c.delivered,
        stats.send_errors
    );
    if let Some(path) = &args.stats_json {
        let json = serde_json::to_string_pretty(&stats)?;
        std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))?;
    }
    result?;
    Ok(ExitCode::SUCCESS)
}
