//! What the field sends: envelopes, extensions, damage.

use j2735::raw::{MessageFrame, PartIIContent, VehicleSafetyExtensions};
use j2735::{
    decode_frame, encode_frame, frames, wrap_ieee1609_unsecured, wrap_wsmp, BitString, DecodeError,
    Envelope, PSID_BSM,
};

const CORE_ONLY: &str =
    "00142500404080c100005ad2748035a4e900080000000000800000007e7d07d07f80000aaa008008";
const WITH_PART_II: &str = "00143e57c93bc000350726e260bb965c6668a53be0ff7ffff0001000fd7ccfa1007fff80000000010038c001011040569033e340fffe6400207240d10000004bf0";

fn core_only() -> Vec<u8> {
    hex::decode(CORE_ONLY).unwrap()
}

fn with_part_ii() -> Vec<u8> {
    hex::decode(WITH_PART_II).unwrap()
}

/// The core-only frame with its extension bit set and two unknown extension
/// additions after the BSM (a 3-entry presence bitmap, entries 0 and 2).
fn extended_core_only() -> Vec<u8> {
    let plain = core_only();
    let mut bits: Vec<bool> = Vec::new();
    let push = |bits: &mut Vec<bool>, value: u64, n: usize| {
        for i in (0..n).rev() {
            bits.push((value >> i) & 1 == 1);
        }
    };
    push(&mut bits, 1, 1); // extension bit
    push(&mut bits, 20, 15);
    for &byte in &plain[2..] {
        push(&mut bits, u64::from(byte), 8); // length + BSM as before
    }
    push(&mut bits, 0, 1); // normally small: count - 1 = 2
    push(&mut bits, 2, 6);
    push(&mut bits, 0b101, 3); // presence
    for payload in [&[0xAAu8, 0xBB][..], &[0x01, 0x02, 0x03][..]] {
        push(&mut bits, payload.len() as u64, 8);
        for &b in payload {
            push(&mut bits, u64::from(b), 8);
        }
    }
    while !bits.len().is_multiple_of(8) {
        bits.push(false);
    }
    bits.chunks(8)
        .map(|c| c.iter().fold(0u8, |acc, &b| (acc << 1) | u8::from(b)))
        .collect()
}

#[test]
fn extension_bit_with_unknown_additions_is_skipped() {
    let extended = extended_core_only();
    let decoded = decode_frame(&extended).unwrap();
    assert_eq!(decoded.skipped_extensions, 2);
    assert_eq!(decoded.consumed, extended.len());
    assert_eq!(
        decoded.frame.value,
        decode_frame(&core_only()).unwrap().frame.value
    );
}

#[test]
fn unknown_messageframe_additions_are_kept_and_re_encoded_as_they_came() {
    let extended = extended_core_only();
    assert_eq!(&extended[..2], &[0x80, 0x14]);
    let frame = decode_frame(&extended).unwrap().frame;
    assert_eq!(
        frame.extension_additions,
        Some(vec![Some(vec![0xAA, 0xBB]), None, Some(vec![1, 2, 3])])
    );
    assert_eq!(
        hex::encode(encode_frame(&frame).unwrap()),
        hex::encode(&extended)
    );
    // Through the JSON form too, as `vrbridge decode | vrbridge encode` runs.
    let json = serde_json::to_string(&frame).unwrap();
    assert!(
        json.ends_with(r#","extensionAdditions":["AABB",null,"010203"]}"#),
        "{json}"
    );
    let back: MessageFrame = serde_json::from_str(&json).unwrap();
    assert_eq!(encode_frame(&back).unwrap(), extended);
    // A frame without them has no such field.
    let plain = decode_frame(&core_only()).unwrap().frame;
    assert!(!serde_json::to_string(&plain).unwrap().contains("extension"));
}

#[test]
fn an_extended_frame_does_not_hide_the_frame_after_it() {
    let buffer = [extended_core_only(), with_part_ii()].concat();
    let found: Vec<_> = frames(&buffer).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 2);
    assert_eq!(found[1].frame.value.core_data.msg_cnt, 95);
}

