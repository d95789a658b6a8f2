//! OCTET STRING values as the JSON form writes them: upper-case hex.

use serde::{Deserialize, Deserializer, Serializer};

/// Serialises bytes as upper-case hex.
pub(crate) fn serialize<S: Serializer>(bytes: &[u8], serializer: S) -> Result<S::Ok, S::Error> {
    serializer.serialize_str(&hex::encode_upper(bytes))
}

/// Reads hex (either case) into bytes.
pub(crate) fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<u8>, D::Error> {
    let text = String::deserialize(deserializer)?;
    hex::decode(text.trim()).map_err(serde::de::Error::custom)
}

/// The same for the fixed four bytes of a TemporaryID.
pub(crate) mod four {
    use serde::{Deserialize, Deserializer, Serializer};

    /// Serialises the four bytes as eight upper-case hex digits.
    pub(crate) fn serialize<S: Serializer>(
        bytes: &[u8; 4],
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        super::serialize(bytes, serializer)
    }

    /// Reads exactly eight hex digits.
    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<[u8; 4], D::Error> {
        let text = String::deserialize(deserializer)?;
        let bytes = hex::decode(text.trim()).map_err(serde::de::Error::custom)?;
        <[u8; 4]>::try_from(bytes.as_slice()).map_err(|_| {
            serde::de::Error::custom(format!(
                "TemporaryID must be 4 bytes (8 hex digits), got {}",
                bytes.len()
            ))
        })
    }
}

/// An optional list of optional octet strings, each as hex or `null`.
pub(crate) mod optional_list {
    use crate::raw::ExtensionAdditions;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Serialises each entry as upper-case hex, or `null`.
    pub(crate) fn serialize<S: Serializer>(
        list: &Option<ExtensionAdditions>,
        serializer: S,
    ) -> Result<S::Ok, S::Error> {
        list.as_ref()
            .map(|entries| {
                entries
                    .iter()
                    .map(|e| e.as_deref().map(hex::encode_upper))
                    .collect::<Vec<_>>()
            })
            .serialize(serializer)
    }

    /// Reads each entry from hex (either case) or `null`.
    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Option<ExtensionAdditions>, D::Error> {
        let list = Option::<Vec<Option<String>>>::deserialize(deserializer)?;
        list.map(|entries| {
            entries
                .into_iter()
                .map(|e| {
                    e.map(|text| hex::decode(text.trim()).map_err(serde::de::Error::custom))
                        .transpose()
                })
                .collect()
        })
        .transpose()
    }
}
