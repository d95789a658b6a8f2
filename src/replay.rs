//! `vrbridge replay`: a recording played back to UDP at its original timing
//! (scaled by `--speed`), each J2735 frame as one datagram, bare or as an
//! RSU 4.1 Immediate Forward message. The schedule is computed from the
//! start (recordings::pacing), so late sends never accumulate into drift.
//! The recording is read one record at a time; a damaged record is
//! reported, counted, and the replay goes on.

use anyhow::{bail, Context};
use recordings::ifm::{immediate_forward, IfmSettings};
use recordings::pacing::{Pacer, Window};
use recordings::{frames_of, read_from, sniff, Format, ReadError, Record};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// How each frame goes on the wire.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Framing {
    /// The bare UPER MessageFrame.
    Raw,
    /// RSU 4.1 Immediate Forward text (`Version=0.7 ... Payload=<HEX>`).
    Ifm,
}

/// Arguments of `vrbridge replay`.
#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The recording: pcap, pcapng, JSON lines, ODE JSON, hex lines, ODE
    /// bsmTx/rxMsg log, raw binary frames (told by content, not name).
    file: String,
    /// Where to send: udp://HOST:PORT.
    #[arg(long)]
    to: String,
    /// Datagram framing.
    #[arg(long, value_enum, default_value = "raw")]
    framing: Framing,
    /// Playback speed: 2 plays twice as fast, 0.5 half as fast.
    #[arg(long, default_value_t = 1.0)]
    speed: f64,
    /// Play again from the start when the end is reached, until stopped.
    #[arg(long = "loop")]
    repeat: bool,
    /// Play from T: seconds after the recording's first record, or, when
    /// T >= 1e9, a Unix time in seconds.
    #[arg(long, value_name = "T")]
    start: Option<f64>,
    /// Play up to T (inclusive), in the same two forms as --start.
    #[arg(long, value_name = "T")]
    end: Option<f64>,
    /// Only frames of this BSM temporary id (8 hex digits).
    #[arg(long)]
    id: Option<String>,
}

/// One frame to send and when it was recorded.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Item {
    time_unix_us: Option<i64>,
    frame: Vec<u8>,
}

/// Why frames of the recording are not sent.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
struct Skips {
    outside_window: usize,
    other_id: usize,
    undecodable: usize,
}

impl Skips {
    fn total(&self) -> usize {
        self.outside_window + self.other_id + self.undecodable
    }
}

/// Window bounds at or above this are Unix times, below it offsets: no
/// recording is 31 years long, and no Unix time of a recording is this small.
const UNIX_TIME_MIN_S: f64 = 1e9;

/// Picks the frames to play, record by record, in file order: inside the
/// window (seconds after the first timed record, or Unix seconds), of the
/// wanted id.
struct Selector {
    window: Window,
    id: Option<[u8; 4]>,
    first_us: Option<i64>,
    skips: Skips,
}

impl Selector {
    fn new(window: Window, id: Option<[u8; 4]>) -> Selector {
        Selector {
            window,
            id,
            first_us: None,
            skips: Skips::default(),
        }
    }

    /// The frames of one record to play.
    fn frames(&mut self, record: &Record) -> Vec<Item> {
        if self.first_us.is_none() {
            self.first_us = record.time_unix_us;
        }
        let first = self.first_us;
        let relative = |t: Option<f64>| -> Option<f64> {
            t.map(|t| match first {
                Some(f) if t >= UNIX_TIME_MIN_S => t - f as f64 / 1e6,
                _ => t,
            })
        };
        let window = Window {
            start_s: relative(self.window.start_s),
            end_s: relative(self.window.end_s),
        };
        let offset_s = record
            .time_unix_us
            .zip(first)
            .map(|(t, f)| (t - f) as f64 / 1e6);
        // Frames of other types (TIM, MAP, ...) are played too; they carry no BSM id.
        let mut items = Vec::new();
        let mut last_other = None;
        for found in frames_of(record) {
            let (range, bsm_id) = match found {
                Ok(found) => (found.frame_range, Some(found.frame.value.core_data.id)),
                Err(e) => match crate::decode::other_frame(&record.payload, &e) {
                    Some(other) if last_other == Some(other.range.start) => continue,
                    Some(other) => {
                        last_other = Some(other.range.start);
                        (other.range, None)
                    }
                    None => {
                        self.skips.undecodable += 1;
                        continue;
                    }
                },
            };
            if !window.contains(offset_s) {
                self.skips.outside_window += 1;
            } else if self.id.is_some_and(|id| bsm_id != Some(id)) {
                self.skips.other_id += 1;
            } else {
                items.push(Item {
                    time_unix_us: record.time_unix_us,
                    frame: record.payload[range].to_vec(),
                });
            }
        }
        items
    }
}

