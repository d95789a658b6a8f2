//! The TemporaryIDs reserved for virtual vehicles.
//!
//! A bridge sends every virtual vehicle's BSM under an id whose first byte
//! is one of [`VIRTUAL_ID_PREFIXES`] (`0x56` "V" to `0x59` "Y": 1/64 of the
//! id space, room for four bridges on one channel, each with its own
//! prefix). A bridge drops any received BSM in this range as a virtual
//! vehicle's (its own echo, or another bridge's), so a real car must never
//! be configured into it: the head unit refuses such a `temporary_id` at
//! start, and the bridge refuses an `id_prefix` outside it.

use std::ops::RangeInclusive;

/// First bytes of the TemporaryIDs reserved for virtual vehicles.
pub const VIRTUAL_ID_PREFIXES: RangeInclusive<u8> = 0x56..=0x59;

/// Whether `id` lies in the range reserved for virtual vehicles.
pub fn is_virtual_id(id: [u8; 4]) -> bool {
    VIRTUAL_ID_PREFIXES.contains(&id[0])
}

/// The reserved range as text, for error messages: `0x56000000..=0x59FFFFFF`.
pub fn virtual_id_range_text() -> String {
    format!(
        "0x{:02X}000000..=0x{:02X}FFFFFF",
        VIRTUAL_ID_PREFIXES.start(),
        VIRTUAL_ID_PREFIXES.end()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_range_is_its_four_prefixes_and_nothing_else() {
        assert!(is_virtual_id([0x56, 0, 0, 0]));
        assert!(is_virtual_id([0x59, 0xFF, 0xFF, 0xFF]));
        assert!(!is_virtual_id([0x55, 0xFF, 0xFF, 0xFF]));
        assert!(!is_virtual_id([0x5A, 0, 0, 0]));
        assert!(!is_virtual_id([0xCA, 0xFE, 0, 1]));
        assert_eq!(virtual_id_range_text(), "0x56000000..=0x59FFFFFF");
    }
}
