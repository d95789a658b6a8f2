//! A bench on a virtual clock: the car computer (head unit, safety layer,
//! CAN packer, as `vrbridge vehicle` runs them) drives the car model, which
//! feeds NMEA back; virtual vehicles are fed as encoded BSMs, so the whole
//! intake path is exercised.

#![allow(dead_code)]

use car::can::CanFrame;
use car::config::Config;
use car::head_unit::Recommendation;
use car::plant::Plant;
use car::route::Route;
use car::safety::SafeCommand;
use car::{CarComputer, CarSetup, CarTime};
use j2735::{sec_mark_of, Bsm, VrTag};

/// 2023-12-14 15:00:00 UTC, the start of every run.
pub(crate) const T0_MS: i64 = 1_702_566_000_000;
pub(crate) const CYCLE_MS: i64 = 20;
pub(crate) const GPS_PERIOD_MS: i64 = 100;
pub(crate) const BSM_PERIOD_MS: i64 = 100;

/// A virtual vehicle moving at constant speed through one zone.
#[derive(Debug, Clone, Copy)]
pub(crate) struct VirtualLeader {
    pub id: u8,
    pub zone: u16,
    pub control_zone_length_m: f64,
    pub merging_zone_length_m: f64,
    pub speed_mps: f64,
    /// When it enters the merging zone, Unix s.
    pub merge_time_s: f64,
}

impl VirtualLeader {
    /// Its BSM at `now_ms`, or none once it has left the merging zone.
    pub(crate) fn bsm(&self, now_ms: i64) -> Option<Bsm> {
        let now_s = now_ms as f64 / 1000.0;
        let to_mz_m = (self.merge_time_s - now_s) * self.speed_mps;
        let past_mz_m = -to_mz_m;
        if to_mz_m > self.control_zone_length_m || past_mz_m > self.merging_zone_length_m {
            return None;
        }
        let mut bsm = Bsm {
            temporary_id: [0x56, 0xFE, 0, self.id],
            sec_mark_ms: Some(sec_mark_of(now_ms)),
            latitude_deg: Some(42.3),
            longitude_deg: Some(-83.7),
            speed_mps: Some(self.speed_mps),
            ..Bsm::default()
        };
        // The tag's time to merge is relative to the secMark, i.e. whole ms.
        let sent_s = now_ms as f64 / 1000.0;
        bsm.set_vr_tag(&VrTag {
            time_to_merge_s: Some(self.merge_time_s - sent_s),
            distance_to_mz_m: Some(to_mz_m.max(0.0)),
            control_zone: Some(self.zone),
        });
        Some(bsm)
    }
}

/// A virtual vehicle in no control zone: it keeps the BSM link alive.
pub(crate) fn background_bsm(now_ms: i64) -> Bsm {
    Bsm {
        temporary_id: [0xBA, 0xC0, 0, 1],
        sec_mark_ms: Some(sec_mark_of(now_ms)),
        speed_mps: Some(10.0),
        ..Bsm::default()
    }
}

/// One cycle's record.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    pub now_ms: i64,
    pub rec: Recommendation,
    pub cmd: SafeCommand,
    pub distance_m: f64,
    pub speed_mps: f64,
    pub frames: [CanFrame; 2],
}

pub(crate) struct Bench {
    pub config: Config,
    pub route: Route,
    pub car: CarComputer,
    pub plant: Plant,
    pub now_ms: i64,
    pub leaders: Vec<VirtualLeader>,
    pub gps_on: bool,
    pub bsm_on: bool,
    /// Bytes appended to every BSM datagram (garbage tests).
    pub garbage_only: bool,
}

pub(crate) fn mcity() -> Config {
    Config::parse(include_str!("../../../examples/mcity.toml")).expect("mcity.toml parses")
}

impl Bench {
    pub(crate) fn new(config: Config, start_m: f64, start_speed_mps: f64) -> Bench {
        let route = config.route().expect("route");
        let mut car = CarComputer::new(CarSetup {
            route: route.clone(),
            control: config.control,
            safety: config.safety,
            can_rate_hz: config.io.can_rate_hz,
            bsm_rate_hz: config.io.bsm_rate_hz,
            gps_sets_clock: false,
            send_vr_tag: true,
        })
        .expect("DBC");
        car.seed_speed(start_speed_mps);
        Bench {
            car,
            plant: Plant::new(config.plant, start_m, start_speed_mps),
            now_ms: T0_MS,
            leaders: Vec::new(),
            gps_on: true,
            bsm_on: true,
            garbage_only: false,
            route,
            config,
        }
    }

    /// The virtual clock now.
    pub(crate) fn now(&self) -> CarTime {
        CarTime::virtual_ms(self.now_ms)
    }

    /// Feeds one BSM datagram through the car computer's intake.
    pub(crate) fn feed_datagram(&mut self, datagram: &[u8]) {
        let now = self.now();
        self.car.on_datagram(datagram, now);
    }

    /// Frames the intake refused as undecodable so far.
    pub(crate) fn bsm_rejected(&self) -> u64 {
        self.car.stats().undecodable
    }

    /// Runs one control cycle (inputs due at this time first).
    pub(crate) fn cycle(&mut self) -> Sample {
        let now = self.now_ms;
        if self.gps_on && (now - T0_MS) % GPS_PERIOD_MS == 0 {
            let text: String = self.plant.nmea(&self.route, now).concat();
            self.car.on_nmea(text.as_bytes(), self.now());
        }
        if self.bsm_on && (now - T0_MS) % BSM_PERIOD_MS == 0 {
            if self.garbage_only {
                self.feed_datagram(&[0x00, 0x14, 0xFF, 0xFF, 0x13, 0x37, 0x42]);
            } else {
                let mut bsms = vec![background_bsm(now)];
                bsms.extend(self.leaders.iter().filter_map(|l| l.bsm(now)));
                for b in bsms {
                    let bytes = b.encode().expect("encode");
                    self.feed_datagram(&bytes);
                }
            }
        }
        let cycle = self.car.cycle(self.now());
        let (rec, cmd, frames) = (cycle.recommendation, cycle.command, cycle.frames);
        let state = self.plant.step(cmd.speed_mps(), CYCLE_MS as f64 / 1000.0);
        self.now_ms += CYCLE_MS;
        Sample {
            now_ms: now,
            rec,
            cmd,
            distance_m: state.distance_m,
            speed_mps: state.speed_mps,
            frames,
        }
    }

    pub(crate) fn run_for(&mut self, ms: i64) -> Vec<Sample> {
        (0..ms / CYCLE_MS).map(|_| self.cycle()).collect()
    }
}
