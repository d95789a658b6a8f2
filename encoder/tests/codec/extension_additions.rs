//! Unknown extension additions inside the BSM: every extensible SEQUENCE of
//! the subset, at every position, is skipped by its open-type length and
//! nothing after it moves (X.691 19.7-19.9). The frames are written bit by
//! bit here, from X.691, not with the codec under test; the writer is first
//! checked against the codec's own encoding of the same value.

use j2735::raw::*;
use j2735::{decode_frame, encode_frame, BitString};

/// An unaligned PER bit writer.
#[derive(Default)]
struct Bits(Vec<bool>);

impl Bits {
    fn n(&mut self, value: u64, width: u32) {
        for i in (0..width).rev() {
            self.0.push((value >> i) & 1 == 1);
        }
    }

    fn bit(&mut self, set: bool) {
        self.0.push(set);
    }

    fn int(&mut self, value: i64, min: i64, max: i64) {
        let span = (max - min) as u64;
        self.n((value - min) as u64, u64::BITS - span.leading_zeros());
    }

    fn length(&mut self, len: usize) {
        if len < 128 {
            self.n(len as u64, 8);
        } else {
            self.n(0x8000 | len as u64, 16);
        }
    }

    fn open(&mut self, bytes: &[u8]) {
        self.length(bytes.len());
        for &b in bytes {
            self.n(u64::from(b), 8);
        }
    }

    fn bit_string(&mut self, bits: &BitString) {
        for &b in bits.bits() {
            self.bit(b);
        }
    }

    /// BIT STRING SIZE(root, ...).
    fn extensible_bits(&mut self, bits: &BitString, root: usize) {
        if bits.len() == root {
            self.bit(false);
        } else {
            self.bit(true);
            self.length(bits.len());
        }
        self.bit_string(bits);
    }

    fn into_bytes(mut self) -> Vec<u8> {
        while !self.0.len().is_multiple_of(8) {
            self.0.push(false);
        }
        self.0
            .chunks(8)
            .map(|c| c.iter().fold(0u8, |acc, &b| (acc << 1) | u8::from(b)))
            .collect()
    }
}

/// Writes the values of the subset; `extend(path)` says which SEQUENCE
/// instances carry unknown extension additions.
struct Writer<'a> {
    extend: &'a dyn Fn(&str) -> bool,
    /// Octets the second addition's length claims beyond what it holds.
    overstate_addition_bytes: usize,
}

