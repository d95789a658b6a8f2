//! What the air link did, for the stats and the rehearsal's summary.

use serde::Serialize;

/// Counts since the link was made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct AirCounters {
    /// Datagrams handed to the link.
    pub received: u64,
    /// Lost on the air (the loss model).
    pub lost: u64,
    /// Extra copies made.
    pub duplicated: u64,
    /// Sent ahead of frames that arrived before them.
    pub reordered: u64,
    /// Dropped because [`crate::MAX_IN_FLIGHT`] were already in flight.
    pub overflow: u64,
    /// Handed out by [`crate::AirLink::poll`].
    pub delivered: u64,
}
