//! The thin tokio shell around [`BridgeCore`]: clocks, sockets, the MQTT
//! link, the recording, Ctrl-C, and the counters at exit.

use crate::config::{BridgeConfig, MqttConfig};
use crate::core::{BridgeCore, CoreConfig, StepOutput};
use crate::counters::{BridgeStats, MqttStats};
use crate::error::BridgeError;
use crate::pacer::Pacer;
use crate::recorder::Recorder;
use crate::setup;
use crate::sim_clock::SimClock;
use recordings::{Record, Transport};
use sim_adapter::Simulator;
use std::future::Future;
use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr};
use std::sync::{Arc, Mutex};
use std::time::Instant as StdInstant;
use tokio::sync::watch;
use tokio::time::{Duration, Instant};
use transport::{
    topics, EmbeddedBroker, Framing, Inbound, LatestQueue, LogLimiter, MqttLink, MqttUrl,
    RxCounters, UdpRx, UdpTx,
};

/// Received datagrams waiting for the next step at most; newest win.
const INBOUND_QUEUE: usize = 1024;
/// Simulated seconds between progress lines.
const PROGRESS_EVERY_S: f64 = 10.0;

/// One received datagram with the frames found in it.
struct RxItem {
    from: SocketAddr,
    local: SocketAddr,
    raw: Vec<u8>,
    frames: Vec<Vec<u8>>,
}

/// The UDP receiver running in its own task.
struct UdpInput {
    queue: Arc<LatestQueue<RxItem>>,
    counters: Arc<Mutex<RxCounters>>,
    task: tokio::task::JoinHandle<()>,
}

/// The MQTT side.
struct MqttSide {
    link: MqttLink,
    prefix: String,
    broker: SocketAddr,
    max_payload_bytes: usize,
    // Kept alive for the run.
    _embedded: Option<EmbeddedBroker>,
}

/// Where the virtual vehicles' BSMs go over UDP.
struct UdpOutput {
    v4: Option<UdpTx>,
    v6: Option<UdpTx>,
    obus: Vec<(SocketAddr, Framing)>,
}

impl UdpOutput {
    fn socket_for(&self, to: &SocketAddr) -> Option<&UdpTx> {
        if to.is_ipv4() {
            self.v4.as_ref()
        } else {
            self.v6.as_ref()
        }
    }
}

fn now_utc_ms() -> i64 {
    chrono::Utc::now().timestamp_millis()
}

async fn open_udp_output(config: &BridgeConfig) -> Result<UdpOutput, BridgeError> {
    let mut obus = Vec::new();
    for obu in &config.obu {
        let to = crate::config::parse_udp_url(&obu.to)?;
        let framing = obu
            .framing
            .parse::<Framing>()
            .map_err(|e| BridgeError::Config(e.to_string()))?;
        obus.push((to, framing));
    }
    let ifm = recordings::ifm::IfmSettings {
        message_type: "BSM".into(),
        psid: config.ifm.psid.clone(),
        priority: config.ifm.priority,
        tx_mode: config.ifm.tx_mode.clone(),
        tx_channel: config.ifm.tx_channel,
    };
    let bind = |local: SocketAddr| {
        let ifm = ifm.clone();
        async move {
            UdpTx::bind(local)
                .await
                .map(|tx| tx.with_ifm_settings(ifm))
                .map_err(BridgeError::io(format!("binding UDP sender {local}")))
        }
    };
    let v4 = if obus.iter().any(|(a, _)| a.is_ipv4()) {
        Some(bind(SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0))).await?)
    } else {
        None
    };
    let v6 = if obus.iter().any(|(a, _)| a.is_ipv6()) {
        Some(bind(SocketAddr::from((Ipv6Addr::UNSPECIFIED, 0))).await?)
    } else {
        None
    };
    for (to, framing) in &obus {
        tracing::info!(%to, %framing, "sending virtual vehicles' BSMs over UDP");
    }
    Ok(UdpOutput { v4, v6, obus })
}

async fn open_udp_input(config: &BridgeConfig) -> Result<Option<UdpInput>, BridgeError> {
    let Some(listen) = &config.listen else {
        return Ok(None);
    };
    let addr = crate::config::parse_udp_url(&listen.addr)?;
    let mut rx = UdpRx::bind(addr, listen.allow.clone(), listen.max_datagram_bytes)
        .await
        .map_err(BridgeError::io(format!("binding UDP listener {addr}")))?;
    let local = rx
        .local_addr()
        .map_err(BridgeError::io("reading the listener's address"))?;
    tracing::info!(%local, "listening for the car's BSMs over UDP");
    let queue = Arc::new(LatestQueue::new(INBOUND_QUEUE));
    let counters = Arc::new(Mutex::new(RxCounters::default()));
    let (q, c) = (queue.clone(), counters.clone());
    let task = tokio::spawn(async move {
        loop {
            let inbound = rx.recv().await;
            if let Ok(mut shared) = c.lock() {
                *shared = *rx.counters();
            }
            if let Inbound::Frames { from, frames, raw } = inbound {
                q.push(RxItem {
                    from,
                    local,
                    raw,
                    frames,
                });
            }
        }
    });
    Ok(Some(UdpInput {
        queue,
        counters,
        task,
    }))
}

