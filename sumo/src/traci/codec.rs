//! TraCI byte codec: typed values, command framing and message framing.
//!
//! Pure functions over byte slices, no I/O. Everything is big-endian. A
//! message is an `i32` total length (including itself) followed by
//! commands; a command is `u8 len` + `u8 id` + content, or, when longer than
//! 255 bytes, `0x00` + `i32 len` + `u8 id` + content (the length always
//! counts the whole command, its length field included).

/// Type tags of typed TraCI values.
pub mod tag {
    /// Longitude/latitude position.
    pub const POSITION_LON_LAT: u8 = 0x00;
    /// Cartesian 2D position.
    pub const POSITION_2D: u8 = 0x01;
    /// Cartesian 3D position.
    pub const POSITION_3D: u8 = 0x03;
    /// Road position (edge id, offset, lane index).
    pub const POSITION_ROADMAP: u8 = 0x04;
    /// Polygon (list of 2D points).
    pub const POLYGON: u8 = 0x06;
    /// Unsigned byte.
    pub const UBYTE: u8 = 0x07;
    /// Signed byte.
    pub const BYTE: u8 = 0x08;
    /// 32-bit signed integer.
    pub const INTEGER: u8 = 0x09;
    /// 64-bit float.
    pub const DOUBLE: u8 = 0x0B;
    /// Latin-1 string with an `i32` length.
    pub const STRING: u8 = 0x0C;
    /// List of strings.
    pub const STRING_LIST: u8 = 0x0E;
    /// Compound of typed values.
    pub const COMPOUND: u8 = 0x0F;
    /// List of doubles.
    pub const DOUBLE_LIST: u8 = 0x10;
    /// RGBA colour.
    pub const COLOR: u8 = 0x11;
}

/// Why bytes could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CodecError {
    /// The bytes end before a value does.
    #[error("truncated: need {needed} more byte(s) at offset {offset}")]
    Truncated {
        /// Bytes still missing.
        needed: usize,
        /// Where the value starts.
        offset: usize,
    },
    /// A typed value carries another tag than the one expected.
    #[error("expected type tag 0x{expected:02x}, found 0x{found:02x} at offset {offset}")]
    UnexpectedType {
        /// The tag the reply should carry.
        expected: u8,
        /// The tag it carries.
        found: u8,
        /// Where the tag is.
        offset: usize,
    },
    /// A type tag this codec does not know.
    #[error("unknown type tag 0x{tag:02x} at offset {offset}")]
    UnknownType {
        /// The tag.
        tag: u8,
        /// Where it is.
        offset: usize,
    },
    /// A length field that is negative or points outside its frame.
    #[error("bad length {length} at offset {offset}")]
    BadLength {
        /// The length read.
        length: i64,
        /// Where it is.
        offset: usize,
    },
    /// A reply command other than the one expected.
    #[error("expected reply command 0x{expected:02x}, found 0x{found:02x}")]
    UnexpectedCommand {
        /// Expected command id.
        expected: u8,
        /// Command id found.
        found: u8,
    },
    /// The reply has bytes after its last expected command.
    #[error("{count} unexpected trailing byte(s) in reply")]
    TrailingBytes {
        /// How many.
        count: usize,
    },
}

/// A decoded typed value.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Unsigned byte.
    UByte(u8),
    /// Signed byte.
    Byte(i8),
    /// Integer.
    Int(i32),
    /// Double.
    Double(f64),
    /// String.
    String(String),
    /// String list.
    StringList(Vec<String>),
    /// Cartesian 2D position, metres.
    Position2D {
        /// x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
    },
    /// Cartesian 3D position, metres.
    Position3D {
        /// x, metres.
        x_m: f64,
        /// y, metres.
        y_m: f64,
        /// z, metres.
        z_m: f64,
    },
    /// Geographic position, degrees.
    LonLat {
        /// Longitude, degrees.
        lon_deg: f64,
        /// Latitude, degrees.
        lat_deg: f64,
    },
    /// Road position.
    RoadPosition {
        /// Edge id.
        edge: String,
        /// Offset along the edge, metres.
        pos_m: f64,
        /// Lane index.
        lane: u8,
    },
    /// Polygon points, metres.
    Polygon(Vec<(f64, f64)>),
    /// Double list.
    DoubleList(Vec<f64>),
    /// Colour RGBA.
    Color([u8; 4]),
    /// Compound.
    Compound(Vec<Value>),
}

/// Appends big-endian TraCI encodings to a byte vector.
#[derive(Debug, Default, Clone)]
pub struct Writer {
    buf: Vec<u8>,
}

