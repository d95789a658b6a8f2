//! A classic CAN frame as the head unit produces it, independent of the
//! output (SocketCAN or a candump log).

/// A classic CAN 2.0 frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CanFrame {
    /// Identifier without flags (11 or 29 bits).
    pub id: u32,
    /// Whether the identifier is 29-bit.
    pub extended: bool,
    /// Data length 0..=8.
    pub len: u8,
    /// Data, the first `len` bytes used.
    pub data: [u8; 8],
}

impl CanFrame {
    /// The used data bytes.
    pub fn payload(&self) -> &[u8] {
        &self.data[..usize::from(self.len.min(8))]
    }
}