async fn open_mqtt(m: &MqttConfig, max_payload_bytes: usize) -> Result<MqttSide, BridgeError> {
    let url: MqttUrl = m
        .broker
        .parse()
        .map_err(|e: transport::TransportError| BridgeError::Config(e.to_string()))?;
    let (url, embedded) = if url.is_embedded() {
        let listen = crate::config::parse_udp_url(&m.embedded_listen)?;
        let broker = EmbeddedBroker::start(listen)?;
        tracing::info!(addr = %broker.addr(), "embedded MQTT broker started");
        (MqttUrl::tcp(broker.addr()), Some(broker))
    } else {
        (url, None)
    };
    let link = MqttLink::connect(&url, &m.client_id, &[topics::ego_filter(&m.prefix)]).await?;
    let broker = format!("{}:{}", url.host, url.port)
        .parse()
        .unwrap_or(SocketAddr::from((
            Ipv4Addr::LOCALHOST,
            recordings::MQTT_PORT,
        )));
    tracing::info!(broker = %url, prefix = %m.prefix, "MQTT: publishing virtual BSMs, subscribed to ego BSMs");
    Ok(MqttSide {
        link,
        prefix: m.prefix.clone(),
        broker,
        max_payload_bytes,
        _embedded: embedded,
    })
}

/// How a run ended: its counters, whatever happened, and the error that
/// stopped it, if one did.
#[derive(Debug)]
pub struct RunOutcome {
    /// The counters (also written to `stats_json` when configured).
    pub stats: BridgeStats,
    /// Why the run stopped early: set-up failed, or the simulator died.
    pub result: Result<(), BridgeError>,
}

/// Runs the bridge until its duration is over, `stop` completes (Ctrl-C) or
/// a fault stops it. Every way out gathers the counters and writes
/// `stats_json` when configured (`stopped_by` = `error` and the message in
/// `error` after a fault).
pub async fn run(
    config: BridgeConfig,
    stop: impl Future<Output = ()> + Send + 'static,
) -> RunOutcome {
    let mut stats = BridgeStats {
        clock: if config.clock.virtual_clock {
            "virtual"
        } else {
            "wall"
        }
        .into(),
        ..Default::default()
    };
    let mut result = run_until_stopped(&config, stop, &mut stats).await;
    if let Err(error) = &result {
        stats.stopped_by = "error".into();
        stats.error = Some(error.to_string());
    }
    if let Some(path) = &config.stats_json {
        if let Err(error) = write_stats(path, &stats) {
            match result {
                Ok(()) => result = Err(error),
                Err(_) => tracing::error!(%error, "counters not written"),
            }
        }
    }
    RunOutcome { stats, result }
}