impl Writer<'_> {
    /// The extension bit of the SEQUENCE at `path`.
    fn open_sequence(&self, w: &mut Bits, path: &str) -> bool {
        let extended = (self.extend)(path);
        w.bit(extended);
        extended
    }

    /// Two unknown additions in a 3-entry bitmap (entries 0 and 2); their
    /// contents look like a frame, which must not matter.
    fn additions(&self, w: &mut Bits) {
        w.bit(false);
        w.n(2, 6);
        w.n(0b101, 3);
        w.open(&[0x00, 0x14]);
        let second: [u8; 7] = [0x00, 0x14, 0x25, 0x00, 0x40, 0x40, 0x80];
        w.length(second.len() + self.overstate_addition_bytes);
        for b in second {
            w.n(u64::from(b), 8);
        }
    }

    fn close_sequence(&self, w: &mut Bits, extended: bool) {
        if extended {
            self.additions(w);
        }
    }

    fn accuracy(w: &mut Bits, a: &PositionalAccuracy) {
        w.int(a.semi_major, 0, 255);
        w.int(a.semi_minor, 0, 255);
        w.int(a.orientation, 0, 65535);
    }

    fn core(w: &mut Bits, c: &BsmCoreData) {
        w.int(c.msg_cnt, 0, 127);
        for &b in &c.id {
            w.n(u64::from(b), 8);
        }
        w.int(c.sec_mark, 0, 65535);
        w.int(c.lat, -900_000_000, 900_000_001);
        w.int(c.long, -1_799_999_999, 1_800_000_001);
        w.int(c.elev, -4096, 61439);
        Self::accuracy(w, &c.accuracy);
        w.int(c.transmission.index() as i64, 0, 7);
        w.int(c.speed, 0, 8191);
        w.int(c.heading, 0, 28800);
        w.int(c.angle, -126, 127);
        w.int(c.accel_set.long, -2000, 2001);
        w.int(c.accel_set.lat, -2000, 2001);
        w.int(c.accel_set.vert, -127, 127);
        w.int(c.accel_set.yaw, -32767, 32767);
        w.bit_string(&c.brakes.wheel_brakes);
        w.int(c.brakes.traction.index() as i64, 0, 3);
        w.int(c.brakes.abs.index() as i64, 0, 3);
        w.int(c.brakes.scs.index() as i64, 0, 3);
        w.int(c.brakes.brake_boost.index() as i64, 0, 2);
        w.int(c.brakes.aux_brakes.index() as i64, 0, 3);
        w.int(c.size.width, 0, 1023);
        w.int(c.size.length, 0, 4095);
    }

    fn full_position(&self, w: &mut Bits, f: &FullPositionVector) {
        let ext = self.open_sequence(w, "FullPositionVector");
        for present in [
            f.utc_time.is_some(),
            f.elevation.is_some(),
            f.heading.is_some(),
            f.speed.is_some(),
            f.pos_accuracy.is_some(),
            f.time_confidence.is_some(),
            f.pos_confidence.is_some(),
            f.speed_confidence.is_some(),
        ] {
            w.bit(present);
        }
        if let Some(t) = &f.utc_time {
            let parts = [
                (t.year, 0, 4095),
                (t.month, 0, 12),
                (t.day, 0, 31),
                (t.hour, 0, 31),
                (t.minute, 0, 60),
                (t.second, 0, 65535),
                (t.offset, -840, 840),
            ];
            for (v, _, _) in parts {
                w.bit(v.is_some());
            }
            for (v, min, max) in parts {
                if let Some(v) = v {
                    w.int(v, min, max);
                }
            }
        }
        w.int(f.long, -1_799_999_999, 1_800_000_001);
        w.int(f.lat, -900_000_000, 900_000_001);
        if let Some(e) = f.elevation {
            w.int(e, -4096, 61439);
        }
        if let Some(h) = f.heading {
            w.int(h, 0, 28800);
        }
        if let Some(s) = &f.speed {
            w.int(s.transmisson.index() as i64, 0, 7);
            w.int(s.speed, 0, 8191);
        }
        if let Some(a) = &f.pos_accuracy {
            Self::accuracy(w, a);
        }
        if let Some(t) = f.time_confidence {
            w.int(t.index() as i64, 0, 39);
        }
        if let Some(p) = &f.pos_confidence {
            w.int(p.pos.index() as i64, 0, 15);
            w.int(p.elevation.index() as i64, 0, 15);
        }
        if let Some(s) = &f.speed_confidence {
            w.int(s.heading.index() as i64, 0, 7);
            w.int(s.speed.index() as i64, 0, 7);
            w.int(s.throttle.index() as i64, 0, 3);
        }
        self.close_sequence(w, ext);
    }

    fn path_history(&self, w: &mut Bits, ph: &PathHistory) {
        let ext = self.open_sequence(w, "PathHistory");
        w.bit(ph.initial_position.is_some());
        w.bit(ph.curr_gnss_status.is_some());
        if let Some(f) = &ph.initial_position {
            self.full_position(w, f);
        }
        if let Some(s) = &ph.curr_gnss_status {
            w.bit_string(s);
        }
        w.int(ph.crumb_data.len() as i64, 1, 23);
        for (i, p) in ph.crumb_data.iter().enumerate() {
            let ext = self.open_sequence(w, &format!("PathHistoryPoint[{i}]"));
            w.bit(p.speed.is_some());
            w.bit(p.pos_accuracy.is_some());
            w.bit(p.heading.is_some());
            w.int(p.lat_offset, -131_072, 131_071);
            w.int(p.lon_offset, -131_072, 131_071);
            w.int(p.elevation_offset, -2048, 2047);
            w.int(p.time_offset, 1, 65535);
            if let Some(s) = p.speed {
                w.int(s, 0, 8191);
            }
            if let Some(a) = &p.pos_accuracy {
                Self::accuracy(w, a);
            }
            if let Some(h) = p.heading {
                w.int(h, 0, 240);
            }
            self.close_sequence(w, ext);
        }
        self.close_sequence(w, ext);
    }

    fn vehicle_safety(&self, v: &VehicleSafetyExtensions) -> Vec<u8> {
        let mut w = Bits::default();
        let ext = self.open_sequence(&mut w, "VehicleSafetyExtensions");
        w.bit(v.events.is_some());
        w.bit(v.path_history.is_some());
        w.bit(v.path_prediction.is_some());
        w.bit(v.lights.is_some());
        if let Some(e) = &v.events {
            w.extensible_bits(e, 13);
        }
        if let Some(ph) = &v.path_history {
            self.path_history(&mut w, ph);
        }
        if let Some(pp) = &v.path_prediction {
            let ext = self.open_sequence(&mut w, "PathPrediction");
            w.int(pp.radius_of_curve, -32767, 32767);
            w.int(pp.confidence, 0, 200);
            self.close_sequence(&mut w, ext);
        }
        if let Some(l) = &v.lights {
            w.extensible_bits(l, 9);
        }
        self.close_sequence(&mut w, ext);
        w.into_bytes()
    }

    fn frame(&self, bsm: &BasicSafetyMessage) -> Vec<u8> {
        let mut w = Bits::default();
        let ext = self.open_sequence(&mut w, "BasicSafetyMessage");
        w.bit(bsm.part_ii.is_some());
        w.bit(bsm.regional.is_some());
        Self::core(&mut w, &bsm.core_data);
        if let Some(list) = &bsm.part_ii {
            w.int(list.len() as i64, 1, 8);
            for entry in list {
                match entry {
                    PartIIContent::VehicleSafety(v) => {
                        w.int(0, 0, 63);
                        w.open(&self.vehicle_safety(v));
                    }
                    PartIIContent::Opaque { id, value } => {
                        w.int(*id, 0, 63);
                        w.open(value);
                    }
                }
            }
        }
        if let Some(list) = &bsm.regional {
            w.int(list.len() as i64, 1, 4);
            for r in list {
                w.int(r.region_id, 0, 255);
                w.open(&r.reg_ext_value);
            }
        }
        self.close_sequence(&mut w, ext);
        let value = w.into_bytes();
        let mut frame = Bits::default();
        frame.n(20, 16);
        frame.open(&value);
        frame.into_bytes()
    }
}