impl Writer {
    /// An empty writer.
    pub fn new() -> Writer {
        Writer::default()
    }
    /// The bytes written so far.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
    /// Raw unsigned byte (no tag).
    pub fn u8(&mut self, v: u8) -> &mut Self {
        self.buf.push(v);
        self
    }
    /// Raw `i32` (no tag).
    pub fn i32(&mut self, v: i32) -> &mut Self {
        self.buf.extend_from_slice(&v.to_be_bytes());
        self
    }
    /// Raw `f64` (no tag).
    pub fn f64(&mut self, v: f64) -> &mut Self {
        self.buf.extend_from_slice(&v.to_be_bytes());
        self
    }
    /// Raw string: `i32` length + Latin-1 bytes. Characters beyond Latin-1
    /// become `?` (SUMO ids are ASCII in practice).
    pub fn string(&mut self, s: &str) -> &mut Self {
        let bytes: Vec<u8> = s
            .chars()
            .map(|c| u8::try_from(u32::from(c)).unwrap_or(b'?'))
            .collect();
        self.i32(len_i32(bytes.len()));
        self.buf.extend_from_slice(&bytes);
        self
    }
    /// Typed unsigned byte.
    pub fn typed_ubyte(&mut self, v: u8) -> &mut Self {
        self.u8(tag::UBYTE).u8(v)
    }
    /// Typed signed byte.
    pub fn typed_byte(&mut self, v: i8) -> &mut Self {
        self.u8(tag::BYTE).u8(v.to_be_bytes()[0])
    }
    /// Typed integer.
    pub fn typed_int(&mut self, v: i32) -> &mut Self {
        self.u8(tag::INTEGER).i32(v)
    }
    /// Typed double.
    pub fn typed_double(&mut self, v: f64) -> &mut Self {
        self.u8(tag::DOUBLE).f64(v)
    }
    /// Typed string.
    pub fn typed_string(&mut self, s: &str) -> &mut Self {
        self.u8(tag::STRING).string(s)
    }
    /// Compound header with `count` members.
    pub fn compound(&mut self, count: i32) -> &mut Self {
        self.u8(tag::COMPOUND).i32(count)
    }
    /// Typed 2D position.
    pub fn position_2d(&mut self, x_m: f64, y_m: f64) -> &mut Self {
        self.u8(tag::POSITION_2D).f64(x_m).f64(y_m)
    }
    /// Raw bytes.
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.buf.extend_from_slice(b);
        self
    }
}

fn len_i32(n: usize) -> i32 {
    // Lengths here are bounded by what we encode ourselves (ids, a few
    // commands); saturate rather than wrap if that ever stops holding.
    i32::try_from(n).unwrap_or(i32::MAX)
}

