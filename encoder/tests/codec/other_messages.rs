//! Frames of other messages (MAP, SPaT, TIM, ...) are stepped over by the
//! length their open type declares and handed out by message id; nothing
//! inside them is taken for a BSM.

use j2735::{frames, messages, wrap_ieee1609_unsecured, DecodeError, Envelope, Message};

const CORE_ONLY: &str =
    "00142500404080c100005ad2748035a4e900080000000000800000007e7d07d07f80000aaa008008";

fn core_only() -> Vec<u8> {
    hex::decode(CORE_ONLY).unwrap()
}

/// A MessageFrame of `message_id` around `value`: the 15-bit id, then the
/// open type (X.691 11.9 length determinant, one or two octets).
fn frame_of(message_id: u16, value: &[u8]) -> Vec<u8> {
    let mut out = message_id.to_be_bytes().to_vec();
    if value.len() < 128 {
        out.push(value.len() as u8);
    } else {
        out.extend((0x8000 | value.len() as u16).to_be_bytes());
    }
    out.extend(value);
    out
}

/// A MAP-sized (780-octet) frame whose contents hold two whole BSM frames,
/// as lane geometry bytes sometimes happen to.
fn map_with_bsm_like_bytes() -> Vec<u8> {
    let mut value: Vec<u8> = (0..780u32).map(|i| (i * 7 + 3) as u8).collect();
    value[100..140].copy_from_slice(&core_only());
    value[500..540].copy_from_slice(&core_only());
    let frame = frame_of(18, &value);
    assert_eq!(&frame[..4], &[0x00, 0x12, 0x83, 0x0C]);
    frame
}

/// A real TIM MessageFrame (DSRCmsgID 31) from a Wyoming OBU log
/// (usdot-jpo-ode/jpo-ode `data/rxMsg_BSM_and_TIM.gz`, Apache-2.0).
const WYDOT_TIM_FRAME: &str = "001f6f7016b7243000000000000000150f775d9b0309c22a94dd19dc23b20ffff93f135b927d00a107f9de7a7969ebceff3d3cb4f5e77d8df657e9c1a8b5bc58d1183264d60000000022a94dd19dc23b20ba98dfffe200031dc2440145529b1c31dc261d6c55299ca084000e009eeebb3600";

#[test]
fn a_map_is_one_frame_of_id_18_and_no_bsm() {
    let map = map_with_bsm_like_bytes();
    let found: Vec<_> = messages(&map).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    let Message::Other(other) = &found[0] else {
        panic!("{found:?}")
    };
    assert_eq!(other.message_id, 18);
    assert_eq!(other.frame_range, 0..map.len());
    assert_eq!(other.value_range, 4..map.len());
    assert_eq!(other.envelope, Envelope::Bare);
    // The BSM-only view names it once, at its offset, and finds no BSM.
    let results: Vec<_> = frames(&map).collect();
    assert_eq!(results.len(), 1, "{results:?}");
    let err = results[0].as_ref().unwrap_err();
    assert_eq!(
        (err.offset, &err.error),
        (0, &DecodeError::UnknownMessageId(18))
    );
}

#[test]
fn frames_of_every_id_back_to_back_are_counted_by_id() {
    let tim = hex::decode(WYDOT_TIM_FRAME).unwrap();
    let spat = frame_of(19, &[0x5A; 200]);
    let stream = [
        core_only(),
        map_with_bsm_like_bytes(),
        spat.clone(),
        wrap_ieee1609_unsecured(&tim),
        core_only(),
        tim.clone(),
        wrap_ieee1609_unsecured(&map_with_bsm_like_bytes()),
        core_only(),
    ]
    .concat();
    let ids: Vec<u16> = messages(&stream).map(|m| m.unwrap().message_id()).collect();
    assert_eq!(ids, [20, 18, 19, 31, 20, 31, 18, 20]);
    let bsms = frames(&stream).filter(Result::is_ok).count();
    assert_eq!(bsms, 3);
    // Each frame's bytes are where the caller is told they are.
    let tims: Vec<_> = messages(&stream)
        .filter_map(|m| match m.unwrap() {
            Message::Other(o) if o.message_id == 31 => Some(o),
            _ => None,
        })
        .collect();
    assert_eq!(&stream[tims[0].frame_range.clone()], &tim[..]);
    assert_eq!(tims[0].envelope, Envelope::Ieee1609Unsecured);
    assert_eq!(&stream[tims[1].frame_range.clone()], &tim[..]);
    assert_eq!(tims[1].envelope, Envelope::Bare);
}

#[test]
fn a_line_break_after_a_binary_frame_is_not_an_error() {
    for tail in [&b"\n"[..], b"\r\n", b"\n\n"] {
        let buffer = [core_only(), tail.to_vec()].concat();
        let results: Vec<_> = frames(&buffer).collect();
        assert_eq!(results.len(), 1, "{tail:?}: {results:?}");
        assert!(results[0].is_ok());
    }
    // As a Commsignia log writes them: a line break after each record.
    let buffer = [core_only(), b"\n".to_vec(), core_only(), b"\n".to_vec()].concat();
    let found: Vec<_> = frames(&buffer).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 2);
    assert_eq!(found[1].offset, 41);
    assert_eq!(found[1].envelope, Envelope::Bare);
}
#[test]
fn a_scan_past_unknown_bytes_stops_at_an_envelope_and_does_not_look_inside_it() {
    let mut buffer = vec![0xEE; 19];
    buffer.extend(wrap_ieee1609_unsecured(&map_with_bsm_like_bytes()));
    buffer.extend([0xEE; 5]);
    buffer.extend(wrap_ieee1609_unsecured(&core_only()));
    let results: Vec<_> = messages(&buffer).collect();
    let ids: Vec<_> = results
        .iter()
        .map(|r| r.as_ref().map(Message::message_id).map_err(|e| e.offset))
        .collect();
    assert_eq!(ids, [Ok(18), Ok(20)], "{results:?}");
}
