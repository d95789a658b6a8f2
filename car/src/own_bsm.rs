//! The car's own BSM: its GPS position and speed, and its own VR tag
//! (time to merge, distance to the MZ, control zone), sent back to the
//! bridge so the virtual traffic reacts to the real car.

use j2735::{sec_mark_of, Bsm, PositionAccuracy, VrTag};

/// The inputs of one own BSM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OwnState {
    /// Message counter (wraps at 128).
    pub msg_count: u8,
    /// TemporaryID.
    pub temporary_id: [u8; 4],
    /// UTC now, Unix ms (gives the secMark).
    pub now_ms: i64,
    /// Position, degrees, if the GPS has one.
    pub position_deg: Option<(f64, f64)>,
    /// Speed.
    pub speed_mps: f64,
    /// Heading, degrees clockwise from north.
    pub heading_deg: Option<f64>,
    /// The car's own coordination data.
    pub tag: VrTag,
}

/// Builds the car's own BSM.
pub fn own_bsm(s: &OwnState) -> Bsm {
    let mut bsm = Bsm {
        msg_count: s.msg_count % 128,
        temporary_id: s.temporary_id,
        sec_mark_ms: Some(sec_mark_of(s.now_ms)),
        latitude_deg: s.position_deg.map(|p| p.0),
        longitude_deg: s.position_deg.map(|p| p.1),
        speed_mps: s.speed_mps.is_finite().then_some(s.speed_mps.max(0.0)),
        heading_deg: s.heading_deg.filter(|h| h.is_finite()),
        accuracy: PositionAccuracy::default(),
        ..Bsm::default()
    };
    bsm.set_vr_tag(&s.tag);
    bsm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carries_the_tag_through_the_codec() {
        let tag = VrTag {
            time_to_merge_s: Some(4.2),
            distance_to_mz_m: Some(55.5),
            control_zone: Some(2),
        };
        let bsm = own_bsm(&OwnState {
            msg_count: 130,
            temporary_id: [1, 2, 3, 4],
            now_ms: 1_702_566_012_345,
            position_deg: Some((42.3, -83.7)),
            speed_mps: 11.0,
            heading_deg: Some(90.0),
            tag,
        });
        let back = Bsm::decode(&bsm.encode().unwrap()).unwrap();
        assert_eq!(back.msg_count, 2);
        assert_eq!(back.sec_mark_ms, Some(12_345));
        assert_eq!(back.vr_tag(), tag);
        assert_eq!(back.speed_mps, Some(11.0));
    }
}