#[test]
fn ieee1609_unsecured_wrapper_is_removed() {
    let wrapped = wrap_ieee1609_unsecured(&with_part_ii());
    assert_eq!(&wrapped[..3], &[0x03, 0x80, with_part_ii().len() as u8]);
    let found: Vec<_> = frames(&wrapped).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].envelope, Envelope::Ieee1609Unsecured);
    assert_eq!(&wrapped[found[0].frame_range.clone()], &with_part_ii()[..]);
}

#[test]
fn ieee1609_long_length_form_is_read() {
    let big = vec![0u8; 300];
    let wrapped = wrap_ieee1609_unsecured(&big);
    assert_eq!(&wrapped[..5], &[0x03, 0x80, 0x82, 0x01, 0x2C]);
}

#[test]
fn ieee1609_signed_data_yields_the_frame_inside() {
    // version, signedData, hashId sha256, SignedDataPayload preamble (data
    // present), the unsecured data, then header info (psid 0x20 and a
    // generation time), a digest signer and an ECDSA P-256 signature.
    let mut signed = vec![0x03, 0x81, 0x00, 0x40];
    signed.extend(wrap_ieee1609_unsecured(&core_only()));
    signed.extend([0x40, 0x01, 0x20, 0, 0, 0, 0, 0, 0, 0, 1]);
    signed.extend([0x80, 1, 2, 3, 4, 5, 6, 7, 8]);
    signed.extend([0x80, 0x82]);
    signed.extend([0x5Au8; 64]);
    let found: Vec<_> = frames(&signed).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].envelope, Envelope::Ieee1609Signed);
    assert_eq!(found[0].frame.value.core_data.id, [1, 2, 3, 4]);
}

#[test]
fn wsmp_header_in_front_is_removed_with_or_without_1609_2() {
    for (wsm, inner) in [
        (wrap_ieee1609_unsecured(&core_only()), true),
        (core_only(), false),
    ] {
        let datagram = wrap_wsmp(PSID_BSM, &wsm);
        assert_eq!(&datagram[..3], &[0x03, 0x00, 0x20]);
        let found: Vec<_> = frames(&datagram).collect::<Result<_, _>>().unwrap();
        assert_eq!(found.len(), 1);
        assert_eq!(
            found[0].envelope,
            Envelope::Wsmp {
                psid: PSID_BSM,
                ieee1609: inner
            }
        );
    }
}

#[test]
fn wsmp_with_header_extensions_is_read() {
    // N bit set: one WAVE extension element (channel number 172) before TPID.
    let frame = core_only();
    let mut datagram = vec![0x0B, 0x01, 0x0F, 0x01, 0xAC, 0x00, 0x20, frame.len() as u8];
    datagram.extend(&frame);
    let found: Vec<_> = frames(&datagram).collect::<Result<_, _>>().unwrap();
    assert_eq!(found[0].frame.value.core_data.msg_cnt, 1);
}

#[test]
fn vendor_bytes_in_front_are_skipped() {
    let mut datagram = vec![0xEE; 48];
    datagram.extend(with_part_ii());
    let found: Vec<_> = frames(&datagram).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 1);
    assert_eq!(found[0].envelope, Envelope::Scanned { skipped: 48 });
}

#[test]
fn a_damaged_frame_is_reported_and_the_next_still_decodes() {
    let mut damaged = with_part_ii();
    damaged.truncate(30); // claims 62 octets, has 27
    let buffer = [core_only(), damaged, core_only()].concat();
    let results: Vec<_> = frames(&buffer).collect();
    assert!(results[0].is_ok());
    let errors: Vec<_> = results.iter().filter(|r| r.is_err()).collect();
    assert_eq!(errors.len(), 1, "{results:?}");
    assert_eq!(errors[0].as_ref().unwrap_err().offset, 40);
    assert!(results.last().unwrap().is_ok());
    assert_eq!(results.iter().filter(|r| r.is_ok()).count(), 2);
}

#[test]
fn truncated_frames_are_typed_errors_at_every_length() {
    let full = with_part_ii();
    for len in 0..full.len() {
        match decode_frame(&full[..len]) {
            Err(DecodeError::Truncated { .. }) => {}
            other => panic!("length {len}: {other:?}"),
        }
    }
}