/// Reads big-endian TraCI encodings from a byte slice.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Reader<'a> {
        Reader { bytes, pos: 0 }
    }
    /// Current offset.
    pub fn offset(&self) -> usize {
        self.pos
    }
    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }
    /// Takes `n` raw bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], CodecError> {
        if self.remaining() < n {
            return Err(CodecError::Truncated {
                needed: n - self.remaining(),
                offset: self.pos,
            });
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], CodecError> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    /// Raw unsigned byte.
    pub fn u8(&mut self) -> Result<u8, CodecError> {
        Ok(self.array::<1>()?[0])
    }
    /// Raw `i32`.
    pub fn i32(&mut self) -> Result<i32, CodecError> {
        Ok(i32::from_be_bytes(self.array()?))
    }
    /// Raw `f64`.
    pub fn f64(&mut self) -> Result<f64, CodecError> {
        Ok(f64::from_be_bytes(self.array()?))
    }
    /// A non-negative `i32` count or length that fits in the remaining bytes
    /// at `min_item_bytes` each (guards allocations against garbage).
    fn count(&mut self, min_item_bytes: usize) -> Result<usize, CodecError> {
        let offset = self.pos;
        let n = self.i32()?;
        let bad = CodecError::BadLength {
            length: i64::from(n),
            offset,
        };
        let n = usize::try_from(n).map_err(|_| bad.clone())?;
        if n.saturating_mul(min_item_bytes) > self.remaining() {
            return Err(bad);
        }
        Ok(n)
    }
    /// Raw string (`i32` length + Latin-1).
    pub fn string(&mut self) -> Result<String, CodecError> {
        let n = self.count(1)?;
        Ok(self.take(n)?.iter().map(|&b| char::from(b)).collect())
    }
    /// Reads a type tag and checks it.
    pub fn expect_tag(&mut self, expected: u8) -> Result<(), CodecError> {
        let offset = self.pos;
        let found = self.u8()?;
        if found != expected {
            return Err(CodecError::UnexpectedType {
                expected,
                found,
                offset,
            });
        }
        Ok(())
    }
    /// Typed double.
    pub fn typed_double(&mut self) -> Result<f64, CodecError> {
        self.expect_tag(tag::DOUBLE)?;
        self.f64()
    }
    /// Typed integer.
    pub fn typed_int(&mut self) -> Result<i32, CodecError> {
        self.expect_tag(tag::INTEGER)?;
        self.i32()
    }
    /// Typed string.
    pub fn typed_string(&mut self) -> Result<String, CodecError> {
        self.expect_tag(tag::STRING)?;
        self.string()
    }
    /// Typed string list.
    pub fn typed_string_list(&mut self) -> Result<Vec<String>, CodecError> {
        self.expect_tag(tag::STRING_LIST)?;
        self.string_list()
    }
    fn string_list(&mut self) -> Result<Vec<String>, CodecError> {
        let n = self.count(4)?;
        (0..n).map(|_| self.string()).collect()
    }
    /// Any typed value.
    pub fn value(&mut self) -> Result<Value, CodecError> {
        let offset = self.pos;
        let t = self.u8()?;
        Ok(match t {
            tag::UBYTE => Value::UByte(self.u8()?),
            tag::BYTE => Value::Byte(i8::from_be_bytes(self.array()?)),
            tag::INTEGER => Value::Int(self.i32()?),
            tag::DOUBLE => Value::Double(self.f64()?),
            tag::STRING => Value::String(self.string()?),
            tag::STRING_LIST => Value::StringList(self.string_list()?),
            tag::POSITION_2D => Value::Position2D {
                x_m: self.f64()?,
                y_m: self.f64()?,
            },
            tag::POSITION_3D => Value::Position3D {
                x_m: self.f64()?,
                y_m: self.f64()?,
                z_m: self.f64()?,
            },
            tag::POSITION_LON_LAT => Value::LonLat {
                lon_deg: self.f64()?,
                lat_deg: self.f64()?,
            },
            tag::POSITION_ROADMAP => Value::RoadPosition {
                edge: self.string()?,
                pos_m: self.f64()?,
                lane: self.u8()?,
            },
            tag::POLYGON => {
                // One-byte count, or 0 then an i32 count for longer shapes.
                let mut n = usize::from(self.u8()?);
                if n == 0 {
                    n = self.count(16)?;
                }
                let mut pts = Vec::with_capacity(n.min(self.remaining() / 16));
                for _ in 0..n {
                    pts.push((self.f64()?, self.f64()?));
                }
                Value::Polygon(pts)
            }
            tag::DOUBLE_LIST => {
                let n = self.count(8)?;
                Value::DoubleList((0..n).map(|_| self.f64()).collect::<Result<_, _>>()?)
            }
            tag::COLOR => Value::Color(self.array()?),
            tag::COMPOUND => {
                let n = self.count(1)?;
                Value::Compound((0..n).map(|_| self.value()).collect::<Result<_, _>>()?)
            }
            tag => return Err(CodecError::UnknownType { tag, offset }),
        })
    }
}

/// One command of a message: its id and content (without the length/id
/// header).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Command {
    /// Command id.
    pub id: u8,
    /// Content after the id.
    pub content: Vec<u8>,
}

impl Command {
    /// Appends this command with its length header to `out`.
    pub fn encode_into(&self, out: &mut Vec<u8>) {
        let short_len = self.content.len() + 2;
        if let Ok(len) = u8::try_from(short_len) {
            out.push(len);
        } else {
            out.push(0);
            out.extend_from_slice(&len_i32(self.content.len() + 6).to_be_bytes());
        }
        out.push(self.id);
        out.extend_from_slice(&self.content);
    }
}

/// Encodes commands as one message with its total-length prefix.
pub fn encode_message(commands: &[Command]) -> Vec<u8> {
    let mut body = Vec::new();
    for c in commands {
        c.encode_into(&mut body);
    }
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&len_i32(body.len() + 4).to_be_bytes());
    out.extend_from_slice(&body);
    out
}

/// Total message length from its 4-byte prefix, validated (at least the
/// prefix itself).
pub fn message_length(prefix: [u8; 4]) -> Result<usize, CodecError> {
    let n = i32::from_be_bytes(prefix);
    match usize::try_from(n) {
        Ok(n) if n >= 4 => Ok(n),
        _ => Err(CodecError::BadLength {
            length: i64::from(n),
            offset: 0,
        }),
    }
}