async fn run_until_stopped(
    config: &BridgeConfig,
    stop: impl Future<Output = ()> + Send + 'static,
    stats: &mut BridgeStats,
) -> Result<(), BridgeError> {
    let config = config.clone();
    config.check()?;
    let setup::SimSetup {
        sim,
        step_s,
        origin,
        area,
    } = setup::simulator(&config)?;
    let live_start_s = sim.time_s();
    let virtual_clock = config.clock.virtual_clock;

    let output = open_udp_output(&config).await?;
    let input = open_udp_input(&config).await?;
    let max_payload = config
        .listen
        .as_ref()
        .map_or(2048, |l| l.max_datagram_bytes);
    // Received datagrams / messages taken in per step at most.
    let intake_per_step = config
        .listen
        .as_ref()
        .map_or(64, |l| l.max_datagrams_per_step);
    let mut mqtt = match &config.mqtt {
        Some(m) => Some(open_mqtt(m, max_payload).await?),
        None => None,
    };
    let mut recorder = match &config.record {
        Some(path) => {
            tracing::info!(file = %path.display(), "recording every frame in and out");
            Some(Recorder::create(path)?)
        }
        None => None,
    };
    if output.obus.is_empty() && mqtt.is_none() {
        tracing::warn!("no transport configured: BSMs are built but sent nowhere");
    }

    let (stop_tx, mut stop_rx) = watch::channel(false);
    tokio::spawn(async move {
        stop.await;
        let _ = stop_tx.send(true);
    });

    for (to, _) in &output.obus {
        stats.sent.udp.entry(to.to_string()).or_insert(0);
    }
    let end_s = config.clock.duration_s.map(|d| live_start_s + d);
    let mut pacer = Pacer::new(step_s, config.clock.late_after_s);
    // The UTC of the live start and the pacer's start are taken together,
    // after the transports are up: an epoch taken before a slow broker
    // connect would stamp every BSM (secMark) that much in the past.
    let clock = if virtual_clock {
        SimClock::new(setup::virtual_epoch_unix_ms(&config)?)
    } else {
        // Field mode: live start is now, UTC.
        SimClock::new(now_utc_ms() - (live_start_s * 1000.0).round() as i64)
    };
    let wall_start = Instant::now();
    let core_config = CoreConfig {
        id_prefix: config.bsm.id_prefix,
        car_timeout_s: config.bsm.car_timeout_s,
        max_cars: config.bsm.max_cars,
        area,
        car_area_margin_m: config.bsm.car_area_margin_m,
        vr_aware_cars: config.bsm.vr_aware_ids().into_iter().flatten().collect(),
    };
    let mut core = BridgeCore::new(sim, clock, origin, core_config);
    let mut virtual_index: u64 = 0;
    let mut late_log = LogLimiter::default();
    let mut send_log = LogLimiter::default();
    let mut next_progress_s = live_start_s + PROGRESS_EVERY_S;
    tracing::info!(
        step_s,
        clock = %stats.clock,
        epoch_unix_ms = core.clock().epoch_unix_ms(),
        "bridge running"
    );

    let ended: Result<String, BridgeError> = loop {
        if *stop_rx.borrow() {
            break Ok("ctrl-c".into());
        }
        let time_s = if virtual_clock {
            let i = virtual_index;
            virtual_index += 1;
            live_start_s + i as f64 * step_s
        } else {
            let due = wall_start + Duration::from_secs_f64(pacer.next_due_s());
            tokio::select! {
                _ = tokio::time::sleep_until(due) => {}
                _ = stop_rx.changed() => break Ok("ctrl-c".into()),
            }
            let tick = pacer.take(wall_start.elapsed().as_secs_f64());
            if tick.late_s > 0.0 {
                stats.late_steps += 1;
                stats.max_late_s = stats.max_late_s.max(tick.late_s);
                if let Some(held) = late_log.allow(StdInstant::now()) {
                    tracing::warn!(
                        step = tick.index,
                        late_ms = tick.late_s * 1000.0,
                        skipped = tick.skipped,
                        held_back = held,
                        "step started late"
                    );
                }
            }
            stats.skipped_steps += tick.skipped;
            live_start_s + tick.index as f64 * step_s
        };
        if end_s.is_some_and(|end| time_s > end + 1e-9) {
            break Ok("duration".into());
        }

        // Received records carry the arrival time: UTC now on the wall
        // clock, the last step's time on the virtual one.
        let now_us = if virtual_clock {
            core.clock().unix_ms_of(core.simulator().time_s()) * 1000
        } else {
            now_utc_ms() * 1000
        };
        // A bounded intake per step, the newest first to go in: a flood of
        // datagrams costs the step a fixed amount at most.
        let mut inbound: Vec<Vec<u8>> = Vec::new();
        if let Some(input) = &input {
            let (items, dropped) = input.queue.take_newest(intake_per_step);
            stats.dropped.intake_overflow += dropped as u64;
            for item in items {
                if let Some(r) = recorder.as_mut() {
                    r.write(
                        &Record::rx(now_us, Transport::Udp, item.local, item.from, item.raw),
                        now_us,
                    );
                }
                inbound.extend(item.frames);
            }
        }
        if let Some(m) = mqtt.as_mut() {
            let (messages, dropped) = m.link.take_newest(intake_per_step);
            stats.dropped.intake_overflow += dropped as u64;
            stats.received.mqtt_messages += dropped as u64;
            for (topic, payload) in messages {
                stats.received.mqtt_messages += 1;
                if let Some(r) = recorder.as_mut() {
                    let local = SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0));
                    r.write(
                        &Record::rx(now_us, Transport::Mqtt, local, m.broker, payload.clone())
                            .with_topic(topic),
                        now_us,
                    );
                }
                if payload.len() > m.max_payload_bytes {
                    stats.dropped.mqtt_oversize += 1;
                    continue;
                }
                inbound.push(payload);
            }
        }

        let out = match core.step(time_s, &inbound) {
            Ok(out) => out,
            Err(error) => break Err(BridgeError::of_step(error)),
        };
        send(
            &out,
            &output,
            mqtt.as_ref(),
            recorder.as_mut(),
            stats,
            &mut send_log,
        )
        .await;
        stats.vehicles_last_step = out.frames.len();
        if let Some(r) = recorder.as_mut() {
            r.tick(out.unix_ms * 1000);
        }
        if out.time_s >= next_progress_s {
            next_progress_s += PROGRESS_EVERY_S;
            tracing::info!(
                sim_time_s = out.time_s,
                vehicles = out.frames.len(),
                steps = core.counters().steps,
                late = stats.late_steps,
                "bridge progress"
            );
        }
        if virtual_clock {
            // Let the receiver tasks run between steps.
            tokio::task::yield_now().await;
        }
    };

    // Gather the counters.
    stats.sim_time_s = core.simulator().time_s();
    stats.steps = core.counters().steps;
    stats.core = *core.counters();
    if let Some(input) = &input {
        input.task.abort();
        let c = input.counters.lock().map(|c| *c).unwrap_or_default();
        stats.received.udp_datagrams = c.received;
        stats.received.udp_frames = c.frames;
        stats.dropped.stranger = c.stranger;
        stats.dropped.oversize = c.oversize;
        stats.dropped.undecodable = c.undecodable;
        stats.dropped.inbound_overflow = input.queue.dropped();
    }
    stats.received.car_bsms_applied = stats.core.car_bsms_applied;
    stats.cars_now = core.car_count();
    stats.dropped.undecodable += stats.core.inbound_undecodable;
    stats.dropped.own_echo = stats.core.inbound_own_echo;
    stats.dropped.unassigned_virtual = stats.core.inbound_unassigned_virtual;
    stats.dropped.outside_area = stats.core.inbound_outside_area;
    stats.dropped.car_limit = stats.core.inbound_car_limit;
    stats.dropped.rejected = stats.core.inbound_rejected;
    if let Some(m) = &mqtt {
        let c = m.link.counters();
        stats.mqtt = Some(MqttStats {
            connects: c.connects,
            disconnects: c.disconnects,
            published: c.published,
            dropped_disconnected: c.dropped_disconnected,
            dropped_full: c.dropped_full,
            dropped_stale: c.dropped_stale,
        });
        stats.dropped.inbound_overflow += c.dropped_incoming;
    }
    if let Some(r) = recorder {
        stats.recorded = Some(r.written());
        r.finish()?;
    }
    stats.stopped_by = ended?;
    Ok(())
}

