//! `vrbridge record`: UDP datagrams received on a socket, written as a
//! pcapng (or, for a `.jsonl` file, JSON lines). No datagram waits in the
//! buffer longer than 50 ms, and the loop wakes for the flush when it is
//! due, so a recorder killed with SIGKILL leaves a readable file holding
//! every datagram received up to 100 ms before the kill.

use crate::replay::parse_udp_url;
use anyhow::Context;
use recordings::{FlushPolicy, JsonLinesWriter, PcapngWriter, Record, Transport};
use std::net::UdpSocket;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Longest sleep in the receive loop, µs: bounds how late `--duration` ends.
const IDLE_WAKE_US: i64 = 50_000;

/// Arguments of `vrbridge record`.
#[derive(clap::Args)]
pub struct RecordArgs {
    /// Where to listen: udp://ADDR:PORT.
    #[arg(long)]
    listen: String,
    /// The recording to write: FILE.pcapng, or FILE.jsonl for JSON lines.
    #[arg(long)]
    out: String,
    /// Stop after this many seconds (default: until killed).
    #[arg(long)]
    duration: Option<f64>,
}

/// Either writer, chosen by the file's extension.
enum Writer {
    Pcapng(PcapngWriter<std::fs::File>),
    Json(JsonLinesWriter<std::fs::File>),
}

impl Writer {
    fn write(&mut self, record: &Record, now_us: i64) -> std::io::Result<()> {
        match self {
            Writer::Pcapng(w) => w.write(record, now_us),
            Writer::Json(w) => w.write(record, now_us),
        }
    }

    fn tick(&mut self, now_us: i64) -> std::io::Result<()> {
        match self {
            Writer::Pcapng(w) => w.tick(now_us),
            Writer::Json(w) => w.tick(now_us),
        }
    }

    fn flush_due_us(&self) -> Option<i64> {
        match self {
            Writer::Pcapng(w) => w.flush_due_us(),
            Writer::Json(w) => w.flush_due_us(),
        }
    }

    fn finish(self) -> std::io::Result<()> {
        match self {
            Writer::Pcapng(w) => w.finish().map(drop),
            Writer::Json(w) => w.finish().map(drop),
        }
    }
}

/// Runs the subcommand.
pub fn run(args: RecordArgs) -> anyhow::Result<ExitCode> {
    let listen = parse_udp_url(&args.listen)?;
    let socket = UdpSocket::bind(listen).with_context(|| format!("binding {listen}"))?;
    let local = socket.local_addr()?;
    let file =
        std::fs::File::create(&args.out).with_context(|| format!("creating {}", args.out))?;
    let mut writer = if args.out.ends_with(".jsonl") || args.out.ends_with(".json") {
        Writer::Json(JsonLinesWriter::new(file, FlushPolicy::HUNDRED_MS))
    } else {
        Writer::Pcapng(PcapngWriter::new(file, FlushPolicy::HUNDRED_MS)?)
    };
    let deadline = args
        .duration
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    eprintln!("recording udp://{local} to {}", args.out);
    let mut buffer = vec![0u8; 65_536];
    let mut count = 0usize;
    let mut timeout = Duration::ZERO;
    while deadline.is_none_or(|d| Instant::now() < d) {
        // Wake when the buffered records' flush is due, not on a fixed
        // period: a fixed wake-up adds up to its period to their wait.
        let wanted = match writer.flush_due_us() {
            Some(due) => {
                let left_us = due.saturating_sub(crate::wall_clock::unix_us());
                // Whole milliseconds, so the timeout changes (a system call) rarely.
                Duration::from_millis((left_us / 1000).clamp(1, IDLE_WAKE_US / 1000) as u64)
            }
            None => Duration::from_micros(IDLE_WAKE_US as u64),
        };
        if wanted != timeout {
            socket.set_read_timeout(Some(wanted))?;
            timeout = wanted;
        }
        match socket.recv_from(&mut buffer) {
            Ok((len, peer)) => {
                let now = crate::wall_clock::unix_us();
                let record = Record::rx(now, Transport::Udp, local, peer, buffer[..len].to_vec());
                writer.write(&record, now)?;
                count += 1;
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                writer.tick(crate::wall_clock::unix_us())?;
            }
            Err(e) => return Err(e).context("receiving"),
        }
    }
    writer.finish()?;
    eprintln!("recorded {count} datagram(s) to {}", args.out);
    Ok(ExitCode::SUCCESS)
}
