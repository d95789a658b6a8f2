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
use tokio::net::UdpSocket;
use transport::LogLimiter;

/// Arguments of `vrbridge air`.
#[derive(clap::Args)]
pub struct AirArgs {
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

/// The largest UDP payload.
const MAX_DATAGRAM: usize = 65_507;

fn udp_addr(flag: &str, text: &str) -> anyhow::Result<SocketAddr> {
    bridge::parse_udp_url(text).with_context(|| format!("--{flag}"))
}

/// Runs the subcommand.
pub fn run(args: AirArgs) -> anyhow::Result<ExitCode> {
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
    let result = runtime.block_on(relay(&mut link, listen, from, to, args.duration, started));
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

/// The relay loop; returns the count of failed sends.
async fn relay(
    link: &mut AirLink,
    listen: SocketAddr,
    from: SocketAddr,
    to: SocketAddr,
    duration: Option<Duration>,
    started: Instant,
) -> anyhow::Result<u64> {
    let rx = UdpSocket::bind(listen)
        .await
        .with_context(|| format!("--listen: cannot bind udp://{listen}"))?;
    let tx = UdpSocket::bind(from)
        .await
        .with_context(|| format!("--from: cannot bind udp://{from}"))?;
    let p = link.profile();
    tracing::info!(
        "air: udp://{listen} → udp://{to} (from {}), delay {:?} + jitter {:?}, loss {:.1} % in bursts of {}, duplicate {:.1} %, reorder {:.1} %",
        tx.local_addr().map_or(from, |a| a),
        p.delay,
        p.jitter,
        p.loss * 100.0,
        p.burst_frames,
        p.duplicate * 100.0,
        p.reorder * 100.0
    );
    let deadline = duration.map(|d| tokio::time::Instant::from_std(started + d));
    let mut send_errors = 0u64;
    let mut send_log = LogLimiter::default();
    let mut recv_log = LogLimiter::default();
    let mut buf = vec![0u8; MAX_DATAGRAM + 1];
    let ctrl_c = tokio::signal::ctrl_c();
    tokio::pin!(ctrl_c);
    loop {
        let now = started.elapsed();
        while let Some(bytes) = link.poll(now) {
            if let Err(err) = tx.send_to(&bytes, to).await {
                send_errors += 1;
                if let Some(held) = send_log.allow(Instant::now()) {
                    tracing::warn!("air: sending to udp://{to}: {err} ({held} more not logged)");
                }
            }
        }
        let wake = link
            .next_due()
            .map(|due| tokio::time::Instant::from_std(started + due));
        let wake = match (wake, deadline) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let sleep = async {
            match wake {
                Some(at) => tokio::time::sleep_until(at).await,
                None => std::future::pending().await,
            }
        };
        tokio::select! {
            received = rx.recv_from(&mut buf) => match received {
                Ok((len, _)) => link.on_datagram(started.elapsed(), buf[..len].to_vec()),
                Err(err) => {
                    if let Some(held) = recv_log.allow(Instant::now()) {
                        tracing::warn!("air: receiving on udp://{listen}: {err} ({held} more not logged)");
                    }
                }
            },
            () = sleep => {}
            _ = &mut ctrl_c => return Ok(send_errors),
        }
        if deadline.is_some_and(|d| tokio::time::Instant::now() >= d) {
            return Ok(send_errors);
        }
    }
}
