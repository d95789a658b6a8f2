//! The typed view's units, the VR packing table, and secMark resolution.

use j2735::raw::BsmCoreData;
use j2735::{decode_frame, resolve_sec_mark, sec_mark_of, Bsm, VrTag};

const ODE_VECTOR: &str = "001480ad562fa8400039e8e717090f9665fe1bacc37ffffffff0003bbafdfa1fa1007fff8000000000020214c1c100417ffffffe824e100a3fffffffe8942102047ffffffe922a1026a40143ffe95d610423405d7ffea75610322c0599ffeadfa10391c06b5ffeb7e6103cb40a03ffed2121033bc08adffed9a6102e8408e5ffede2e102bdc0885ffedf0a1000bc019bfff7f321ffffc005dfffc55a1ffffffffffffdd1a100407fffffffe1a2fffe0000";

fn core() -> BsmCoreData {
    decode_frame(&hex::decode(ODE_VECTOR).unwrap())
        .unwrap()
        .frame
        .value
        .core_data
}

#[test]
fn typed_view_reads_si_units_and_unavailable_as_none() {
    let bsm = Bsm::decode(&hex::decode(ODE_VECTOR).unwrap()).unwrap();
    assert_eq!(bsm.msg_count, 88);
    assert_eq!(bsm.temporary_id, [0xBE, 0xA1, 0, 0]);
    assert_eq!(bsm.sec_mark_ms, Some(59299));
    assert!((bsm.latitude_deg.unwrap() - 41.164_214_3).abs() < 1e-12);
    assert!((bsm.longitude_deg.unwrap() + 104.843_412).abs() < 1e-12);
    assert!((bsm.elevation_m.unwrap() - 1882.2).abs() < 1e-9);
    assert_eq!(bsm.speed_mps, Some(0.0));
    assert!((bsm.heading_deg.unwrap() - 191.125).abs() < 1e-12);
    assert_eq!(bsm.steering_wheel_angle_deg, None);
    assert_eq!(bsm.accel_long_mps2, None);
    assert_eq!(bsm.accel_vert_mps2, None);
    assert_eq!(bsm.accuracy.semi_major_m, None);
    assert_eq!(bsm.accuracy.orientation_deg, None);
    assert_eq!(bsm.transmission, None);
}

#[test]
fn typed_values_round_to_the_nearest_step_and_clamp_by_name() {
    let mut bsm = Bsm {
        speed_mps: Some(13.411),  // 670.55 steps -> 671
        heading_deg: Some(-90.0), // west, written as 270
        latitude_deg: Some(42.3),
        longitude_deg: Some(-83.7),
        accel_long_mps2: Some(-25.0), // beyond -20.00
        ..Bsm::default()
    };
    let (raw, clamped) = bsm.to_raw();
    assert_eq!(raw.core_data.speed, 671);
    assert_eq!(raw.core_data.heading, 21600);
    assert_eq!(raw.core_data.lat, 423_000_000);
    assert_eq!(raw.core_data.long, -837_000_000);
    assert_eq!(raw.core_data.accel_set.long, -2000);
    assert_eq!(clamped, vec!["accel_mps2"]);
    bsm.speed_mps = Some(f64::NAN);
    let (raw, clamped) = bsm.to_raw();
    assert_eq!(raw.core_data.speed, 8191);
    assert!(clamped.contains(&"speed_mps"));
}

#[test]
fn vr_tag_packs_as_the_design_table_says() {
    let mut c = core();
    let tag = VrTag {
        time_to_merge_s: Some(12.34),
        distance_to_mz_m: Some(87.65),
        control_zone: Some(3),
    };
    assert!(!tag.pack_into(&mut c).any());
    assert_eq!((c.elev, c.size.length, c.size.width), (1234, 877, 3));
    let back = VrTag::unpack(&c);
    assert_eq!(back.control_zone, Some(3));
    assert!((back.time_to_merge_s.unwrap() - 12.34).abs() < 1e-12);
    assert!((back.distance_to_mz_m.unwrap() - 87.7).abs() < 1e-12);
}

#[test]
fn vr_tag_none_values() {
    let mut c = core();
    assert!(!VrTag::NONE.pack_into(&mut c).any());
    assert_eq!((c.elev, c.size.length, c.size.width), (-4096, 4095, 0));
    assert_eq!(VrTag::unpack(&c), VrTag::NONE);
}

#[test]
fn vr_tag_out_of_range_clamps_and_reports_never_wraps() {
    let mut c = core();
    let clamps = VrTag {
        time_to_merge_s: Some(1000.0),
        distance_to_mz_m: Some(-5.0),
        control_zone: Some(5000),
    }
    .pack_into(&mut c);
    assert!(clamps.time_to_merge && clamps.distance_to_mz && clamps.control_zone);
    assert_eq!((c.elev, c.size.length, c.size.width), (61439, 0, 1023));

    let clamps = VrTag {
        time_to_merge_s: Some(-100.0),
        distance_to_mz_m: Some(1e9),
        control_zone: Some(0),
    }
    .pack_into(&mut c);
    assert!(clamps.any());
    // -4096 would mean "none": the lowest real value is -4095.
    assert_eq!((c.elev, c.size.length, c.size.width), (-4095, 4094, 1));
}

#[test]
fn vr_tag_survives_the_wire_through_the_typed_view() {
    let mut bsm = Bsm::default();
    let tag = VrTag {
        time_to_merge_s: Some(-3.5),
        distance_to_mz_m: Some(409.4),
        control_zone: Some(1023),
    };
    assert!(!bsm.set_vr_tag(&tag).any());
    let decoded = Bsm::decode(&bsm.encode().unwrap()).unwrap();
    assert_eq!(decoded.vr_tag(), tag);
}

#[test]
fn sec_mark_resolves_to_the_nearest_minute() {
    let now = 1_702_566_030_000; // 30.000 s into a minute
    assert_eq!(sec_mark_of(now), 30_000);
    assert_eq!(resolve_sec_mark(29_900, now), Some(now - 100));
    // Sent at 59.9 s of the previous minute, received just after the turn.
    let just_after = now + 30_100; // 0.1 s into the next minute
    assert_eq!(resolve_sec_mark(59_900, just_after), Some(just_after - 200));
    // Sent at 0.1 s of the next minute by a sender whose clock runs ahead.
    let just_before = now + 29_900;
    assert_eq!(resolve_sec_mark(100, just_before), Some(just_before + 200));
    assert_eq!(resolve_sec_mark(65535, now), None);
    assert_eq!(sec_mark_of(-1), 59_999);
}
