//! The codec's typed errors.

use thiserror::Error;

/// Why bytes could not be read as a J2735 frame.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// The buffer ended before the frame did.
    #[error("truncated frame: needs {needed} bytes, has {available}")]
    Truncated {
        /// Bytes the frame claims or needs.
        needed: usize,
        /// Bytes left in the buffer.
        available: usize,
    },
    /// An envelope (e.g. IEEE 1609.2 signed data: header info, signer,
    /// signature) ended before its declared structure did. The frame inside
    /// may be whole, but the record is damaged and is not passed on.
    #[error("truncated {envelope}: needs {needed} bytes, has {available}")]
    TruncatedEnvelope {
        /// What the envelope is.
        envelope: &'static str,
        /// Bytes the envelope needs.
        needed: usize,
        /// Bytes there are.
        available: usize,
    },
    /// A message id this codec does not decode (only BSM, 20, is known).
    #[error("unknown message id {0} (only 20, BasicSafetyMessage, is supported)")]
    UnknownMessageId(u16),
    /// A fragmented (>= 16 KiB) length determinant; no BSM is that large.
    #[error("fragmented length determinant at byte {offset} is not supported")]
    Fragmented {
        /// Byte offset of the determinant in the frame.
        offset: usize,
    },
    /// The UPER content of a field is not valid.
    #[error("invalid {what}: {detail}")]
    Invalid {
        /// The J2735 path of the field, e.g. `value` or `partII[0].partII-Value`.
        what: String,
        /// What the UPER reader said.
        detail: String,
    },
    /// No J2735 frame where one was expected (an unknown wrapper or garbage).
    #[error("no J2735 frame found: {0}")]
    NoFrame(String),
}

/// Why a value could not be written as a J2735 frame.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum EncodeError {
    /// A field's value lies outside its ASN.1 range.
    #[error("{field}: {value} out of range {min}..={max}")]
    OutOfRange {
        /// The J2735 path of the field, e.g. `coreData.speed`.
        field: String,
        /// The value given.
        value: i64,
        /// Lowest allowed value.
        min: i64,
        /// Highest allowed value.
        max: i64,
    },
    /// A SIZE constraint is not met (BIT STRING bits, SEQUENCE OF elements).
    #[error("{field}: size {size} not allowed ({allowed})")]
    Size {
        /// The J2735 path of the field.
        field: String,
        /// The size given.
        size: usize,
        /// The sizes the type allows.
        allowed: &'static str,
    },
    /// The UPER writer refused the value.
    #[error("{field}: {detail}")]
    Writer {
        /// The J2735 path of the value being written.
        field: String,
        /// What the UPER writer said.
        detail: String,
    },
}
