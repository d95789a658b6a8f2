//! What can go wrong reading an ODE log. Offsets count bytes of the
//! uncompressed log (a `.gz` log's bytes after inflating).

use crate::error::ReadError;
use thiserror::Error;

/// A damaged stretch of an ODE log, or why none of it could be read.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum OdeError {
    /// A record whose header contradicts its layout. When the next good
    /// record was found, reading goes on from `resumed_at`.
    #[error(
        "record {record} at byte {offset}: {reason}{}",
        resumed_at.map(|at| format!("; skipped to the next record at byte {at}")).unwrap_or_else(|| "; no further record found".into())
    )]
    BadRecord {
        /// Number of the record, from 1 (a skipped stretch counts as one).
        record: usize,
        /// Where it starts.
        offset: u64,
        /// What is wrong with it.
        reason: String,
        /// Where the next good record starts, if one was found.
        resumed_at: Option<u64>,
    },
    /// The log ends inside a record.
    #[error("record {record} at byte {offset} is cut off: needs {needed} bytes, {available} left")]
    Truncated {
        /// Number of the record, from 1.
        record: usize,
        /// Where it starts.
        offset: u64,
        /// Bytes the record needs.
        needed: usize,
        /// Bytes the log still has.
        available: usize,
    },
    /// No layout reads the start of the log; why each one failed.
    #[error("no ODE log layout fits: {}", tried.iter().map(|(layout, why)| format!("{layout}: {why}")).collect::<Vec<_>>().join("; "))]
    NoLayout {
        /// Each layout tried, and why it did not fit.
        tried: Vec<(String, String)>,
    },
    /// Reading (or inflating) the log failed.
    #[error("reading at byte {offset}: {message}")]
    Io {
        /// Bytes read before the failure.
        offset: u64,
        /// What the reader said.
        message: String,
    },
}

impl From<OdeError> for ReadError {
    fn from(e: OdeError) -> ReadError {
        match e {
            OdeError::Truncated {
                offset,
                needed,
                available,
                ..
            } => ReadError::Truncated {
                offset: offset as usize,
                what: "ODE log record",
                needed,
                available,
            },
            OdeError::BadRecord { offset, .. } | OdeError::Io { offset, .. } => {
                ReadError::Corrupt {
                    offset: offset as usize,
                    reason: e.to_string(),
                }
            }
            OdeError::NoLayout { .. } => ReadError::Corrupt {
                offset: 0,
                reason: e.to_string(),
            },
        }
    }
}