/// Reads one framed command (length header, id, content) from `r`; returns
/// its id and a reader over exactly its content.
pub fn read_command<'a>(r: &mut Reader<'a>) -> Result<(u8, Reader<'a>), CodecError> {
    let offset = r.offset();
    let short = r.u8()?;
    let (total, header) = if short == 0 {
        let n = r.i32()?;
        let n = usize::try_from(n).map_err(|_| CodecError::BadLength {
            length: i64::from(n),
            offset,
        })?;
        (n, 5)
    } else {
        (usize::from(short), 1)
    };
    if total < header + 1 {
        return Err(CodecError::BadLength {
            length: total as i64,
            offset,
        });
    }
    let id = r.u8()?;
    let content = r.take(total - header - 1)?;
    Ok((id, Reader::new(content)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_command_frames_with_one_byte_length() {
        let c = Command {
            id: 0x02,
            content: 1.5f64.to_be_bytes().to_vec(),
        };
        let m = encode_message(std::slice::from_ref(&c));
        assert_eq!(m[..4], 14i32.to_be_bytes());
        assert_eq!(m[4], 10);
        assert_eq!(m[5], 0x02);
        let mut r = Reader::new(&m[4..]);
        let (id, mut content) = read_command(&mut r).unwrap();
        assert_eq!(id, 0x02);
        assert_eq!(content.f64().unwrap(), 1.5);
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn long_command_uses_extended_length() {
        let c = Command {
            id: 0xc4,
            content: vec![7; 300],
        };
        let mut out = Vec::new();
        c.encode_into(&mut out);
        assert_eq!(out[0], 0);
        assert_eq!(out[1..5], 306i32.to_be_bytes());
        assert_eq!(out[5], 0xc4);
        assert_eq!(out.len(), 306);
        let (id, content) = read_command(&mut Reader::new(&out)).unwrap();
        assert_eq!((id, content.remaining()), (0xc4, 300));
    }

    #[test]
    fn typed_values_round_trip() {
        let mut w = Writer::new();
        w.typed_double(-2.25)
            .typed_int(-7)
            .typed_string("flow.3")
            .position_2d(1.0, -2.0)
            .compound(2)
            .typed_ubyte(9)
            .typed_byte(-2);
        let bytes = w.into_bytes();
        let mut r = Reader::new(&bytes);
        assert_eq!(r.value().unwrap(), Value::Double(-2.25));
        assert_eq!(r.value().unwrap(), Value::Int(-7));
        assert_eq!(r.value().unwrap(), Value::String("flow.3".into()));
        assert_eq!(
            r.value().unwrap(),
            Value::Position2D {
                x_m: 1.0,
                y_m: -2.0
            }
        );
        assert_eq!(
            r.value().unwrap(),
            Value::Compound(vec![Value::UByte(9), Value::Byte(-2)])
        );
        assert_eq!(r.remaining(), 0);
    }

    #[test]
    fn string_list_and_latin1() {
        let mut w = Writer::new();
        w.u8(tag::STRING_LIST).i32(2).string("a").string("é");
        let bytes = w.into_bytes();
        assert_eq!(bytes.len(), 1 + 4 + 5 + 5);
        let v = Reader::new(&bytes).typed_string_list().unwrap();
        assert_eq!(v, vec!["a".to_string(), "é".to_string()]);
    }

    #[test]
    fn truncation_and_garbage_are_errors_not_panics() {
        let mut w = Writer::new();
        w.typed_string("vehicle");
        let bytes = w.into_bytes();
        for cut in 0..bytes.len() {
            assert!(Reader::new(&bytes[..cut]).value().is_err(), "cut {cut}");
        }
        // A huge string length must not allocate or panic.
        let garbage = [tag::STRING, 0x7f, 0xff, 0xff, 0xff, b'a'];
        assert!(matches!(
            Reader::new(&garbage).value(),
            Err(CodecError::BadLength { .. })
        ));
        let negative = [tag::STRING_LIST, 0xff, 0xff, 0xff, 0xff];
        assert!(Reader::new(&negative).value().is_err());
        assert!(matches!(
            Reader::new(&[0x42]).value(),
            Err(CodecError::UnknownType { tag: 0x42, .. })
        ));
        assert!(Reader::new(&[tag::INTEGER, 1]).typed_double().is_err());
        assert!(message_length([0, 0, 0, 3]).is_err());
        assert!(read_command(&mut Reader::new(&[1, 2])).is_err());
        assert!(read_command(&mut Reader::new(&[0, 0, 0, 0, 2, 9])).is_err());
    }

    #[test]
    fn polygon_short_and_long_counts() {
        let mut w = Writer::new();
        w.u8(tag::POLYGON).u8(1).f64(1.0).f64(2.0);
        w.u8(tag::POLYGON).u8(0).i32(1).f64(3.0).f64(4.0);
        let b = w.into_bytes();
        let mut r = Reader::new(&b);
        assert_eq!(r.value().unwrap(), Value::Polygon(vec![(1.0, 2.0)]));
        assert_eq!(r.value().unwrap(), Value::Polygon(vec![(3.0, 4.0)]));
    }
}