#[test]
fn other_message_ids_are_named() {
    let mut spat = core_only();
    spat[1] = 0x13;
    assert_eq!(
        decode_frame(&spat).unwrap_err(),
        DecodeError::UnknownMessageId(19)
    );
    let err = frames(&spat).next().unwrap().unwrap_err();
    assert_eq!(err.error, DecodeError::UnknownMessageId(19));
}

#[test]
fn garbage_is_one_error_not_a_panic() {
    let garbage = b"this is not a BSM at all".to_vec();
    let results: Vec<_> = frames(&garbage).collect();
    assert_eq!(results.len(), 1);
    assert!(matches!(results[0], Err(ref e) if matches!(e.error, DecodeError::NoFrame(_))));
}

fn with_events(bits: usize) -> MessageFrame {
    let mut frame = decode_frame(&core_only()).unwrap().frame;
    let mut events = BitString::zeros(bits);
    events.set(0, true);
    events.set(bits - 1, true);
    frame.value.part_ii = Some(vec![PartIIContent::VehicleSafety(Box::new(
        VehicleSafetyExtensions {
            events: Some(events),
            ..Default::default()
        },
    ))]);
    frame
}

#[test]
fn fourteen_bit_event_flags_use_the_extension_form_and_round_trip() {
    let thirteen = encode_frame(&with_events(13)).unwrap();
    let fourteen = encode_frame(&with_events(14)).unwrap();
    // Decode both back.
    for (bytes, bits) in [(&thirteen, 13), (&fourteen, 14)] {
        let frame = decode_frame(bytes).unwrap().frame;
        assert_eq!(frame, with_events(bits));
    }
    // Built by hand from X.691: the BSM is the core-only BSM with the partII
    // bit set, a SEQUENCE OF count (0 = one entry, 3 bits), partII-Id 0
    // (6 bits) and the open type: 4 octets of VehicleSafetyExtensions =
    // preamble 0 1000, size-extension bit 1, length 14, the 14 bits, padding.
    let core_bits: String = core_only()[3..]
        .iter()
        .map(|b| format!("{b:08b}"))
        .collect();
    let core = &core_bits[3..3 + 290];
    let vse = format!("0{}{}{:08b}{}", "1000", "1", 14, "10000000000001");
    let vse = format!("{vse:0<32}");
    let bsm = format!("010{core}000000000{:08b}{vse}", 4);
    let bsm = format!("{bsm:0<width$}", width = bsm.len().div_ceil(8) * 8);
    let bsm_bytes: Vec<u8> = (0..bsm.len() / 8)
        .map(|i| u8::from_str_radix(&bsm[i * 8..i * 8 + 8], 2).unwrap())
        .collect();
    let mut expected = vec![0x00, 0x14, bsm_bytes.len() as u8];
    expected.extend(bsm_bytes);
    assert_eq!(hex::encode(&fourteen), hex::encode(&expected));
    assert_eq!(fourteen.len(), thirteen.len() + 1);
}

#[test]
fn values_outside_their_range_are_invalid_not_passed_on() {
    // Found by the fuzzer: 15 bits hold a heading of 32767, above 28800.
    let bytes = hex::decode(
        "00142500404080c100005ad2748035a400e90800000000008000ffffff0100000000000061ffffff",
    )
    .unwrap();
    match decode_frame(&bytes) {
        Err(DecodeError::Invalid { what, detail }) => {
            assert_eq!(what, "coreData.heading");
            assert!(detail.contains("32767"), "{detail}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_bitmap_of_more_than_64_additions_round_trips() {
    // Found by the fuzzer: the reader took a 129-entry bitmap (its length
    // in the long normally-small form) that the writer then refused.
    let mut frame = decode_frame(&core_only()).unwrap().frame;
    for count in [64, 65, 129, 300, 70_000] {
        let mut additions = vec![None; count];
        additions[count - 1] = Some(vec![0x5A]);
        frame.extension_additions = Some(additions);
        let bytes = encode_frame(&frame).unwrap();
        let back = decode_frame(&bytes).unwrap();
        assert_eq!(back.frame, frame, "{count}");
        assert_eq!(back.consumed, bytes.len(), "{count}");
    }
}
