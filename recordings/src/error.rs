//! What can go wrong reading a recording.

use thiserror::Error;

/// Something wrong in a recording. Damage to the file's structure
/// ([`Truncated`](ReadError::Truncated), [`Corrupt`](ReadError::Corrupt),
/// [`Io`](ReadError::Io), [`UnsupportedLinkType`](ReadError::UnsupportedLinkType))
/// ends the reading: the good records before it, then the error. A bad
/// record inside a sound file ([`BadLine`](ReadError::BadLine),
/// [`Snapped`](ReadError::Snapped)) is reported and the reading goes on;
/// see [`ReadError::is_fatal`].
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum ReadError {
    /// The file ends inside a record.
    #[error("truncated at byte {offset}: {what} needs {needed} bytes, {available} left")]
    Truncated {
        /// Where the incomplete record starts.
        offset: usize,
        /// Which structure was cut off.
        what: &'static str,
        /// Bytes the structure needs.
        needed: usize,
        /// Bytes the file still has.
        available: usize,
    },
    /// A record whose fields contradict themselves.
    #[error("corrupt at byte {offset}: {reason}")]
    Corrupt {
        /// Where the bad record starts.
        offset: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A text line that is not a record; the lines after it are still read.
    #[error("line {line}: {reason}")]
    BadLine {
        /// Line number, from 1.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A record of a JSON stream that is JSON but not a record we read;
    /// the records after it are still read.
    #[error("record {record}: {reason}")]
    BadRecord {
        /// Record number, from 1.
        record: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A captured packet cut by the capture's snap length before the end of
    /// the datagram it carries; the packets after it are still read.
    #[error(
        "packet {packet}: cut by the snap length, {captured} of {original} bytes captured, \
         the datagram is incomplete"
    )]
    Snapped {
        /// Packet number in the capture, from 1 (as tshark numbers frames).
        packet: usize,
        /// Bytes in the file.
        captured: usize,
        /// Bytes on the wire.
        original: usize,
    },
    /// A frame in a raw binary file that does not decode; the search goes
    /// on after it.
    #[error("bad frame at byte {offset}: {reason}")]
    BadFrame {
        /// Where the frame starts in the file.
        offset: usize,
        /// Why it does not decode.
        reason: String,
    },
    /// Bytes of a raw binary file in which no frame was found, summed over
    /// the whole file (one error, after the frames).
    #[error("{bytes} bytes skipped in {runs} run(s): no J2735 frame found in them")]
    Skipped {
        /// Bytes not part of any frame.
        bytes: usize,
        /// Stretches of such bytes.
        runs: usize,
    },
    /// Reading the input failed.
    #[error("read error at byte {offset}: {reason}")]
    Io {
        /// How far the reading got.
        offset: usize,
        /// The operating system's message.
        reason: String,
    },
    /// A link type we do not parse.
    #[error("unsupported link type {0}")]
    UnsupportedLinkType(u32),
}

impl ReadError {
    /// Whether the reading stops after this error (the file's structure is
    /// lost) rather than going on with the next record.
    pub fn is_fatal(&self) -> bool {
        !matches!(
            self,
            ReadError::BadLine { .. }
                | ReadError::BadRecord { .. }
                | ReadError::Snapped { .. }
                | ReadError::BadFrame { .. }
                | ReadError::Skipped { .. }
        )
    }
}
