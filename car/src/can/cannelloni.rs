//! CAN over UDP in cannelloni's format (version 2), so the head unit's
//! frames can reach a CAN bus on another machine (`cannelloni -R HOST` on
//! the far side puts them on its vcan/can interface) or a car model.
//!
//! A datagram: version (2), op code (0 = data), sequence number, frame
//! count (u16, big-endian); then per frame the identifier (u32 big-endian,
//! bit 31 = 29-bit identifier, bit 30 = remote request), the length, the
//! data bytes.

use super::CanFrame;

/// The format's version byte.
pub const VERSION: u8 = 2;
/// The op code of a data packet.
pub const OP_DATA: u8 = 0;
const EFF_FLAG: u32 = 0x8000_0000;
const RTR_FLAG: u32 = 0x4000_0000;
const ERR_FLAG: u32 = 0x2000_0000;
const FD_FLAG: u8 = 0x80;

/// Why a datagram holds no frames.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CannelloniError {
    /// Shorter than its header or its frames say.
    #[error("cannelloni datagram cut short at byte {0}")]
    Short(usize),
    /// Another version or op code.
    #[error("not a cannelloni v2 data packet (version {version}, op code {op})")]
    NotData {
        /// Version byte.
        version: u8,
        /// Op code byte.
        op: u8,
    },
    /// A classic frame longer than 8 bytes, or a CAN FD frame.
    #[error("frame {0}: not a classic CAN frame")]
    NotClassic(usize),
}

/// One datagram holding `frames`, numbered `seq`.
pub fn encode(seq: u8, frames: &[CanFrame]) -> Vec<u8> {
    let mut out = Vec::with_capacity(5 + frames.len() * 13);
    out.extend_from_slice(&[VERSION, OP_DATA, seq]);
    out.extend_from_slice(&(frames.len() as u16).to_be_bytes());
    for f in frames {
        let id = if f.extended { f.id | EFF_FLAG } else { f.id };
        out.extend_from_slice(&id.to_be_bytes());
        out.push(f.len.min(8));
        out.extend_from_slice(f.payload());
    }
    out
}

/// The frames of one datagram. Remote requests and error frames carry no
/// command and are skipped.
pub fn decode(bytes: &[u8]) -> Result<Vec<CanFrame>, CannelloniError> {
    if bytes.len() < 5 {
        return Err(CannelloniError::Short(bytes.len()));
    }
    if bytes[0] != VERSION || bytes[1] != OP_DATA {
        return Err(CannelloniError::NotData {
            version: bytes[0],
            op: bytes[1],
        });
    }
    let count = usize::from(u16::from_be_bytes([bytes[3], bytes[4]]));
    let mut at = 5;
    let mut out = Vec::with_capacity(count.min(64));
    for k in 0..count {
        let head = bytes
            .get(at..at + 5)
            .ok_or(CannelloniError::Short(bytes.len()))?;
        let id = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        let len = head[4];
        at += 5;
        if len & FD_FLAG != 0 || len > 8 {
            return Err(CannelloniError::NotClassic(k));
        }
        if id & RTR_FLAG != 0 {
            continue;
        }
        let data = bytes
            .get(at..at + usize::from(len))
            .ok_or(CannelloniError::Short(bytes.len()))?;
        at += usize::from(len);
        if id & ERR_FLAG != 0 {
            continue;
        }
        let mut frame = CanFrame {
            id: id & 0x1FFF_FFFF,
            extended: id & EFF_FLAG != 0,
            len,
            data: [0; 8],
        };
        frame.data[..data.len()].copy_from_slice(data);
        out.push(frame);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(id: u32, extended: bool, payload: &[u8]) -> CanFrame {
        let mut data = [0; 8];
        data[..payload.len()].copy_from_slice(payload);
        CanFrame {
            id,
            extended,
            len: payload.len() as u8,
            data,
        }
    }

    #[test]
    fn frames_round_trip() {
        let frames = [
            frame(0x2F0, false, &[1, 2, 3, 4, 5, 6, 7, 8]),
            frame(0x18DA_F110, true, &[0xAA]),
            frame(0x7FF, false, &[]),
        ];
        let bytes = encode(9, &frames);
        assert_eq!(&bytes[..5], &[2, 0, 9, 0, 3]);
        assert_eq!(&bytes[5..10], &[0, 0, 0x02, 0xF0, 8]);
        assert_eq!(decode(&bytes).unwrap(), frames);
    }

    #[test]
    fn bad_datagrams_are_errors() {
        assert_eq!(decode(&[2, 0]), Err(CannelloniError::Short(2)));
        assert!(matches!(
            decode(&[1, 0, 0, 0, 0]),
            Err(CannelloniError::NotData { .. })
        ));
        let mut cut = encode(0, &[frame(1, false, &[1, 2, 3])]);
        cut.pop();
        assert!(matches!(decode(&cut), Err(CannelloniError::Short(_))));
        let fd = [2, 0, 0, 0, 1, 0, 0, 0, 1, 0x80 | 8];
        assert_eq!(decode(&fd), Err(CannelloniError::NotClassic(0)));
    }
}