/// The frames of `records` to play, in order, and why the others are not.
#[cfg(test)]
fn select(records: &[Record], window: Window, id: Option<[u8; 4]>) -> (Vec<Item>, Skips) {
    let mut selector = Selector::new(window, id);
    let items = records.iter().flat_map(|r| selector.frames(r)).collect();
    (items, selector.skips)
}

/// How many damaged records are reported one by one; the rest are counted.
const REPORTED_ERRORS: usize = 10;

/// The recording's damage seen so far: reported (the first few), counted.
#[derive(Default)]
struct Damage {
    count: usize,
}

impl Damage {
    fn report(&mut self, file: &str, error: &ReadError) {
        self.count += 1;
        if self.count <= REPORTED_ERRORS {
            let then = if error.is_fatal() {
                "replaying the records before it"
            } else {
                "going on"
            };
            eprintln!("warning: {file}: {error}; {then}");
        } else if self.count == REPORTED_ERRORS + 1 {
            eprintln!("warning: {file}: more damaged records, only counted from here");
        }
    }
}

/// Opens the recording and tells its format by its content.
fn open(file: &str) -> anyhow::Result<(Format, Box<dyn std::io::BufRead>)> {
    let handle = std::fs::File::open(file).with_context(|| format!("reading {file}"))?;
    let (format, input) = sniff(Some(file), handle).with_context(|| format!("reading {file}"))?;
    let Some(format) = format else {
        bail!("{file}: empty, not a recording");
    };
    Ok((format, Box::new(input)))
}

fn parse_id(text: &str) -> anyhow::Result<[u8; 4]> {
    let bytes = hex::decode(text.trim_start_matches("0x")).context("--id is not hex")?;
    bytes
        .try_into()
        .map_err(|_| anyhow::anyhow!("--id needs 4 bytes (8 hex digits), got {text:?}"))
}

/// The address of `udp://HOST:PORT`.
pub fn parse_udp_url(url: &str) -> anyhow::Result<SocketAddr> {
    let Some(host_port) = url.strip_prefix("udp://") else {
        bail!("{url:?}: expected udp://HOST:PORT");
    };
    host_port
        .to_socket_addrs()
        .with_context(|| format!("resolving {host_port}"))?
        .next()
        .with_context(|| format!("{host_port} resolves to no address"))
}

fn datagram(framing: Framing, settings: &IfmSettings, frame: &[u8]) -> Vec<u8> {
    match framing {
        Framing::Raw => frame.to_vec(),
        Framing::Ifm => immediate_forward(settings, frame).into_bytes(),
    }
}

