//! `vrbridge record`: UDP datagrams received on one or more sockets and
//! MQTT messages of topic filters on a broker, all into one pcapng (or, for
//! a `.jsonl` file, JSON lines), each with its source, time and (MQTT) topic.
//! Each source has a thread of its own that stamps the time on receipt; one
//! writer takes them in. No datagram waits in the buffer longer than 50 ms,
//! and the loop wakes for the flush when it is due, so a recorder killed
//! with SIGKILL leaves a readable file holding every datagram received up to
//! 100 ms before the kill.

use crate::replay::{mqtt_broker, parse_udp_url, stop_flag};
use anyhow::{bail, Context};
use recordings::{FlushPolicy, Record, RecordingWriter, Transport};
use std::net::{SocketAddr, ToSocketAddrs};
use std::path::Path;
use std::process::ExitCode;
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};
use transport::{MqttLink, UdpRx};

/// Longest sleep in the receive loop, µs: bounds how late `--duration` ends.
const IDLE_WAKE_US: i64 = 50_000;

/// Arguments of `vrbridge record`.
#[derive(clap::Args)]
pub(crate) struct RecordArgs {
    /// Where to listen: udp://ADDR:PORT; several comma-separated, or the
    /// flag given again.
    #[arg(long, value_delimiter = ',')]
    listen: Vec<String>,
    /// An MQTT broker to record from: mqtt://[USER[:PASS]@]HOST[:PORT],
    /// mqtts://HOST[:PORT][?ca=FILE], or `embedded` (a broker of its own on
    /// 127.0.0.1:--broker-port). May be given with --listen.
    #[arg(long)]
    mqtt: Option<String>,
    /// MQTT topic filters to subscribe to (`+`, `#` wildcards); several
    /// comma-separated, or the flag given again.
    #[arg(long, value_delimiter = ',', default_value = "#", requires = "mqtt")]
    topic: Vec<String>,
    /// `--mqtt embedded`: the port of the broker on 127.0.0.1 (0: a free one,
    /// said in the log).
    #[arg(long, default_value_t = 1883)]
    broker_port: u16,
    /// The recording to write: FILE.pcapng, or FILE.jsonl for JSON lines.
    #[arg(long)]
    out: String,
    /// Stop after this many seconds (default: until killed).
    #[arg(long)]
    duration: Option<f64>,
}

/// What a source thread hands the writer.
enum Event {
    /// A datagram or message from source number `.0`.
    Received(usize, Record),
    /// Source `.0` cannot go on.
    Failed(usize, String),
}

/// Receives on `rx` until the writer is gone.
async fn receive_udp(index: usize, mut rx: UdpRx, events: mpsc::Sender<Event>) {
    let local = match rx.local_addr() {
        Ok(a) => a,
        Err(e) => {
            let _ = events.send(Event::Failed(index, e.to_string()));
            return;
        }
    };
    loop {
        let event = match rx.recv_datagram().await {
            Ok((peer, datagram)) => {
                let now = transport::wall_clock::unix_us();
                Event::Received(
                    index,
                    Record::rx(now, Transport::Udp, local, peer, datagram),
                )
            }
            // Errors a datagram socket reports for an earlier send, or a
            // signal: not the end of the source.
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::Interrupted
                        | std::io::ErrorKind::ConnectionRefused
                        | std::io::ErrorKind::ConnectionReset
                ) =>
            {
                continue
            }
            Err(e) => Event::Failed(index, format!("receiving: {e}")),
        };
        let failed = matches!(event, Event::Failed(..));
        if events.send(event).is_err() || failed {
            return;
        }
    }
}

/// One source of the recording, for the summary.
struct Source {
    shown: String,
    count: usize,
}