const PART_II_VECTOR: &str = "001480ad562fa8400039e8e717090f9665fe1bacc37ffffffff0003bbafdfa1fa1007fff8000000000020214c1c100417ffffffe824e100a3fffffffe8942102047ffffffe922a1026a40143ffe95d610423405d7ffea75610322c0599ffeadfa10391c06b5ffeb7e6103cb40a03ffed2121033bc08adffed9a6102e8408e5ffede2e102bdc0885ffedf0a1000bc019bfff7f321ffffc005dfffc55a1ffffffffffffdd1a100407fffffffe1a2fffe0000";

fn bits(text: &str) -> BitString {
    text.parse().unwrap()
}

/// The public Part II vector (15 crumbs) with every optional part filled
/// in, so that each extensible type of the subset occurs, and a second
/// (opaque) Part II entry and a regional extension after it.
fn full_bsm() -> BasicSafetyMessage {
    let mut bsm = decode_frame(&hex::decode(PART_II_VECTOR).unwrap())
        .unwrap()
        .frame
        .value;
    let Some(PartIIContent::VehicleSafety(vse)) = bsm.part_ii.as_mut().unwrap().first_mut() else {
        panic!("the vector's first Part II entry is VehicleSafetyExtensions");
    };
    vse.events = Some(bits("10000000000011"));
    vse.lights = Some(bits("001100001"));
    vse.path_prediction = Some(PathPrediction {
        radius_of_curve: -1234,
        confidence: 180,
    });
    let ph = vse.path_history.as_mut().unwrap();
    assert_eq!(ph.crumb_data.len(), 15);
    ph.curr_gnss_status = Some(bits("01100100"));
    ph.crumb_data[7].speed = Some(700);
    ph.crumb_data[7].pos_accuracy = Some(PositionalAccuracy {
        semi_major: 3,
        semi_minor: 2,
        orientation: 100,
    });
    ph.crumb_data[7].heading = Some(120);
    ph.initial_position = Some(FullPositionVector {
        utc_time: Some(DDateTime {
            year: Some(2024),
            month: Some(5),
            day: Some(17),
            hour: Some(13),
            minute: Some(59),
            second: Some(59_999),
            offset: Some(-300),
        }),
        long: -1_048_434_120,
        lat: 411_642_143,
        elevation: Some(18_822),
        heading: Some(15_290),
        speed: Some(TransmissionAndSpeed {
            transmisson: TransmissionState::ForwardGears,
            speed: 555,
        }),
        pos_accuracy: Some(PositionalAccuracy {
            semi_major: 20,
            semi_minor: 10,
            orientation: 3000,
        }),
        time_confidence: Some(TimeConfidence::T1ms),
        pos_confidence: Some(PositionConfidenceSet {
            pos: PositionConfidence::A1m,
            elevation: ElevationConfidence::E2m,
        }),
        speed_confidence: Some(SpeedandHeadingandThrottleConfidence {
            heading: HeadingConfidence::Prec0dot1deg,
            speed: SpeedConfidence::Prec1ms,
            throttle: ThrottleConfidence::Prec1percent,
        }),
    });
    bsm.part_ii.as_mut().unwrap().push(PartIIContent::Opaque {
        id: 2,
        value: vec![0x12, 0x34],
    });
    bsm.regional = Some(vec![RegionalExtension {
        region_id: 128,
        reg_ext_value: vec![0xAB],
    }]);
    bsm
}