/// Runs the subcommand.
pub fn run(args: ReplayArgs) -> anyhow::Result<ExitCode> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        bail!("--speed must be a positive number, got {}", args.speed);
    }
    let id = args.id.as_deref().map(parse_id).transpose()?;
    let window = Window {
        start_s: args.start,
        end_s: args.end,
    };
    let to = parse_udp_url(&args.to)?;
    let (format, input) = open(&args.file)?;
    let bind: SocketAddr = if to.is_ipv4() {
        ([0, 0, 0, 0], 0).into()
    } else {
        (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
    };
    let socket = UdpSocket::bind(bind).context("binding the sending socket")?;
    // Not connected: on a connected socket an ICMP "port unreachable" from a
    // receiver not yet up fails the next send, losing every other frame.
    let settings = IfmSettings::default();

    // Lateness in microseconds, up to a minute.
    let mut lateness = hdrhistogram::Histogram::<u64>::new_with_bounds(1, 60_000_000, 3)
        .context("histogram bounds")?;
    let mut pacer = Pacer::new(args.speed);
    let mut sent = 0usize;
    let mut send_errors = 0usize;
    let mut damage = Damage::default();
    let mut first_pass_skips = Skips::default();
    let mut passes = 0u64;
    let start = Instant::now();
    let mut input = Some(input);
    loop {
        let this_pass = match input.take() {
            Some(i) => i,
            None => open(&args.file)?.1,
        };
        // One record at a time: the file is never in memory whole. The next
        // frame is made ready before waiting for its time.
        let mut selector = Selector::new(window, id);
        let mut frames_in_pass = 0usize;
        for item in read_from(format, this_pass) {
            let record = match item {
                Ok(record) => record,
                Err(e) => {
                    if passes == 0 {
                        damage.report(&args.file, &e);
                    }
                    continue;
                }
            };
            for item in selector.frames(&record) {
                frames_in_pass += 1;
                let bytes = datagram(args.framing, &settings, &item.frame);
                let due =
                    start + Duration::from_micros(pacer.due_us(item.time_unix_us).max(0) as u64);
                wait_until(due);
                match socket.send_to(&bytes, to) {
                    Ok(_) => sent += 1,
                    Err(e) => {
                        // A failed send (network down, buffer full) must not stop a replay.
                        send_errors += 1;
                        if send_errors == 1 {
                            eprintln!(
                                "warning: send to {to} failed: {e} (further failures only counted)"
                            );
                        }
                    }
                }
                let late = Instant::now().saturating_duration_since(due).as_micros() as u64;
                lateness.saturating_record(late.max(1));
            }
        }
        if passes == 0 {
            first_pass_skips = selector.skips;
        }
        if !args.repeat || frames_in_pass == 0 {
            break;
        }
        // A looping replay runs until stopped: show that it is alive.
        passes += 1;
        eprintln!(
            "pass {passes} done: {sent} frame(s) sent, timing error p99 {} us",
            lateness.value_at_quantile(0.99)
        );
        pacer.next_pass();
    }
    let skips = first_pass_skips;
    if damage.count > 0 {
        eprintln!("{}: {} damaged record(s)", args.file, damage.count);
    }
    eprintln!(
        "sent {sent} frame(s) to {to} in {:.3} s; skipped {} ({} outside the window, {} other id, \
         {} undecodable); {send_errors} send error(s); timing error p50 {} us, p99 {} us, max {} us",
        start.elapsed().as_secs_f64(),
        skips.total(),
        skips.outside_window,
        skips.other_id,
        skips.undecodable,
        lateness.value_at_quantile(0.5),
        lateness.value_at_quantile(0.99),
        lateness.max(),
    );
    Ok(if damage.count > 0 || send_errors > 0 {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

/// How long before a frame's due time the thread stops sleeping and spins:
/// a sleep may overshoot by the scheduler's slack, a spin does not.
const SPIN_BEFORE_DUE: Duration = Duration::from_micros(1500);

/// Waits until `due`: sleeps most of the way, spins the rest.
fn wait_until(due: Instant) {
    let now = Instant::now();
    if due > now + SPIN_BEFORE_DUE {
        std::thread::sleep(due - now - SPIN_BEFORE_DUE);
    }
    while Instant::now() < due {
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use recordings::Transport;

    fn record(t: i64, payload: Vec<u8>) -> Record {
        let a = "127.0.0.1:1".parse().unwrap();
        Record::tx(t, Transport::Udp, a, a, payload)
    }

    #[test]
    fn select_by_window_and_id() {
        let core_only = hex::decode(
            "00142500404080c100005ad2748035a4e900080000000000800000007e7d07d07f80000aaa008008",
        )
        .unwrap();
        let records = vec![
            record(0, core_only.clone()),
            record(1_000_000, core_only.clone()),
            record(2_000_000, vec![0xff]),
        ];
        let (items, skips) = select(
            &records,
            Window {
                start_s: Some(0.5),
                end_s: None,
            },
            None,
        );
        assert_eq!(items.len(), 1);
        assert_eq!(items[0].time_unix_us, Some(1_000_000));
        assert_eq!(skips.outside_window, 1);
        assert_eq!(skips.undecodable, 1);
        let (items, skips) = select(&records, Window::default(), Some([9, 9, 9, 9]));
        assert!(items.is_empty());
        assert_eq!(skips.other_id, 2);
        let records: Vec<Record> = [1_702_563_600_000_000, 1_702_563_601_000_000]
            .map(|t| record(t, core_only.clone()))
            .into();
        let absolute = Window {
            start_s: Some(1_702_563_600.5),
            end_s: None,
        };
        let (items, _) = select(&records, absolute, None);
        assert_eq!(items.len(), 1);
        assert_eq!(items[0].time_unix_us, Some(1_702_563_601_000_000));
    }

    #[test]
    fn urls() {
        assert_eq!(
            parse_udp_url("udp://127.0.0.1:1516").unwrap(),
            "127.0.0.1:1516".parse().unwrap()
        );
        assert!(parse_udp_url("tcp://127.0.0.1:1516").is_err());
    }
}
