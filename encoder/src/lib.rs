//! SAE J2735 BasicSafetyMessage codec for vrbridge.
//!
//! - [`raw`]: every field as its wire integer, named as J2735 names it; the
//!   JSON form of `vrbridge decode` / `encode`; exact round trips.
//! - [`Bsm`]: the same message in SI units, "unavailable" as `None`.
//! - [`VrTag`]: the coordination data packed into elev / size (DESIGN.md).
//! - [`is_virtual_id`]: the TemporaryIDs reserved for virtual vehicles.
//! - [`frames`]: every frame in a buffer, bare or in 1609.2 / WSMP envelopes.
//!
//! UPER comes from the project's own ASN.1 (`asn/j2735-bsm.asn`), compiled by
//! asn1rs at build time; the MessageFrame around it is read by hand (see
//! [`frame`](crate::decode_frame)) so that unknown extensions are skipped.

#![warn(missing_docs)]

mod bit_string;
mod bsm;
mod envelope;
mod error;
mod frame;
mod generated;
mod hex_bytes;
pub mod raw;
mod sec_mark;
mod uper;
mod virtual_id;
mod vr_tag;

pub use bit_string::BitString;
pub use bsm::{Bsm, PositionAccuracy};
pub use envelope::{
    frames, wrap_ieee1609_unsecured, wrap_wsmp, Envelope, Found, FrameError, Frames, PSID_BSM,
};
pub use error::{DecodeError, EncodeError};
pub use frame::{decode_frame, encode_frame, DecodedFrame};
pub use sec_mark::{resolve_sec_mark, sec_mark_of};
pub use virtual_id::{is_virtual_id, virtual_id_range_text, VIRTUAL_ID_PREFIXES};
pub use vr_tag::{VrClamps, VrTag};