/// Runs the subcommand.
pub(crate) fn run(args: RecordArgs) -> anyhow::Result<ExitCode> {
    if args.listen.is_empty() && args.mqtt.is_none() {
        bail!("nothing to record: give --listen udp://ADDR:PORT and/or --mqtt URL");
    }
    let (events, inbox) = mpsc::channel::<Event>();
    let mut sources = Vec::new();
    // Every socket is bound and the broker connected before the file is
    // made: a bad address or an unreachable broker is said at once.
    // The receivers' runtime (the UDP sockets' and the MQTT link's tasks),
    // kept until the end.
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(1)
        .enable_all()
        .build()
        .context("starting the receivers' runtime")?;
    let mut sockets = Vec::new();
    for text in &args.listen {
        let listen = parse_udp_url(text)?;
        // Every datagram is kept whole, whatever it holds: any sender, the
        // largest UDP payload.
        let rx = runtime
            .block_on(UdpRx::bind_recorder(listen))
            .with_context(|| format!("binding {listen}"))?;
        sources.push(Source {
            shown: format!("udp://{}", rx.local_addr()?),
            count: 0,
        });
        sockets.push(rx);
    }
    // Kept until the end: the broker and the link's tasks live as long.
    let mut mqtt = None;
    if let Some(text) = &args.mqtt {
        let (url, broker) = mqtt_broker(text, args.broker_port)?;
        let client_id = format!("vrbridge-record-{}", std::process::id());
        let mut link = runtime
            .block_on(MqttLink::connect(&url, &client_id, &args.topic))
            .with_context(|| format!("connecting to {url}"))?;
        // The broker's address stands for the sender, as the bridge records it.
        let broker_addr = (url.host.as_str(), url.port)
            .to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .unwrap_or_else(|| SocketAddr::from(([0, 0, 0, 0], 0)));
        let local = SocketAddr::from(([0, 0, 0, 0], 0));
        let index = sources.len();
        sources.push(Source {
            shown: format!("{url} {}", args.topic.join(",")),
            count: 0,
        });
        let events = events.clone();
        let counters = Arc::new(Mutex::new(link.counters()));
        let seen = counters.clone();
        runtime.spawn(async move {
            // The link's counters are copied out now and then, for the summary.
            let mut tick = tokio::time::interval(Duration::from_millis(100));
            loop {
                let (topic, payload) = tokio::select! {
                    message = link.recv() => match message {
                        Some(message) => message,
                        None => return,
                    },
                    _ = tick.tick() => {
                        if let Ok(mut c) = seen.lock() {
                            *c = link.counters();
                        }
                        continue;
                    }
                };
                let now = transport::wall_clock::unix_us();
                let record =
                    Record::rx(now, Transport::Mqtt, local, broker_addr, payload).with_topic(topic);
                if events.send(Event::Received(index, record)).is_err() {
                    return;
                }
            }
        });
        mqtt = Some((broker, counters));
    }
    for (index, rx) in sockets.into_iter().enumerate() {
        runtime.spawn(receive_udp(index, rx, events.clone()));
    }
    drop(events);

    let file =
        std::fs::File::create(&args.out).with_context(|| format!("creating {}", args.out))?;
    let mut writer =
        RecordingWriter::for_path(Path::new(&args.out), file, FlushPolicy::HUNDRED_MS)?;
    let deadline = args
        .duration
        .map(|s| Instant::now() + Duration::from_secs_f64(s.max(0.0)));
    let shown: Vec<&str> = sources.iter().map(|s| s.shown.as_str()).collect();
    eprintln!("recording {} to {}", shown.join(" and "), args.out);
    let mut count = 0usize;
    let mut failure = None;
    let stop = stop_flag();
    while deadline.is_none_or(|d| Instant::now() < d)
        && !stop.load(std::sync::atomic::Ordering::Acquire)
    {
        // Wake when the buffered records' flush is due, not on a fixed
        // period: a fixed wake-up adds up to its period to their wait.
        let wait = match writer.flush_due_us() {
            Some(due) => {
                let left_us = due.saturating_sub(transport::wall_clock::unix_us());
                Duration::from_micros(left_us.clamp(1000, IDLE_WAKE_US) as u64)
            }
            None => Duration::from_micros(IDLE_WAKE_US as u64),
        };
        match inbox.recv_timeout(wait) {
            Ok(Event::Received(index, record)) => {
                writer.write(&record, transport::wall_clock::unix_us())?;
                sources[index].count += 1;
                count += 1;
            }
            Ok(Event::Failed(index, reason)) => {
                failure = Some(format!("{}: {reason}", sources[index].shown));
                break;
            }
            Err(mpsc::RecvTimeoutError::Timeout) => writer.tick(transport::wall_clock::unix_us())?,
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                failure = Some("every source has ended".into());
                break;
            }
        }
    }
    writer.finish()?;
    // Long enough for the counters' next copy.
    let link_said = mqtt.as_ref().map(|(_, counters)| {
        std::thread::sleep(Duration::from_millis(150));
        let c = counters.lock().map(|c| *c).unwrap_or_default();
        format!(
            "; MQTT: {} dropped (queue full), {} reconnect(s)",
            c.dropped_incoming, c.disconnects
        )
    });
    // The link's tasks end before the broker they talk to.
    drop(runtime);
    drop(mqtt);
    let per_source: Vec<String> = sources
        .iter()
        .map(|s| format!("{} from {}", s.count, s.shown))
        .collect();
    eprintln!(
        "recorded {count} datagram(s) to {} ({}){}",
        args.out,
        per_source.join(", "),
        link_said.unwrap_or_default()
    );
    if let Some(reason) = failure {
        bail!("recording stopped: {reason}");
    }
    Ok(ExitCode::SUCCESS)
}
