//! `vrbridge record`: UDP datagrams received on a socket, written as a
//! pcapng (or, for a `.jsonl` file, JSON lines). The file is flushed at
//! least every 100 ms, so a killed recorder leaves a readable file.

use crate::replay::parse_udp_url;
use anyhow::Context;
use recordings::{FlushPolicy, JsonLinesWriter, PcapngWriter, Record, Transport};
use std::net::UdpSocket;
use std::process::ExitCode;
use std::time::{Duration, Instant};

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
    // Wake at least every 50 ms so the 100 ms flush bound holds when idle.
    socket.set_read_timeout(Some(Duration::from_millis(50)))?;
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
    while deadline.is_none_or(|d| Instant::now() < d) {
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