/// Every extensible SEQUENCE instance in [`full_bsm`].
fn extensible_places() -> Vec<String> {
    let mut places: Vec<String> = [
        "BasicSafetyMessage",
        "VehicleSafetyExtensions",
        "PathHistory",
        "FullPositionVector",
        "PathPrediction",
    ]
    .map(String::from)
    .to_vec();
    places.extend((0..15).map(|i| format!("PathHistoryPoint[{i}]")));
    places
}

#[test]
fn the_test_writer_writes_what_the_codec_writes() {
    let bsm = full_bsm();
    let ours = Writer {
        extend: &|_: &str| false,
        overstate_addition_bytes: 0,
    }
    .frame(&bsm);
    let codec = encode_frame(&MessageFrame::bsm(bsm)).unwrap();
    assert_eq!(hex::encode(ours), hex::encode(codec));
}

#[test]
fn an_unknown_addition_in_any_extensible_sequence_moves_nothing_after_it() {
    let want = full_bsm();
    for place in extensible_places() {
        let frame = Writer {
            extend: &|p: &str| p == place,
            overstate_addition_bytes: 0,
        }
        .frame(&want);
        let decoded = decode_frame(&frame).unwrap_or_else(|e| panic!("{place}: {e}"));
        assert_eq!(decoded.consumed, frame.len(), "{place}");
        assert_eq!(decoded.frame.value, want, "{place}");
    }
}

#[test]
fn unknown_additions_everywhere_at_once_are_all_skipped() {
    let want = full_bsm();
    let frame = Writer {
        extend: &|_: &str| true,
        overstate_addition_bytes: 0,
    }
    .frame(&want);
    let decoded = decode_frame(&frame).unwrap();
    assert_eq!(decoded.frame.value, want);
    let PartIIContent::VehicleSafety(vse) = &decoded.frame.value.part_ii.as_ref().unwrap()[0]
    else {
        panic!("VehicleSafetyExtensions first");
    };
    assert_eq!(vse.path_history.as_ref().unwrap().crumb_data.len(), 15);
    assert_eq!(vse.lights, Some(bits("001100001")));
    assert_eq!(vse.path_prediction.as_ref().unwrap().radius_of_curve, -1234);
}

#[test]
fn an_addition_longer_than_its_sequence_is_an_error_naming_the_sequence() {
    let frame = Writer {
        extend: &|p: &str| p == "PathPrediction",
        overstate_addition_bytes: 100,
    }
    .frame(&full_bsm());
    match decode_frame(&frame) {
        Err(j2735::DecodeError::Invalid { what, detail }) => {
            assert_eq!(what, "partII[0].partII-Value.pathPrediction.PathPrediction");
            assert!(detail.contains("open type ends inside it"), "{detail}");
        }
        other => panic!("{other:?}"),
    }
}
