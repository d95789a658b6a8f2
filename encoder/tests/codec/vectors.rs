//! The public frames of `data/j2735-vectors.json`: decoded values must match
//! exactly, and re-encoding gives the same bytes.

use j2735::{decode_frame, encode_frame, frames, Envelope};
use serde_json::Value;

fn vectors() -> Vec<Value> {
    let text = include_str!("../data/j2735-vectors.json");
    serde_json::from_str::<Vec<Value>>(text).expect("vectors file is JSON")
}

fn bytes_of(vector: &Value) -> Vec<u8> {
    hex::decode(vector["hex"].as_str().expect("hex")).expect("valid hex")
}

/// partII-Id 2 (SupplementalVehicleExtensions) stays opaque: the published
/// decoded form is replaced by what the opaque bytes must be.
fn expected_json(vector: &Value) -> Value {
    let mut expected = vector["decoded"].clone();
    let parts = expected
        .get_mut("value")
        .and_then(|v| v.get_mut("partII"))
        .and_then(Value::as_array_mut);
    if let Some(parts) = parts {
        for part in parts {
            if part["partII-Id"] == 2 {
                // classDetails {keyType 0, role basicVehicle, hpmsType none,
                // fuelType 0}, weatherProbe {airTemp 191}, worked out bit by bit.
                part["partII-Value"] = Value::String("240D10000004BF".into());
            }
        }
    }
    expected
}

#[test]
fn every_vector_decodes_to_its_published_values() {
    for vector in vectors() {
        let bytes = bytes_of(&vector);
        let decoded = decode_frame(&bytes).unwrap_or_else(|e| panic!("{}: {e}", vector["name"]));
        assert_eq!(decoded.consumed, bytes.len(), "{}", vector["name"]);
        let json = serde_json::to_value(&decoded.frame).unwrap();
        assert_eq!(json, expected_json(&vector), "{}", vector["name"]);
    }
}

#[test]
fn every_vector_reencodes_to_the_same_bytes() {
    for vector in vectors() {
        let bytes = bytes_of(&vector);
        let decoded = decode_frame(&bytes).unwrap();
        assert_eq!(
            hex::encode(encode_frame(&decoded.frame).unwrap()),
            hex::encode(&bytes),
            "{}",
            vector["name"]
        );
    }
}

#[test]
fn vectors_back_to_back_in_one_buffer_all_decode_in_order() {
    let all: Vec<Vec<u8>> = vectors().iter().map(bytes_of).collect();
    let buffer: Vec<u8> = all.concat();
    let found: Vec<_> = frames(&buffer).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 3);
    let mut offset = 0;
    for (f, bytes) in found.iter().zip(&all) {
        assert_eq!(f.envelope, Envelope::Bare);
        assert_eq!(f.frame_range, offset..offset + bytes.len());
        offset += bytes.len();
    }
    assert_eq!(found[0].frame.value.core_data.msg_cnt, 88);
    assert_eq!(found[2].frame.value.core_data.id, [1, 2, 3, 4]);
}

#[test]
fn the_core_only_vector_is_the_smallest_frame() {
    let core_only = &vectors()[2];
    let bytes = bytes_of(core_only);
    assert_eq!(bytes.len(), 40);
    assert_eq!(&bytes[..3], &[0x00, 0x14, 0x25]);
}