/// Sends one step's BSMs on every transport, recording each.
async fn send(
    out: &StepOutput,
    udp: &UdpOutput,
    mqtt: Option<&MqttSide>,
    mut recorder: Option<&mut Recorder>,
    stats: &mut BridgeStats,
    log: &mut LogLimiter,
) {
    let now_us = out.unix_ms * 1000;
    for (to, framing) in &udp.obus {
        let Some(tx) = udp.socket_for(to) else {
            continue;
        };
        let local = tx
            .local_addr()
            .unwrap_or(SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0)));
        let mut sent = 0u64;
        for f in &out.frames {
            let datagram = match framing {
                Framing::Raw => std::borrow::Cow::Borrowed(&f.frame[..]),
                Framing::Ifm => std::borrow::Cow::Owned(tx.datagram(&f.frame, *framing)),
            };
            match tx.send_datagram(*to, &datagram).await {
                Ok(()) => {
                    sent += 1;
                    if let Some(r) = recorder.as_deref_mut() {
                        r.write(
                            &Record::tx(now_us, Transport::Udp, local, *to, datagram.into_owned()),
                            now_us,
                        );
                    }
                }
                Err(error) => {
                    stats.sent.udp_errors += 1;
                    if let Some(held) = log.allow(StdInstant::now()) {
                        tracing::warn!(%to, %error, held_back = held, "UDP send failed");
                    }
                }
            }
        }
        *stats.sent.udp.entry(to.to_string()).or_insert(0) += sent;
    }
    if let Some(m) = mqtt {
        let local = SocketAddr::from((Ipv4Addr::UNSPECIFIED, 0));
        for f in &out.frames {
            let topic = topics::virtual_bsm(&m.prefix, f.temporary_id);
            // Recorded with its topic, so a replay publishes it there again.
            let record = recorder.is_some().then(|| {
                Record::tx(now_us, Transport::Mqtt, local, m.broker, f.frame.clone())
                    .with_topic(topic.clone())
            });
            if m.link.publish(topic, f.frame.clone()) {
                stats.sent.mqtt += 1;
                if let (Some(r), Some(record)) = (recorder.as_deref_mut(), record) {
                    r.write(&record, now_us);
                }
            }
        }
    }
}

/// Writes the counters as pretty JSON.
pub fn write_stats(path: &std::path::Path, stats: &BridgeStats) -> Result<(), BridgeError> {
    let text =
        serde_json::to_string_pretty(stats).unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}"));
    std::fs::write(path, text + "\n")
        .map_err(BridgeError::io(format!("writing stats {}", path.display())))
}
