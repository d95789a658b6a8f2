//! A signal packer driven by a parsed DBC file: the `can-dbc` crate reads the
//! file; this turns each message's signal layout (start bit, size, byte
//! order, sign, factor, offset, range) into a codec, so that no frame is
//! packed by hand-written shifts.

use super::CanFrame;
use can_dbc::{ByteOrder, Dbc, MessageId, NumericValue, ValueType};

/// Why a DBC or a value could not be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DbcError {
    /// The DBC text did not parse.
    #[error("DBC does not parse: {0}")]
    Parse(String),
    /// A signal's layout does not fit a classic 8-byte frame.
    #[error("signal {signal} of {message}: {what}")]
    Layout {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
        /// What is wrong.
        what: &'static str,
    },
    /// No message of that name.
    #[error("no message {0} in the DBC")]
    NoMessage(String),
    /// No signal of that name in the message.
    #[error("no signal {signal} in message {message}")]
    NoSignal {
        /// Message name.
        message: String,
        /// Signal name.
        signal: String,
    },
}

/// One signal's layout and scaling.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalCodec {
    /// Signal name.
    pub name: String,
    start_bit: u32,
    size: u32,
    little_endian: bool,
    signed: bool,
    factor: f64,
    offset: f64,
    min: f64,
    max: f64,
}

fn numeric(v: &NumericValue) -> f64 {
    match *v {
        NumericValue::Uint(u) => u as f64,
        NumericValue::Int(i) => i as f64,
        NumericValue::Double(d) => d,
    }
}

impl SignalCodec {
    /// Bit positions (0 = LSB of byte 0) from the signal's LSB upwards.
    fn bit_positions(&self) -> impl Iterator<Item = u32> + '_ {
        let mut motorola = self.start_bit;
        let mut msb_first = Vec::with_capacity(self.size as usize);
        if !self.little_endian {
            // Motorola: the start bit is the MSB; walk the DBC "sawtooth".
            for _ in 0..self.size {
                msb_first.push(motorola);
                motorola = if motorola.is_multiple_of(8) {
                    motorola + 15
                } else {
                    motorola - 1
                };
            }
        }
        (0..self.size).map(move |i| {
            if self.little_endian {
                self.start_bit + i
            } else {
                msb_first[(self.size - 1 - i) as usize]
            }
        })
    }

    /// The raw integer (two's complement for signed signals, in `size`
    /// bits) of a physical value, clamped to the DBC range and to what the
    /// bits hold; the flag tells whether clamping happened. NaN packs as 0.
    pub fn raw_of(&self, physical: f64) -> (u64, bool) {
        if physical.is_nan() {
            return (0, true);
        }
        let ranged = if self.min < self.max {
            physical.clamp(self.min, self.max)
        } else {
            physical
        };
        let mut clamped = ranged != physical;
        let scaled = ((ranged - self.offset) / self.factor).round();
        let (lo, hi) = if self.signed {
            (
                -(2f64.powi(self.size as i32 - 1)),
                2f64.powi(self.size as i32 - 1) - 1.0,
            )
        } else {
            (0.0, 2f64.powi(self.size as i32) - 1.0)
        };
        if scaled < lo || scaled > hi {
            clamped = true;
        }
        let value = scaled.clamp(lo, hi) as i64;
        let mask = if self.size >= 64 {
            u64::MAX
        } else {
            (1u64 << self.size) - 1
        };
        ((value as u64) & mask, clamped)
    }

    /// The physical value of a raw integer.
    pub fn physical_of(&self, raw: u64) -> f64 {
        // i128: a 64-bit signal's two's complement does not fit i64 maths.
        let value = if self.signed && raw & (1u64 << (self.size - 1)) != 0 {
            i128::from(raw) - (1i128 << self.size)
        } else {
            i128::from(raw)
        };
        value as f64 * self.factor + self.offset
    }

    /// Writes `raw` into the frame data.
    pub fn insert(&self, data: &mut [u8; 8], raw: u64) {
        for (i, pos) in self.bit_positions().enumerate() {
            let (byte, bit) = ((pos / 8) as usize, pos % 8);
            if (raw >> i) & 1 == 1 {
                data[byte] |= 1 << bit;
            } else {
                data[byte] &= !(1 << bit);
            }
        }
    }

    /// Reads the raw integer from the frame data.
    pub fn extract(&self, data: &[u8; 8]) -> u64 {
        self.bit_positions()
            .enumerate()
            .fold(0u64, |acc, (i, pos)| {
                let (byte, bit) = ((pos / 8) as usize, pos % 8);
                acc | (u64::from((data[byte] >> bit) & 1) << i)
            })
    }
}

/// One message's codec.
#[derive(Debug, Clone, PartialEq)]
pub struct MessageCodec {
    /// Message name.
    pub name: String,
    /// CAN identifier without flags.
    pub id: u32,
    /// 29-bit identifier.
    pub extended: bool,
    /// Data length.
    pub len: u8,
    /// Its signals, in DBC order.
    pub signals: Vec<SignalCodec>,
}

impl MessageCodec {
    /// The index of a signal, for packing without name look-ups per frame.
    pub fn signal_index(&self, name: &str) -> Result<usize, DbcError> {
        self.signals
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| DbcError::NoSignal {
                message: self.name.clone(),
                signal: name.to_string(),
            })
    }

    /// An all-zero frame of this message.
    pub fn empty_frame(&self) -> CanFrame {
        CanFrame {
            id: self.id,
            extended: self.extended,
            len: self.len,
            data: [0; 8],
        }
    }

    /// Packs a physical value into `frame`; returns whether it was clamped.
    pub fn set(&self, frame: &mut CanFrame, index: usize, physical: f64) -> bool {
        let Some(s) = self.signals.get(index) else {
            return true;
        };
        let (raw, clamped) = s.raw_of(physical);
        s.insert(&mut frame.data, raw);
        clamped
    }

    /// Every signal's physical value in `frame`.
    pub fn decode(&self, frame: &CanFrame) -> Vec<(String, f64)> {
        self.signals
            .iter()
            .map(|s| (s.name.clone(), s.physical_of(s.extract(&frame.data))))
            .collect()
    }
}

/// The messages of a DBC file.
#[derive(Debug, Clone, PartialEq)]
pub struct Database {
    messages: Vec<MessageCodec>,
}

impl Database {
    /// Parses DBC text and checks every signal fits its frame.
    pub fn parse(text: &str) -> Result<Database, DbcError> {
        let dbc = Dbc::try_from(text).map_err(|e| DbcError::Parse(format!("{e:?}")))?;
        let mut messages = Vec::new();
        for m in &dbc.messages {
            let (id, extended) = match m.id {
                MessageId::Standard(id) => (u32::from(id), false),
                MessageId::Extended(id) => (id, true),
            };
            let len = u8::try_from(m.size).ok().filter(|l| *l <= 8);
            let mut signals = Vec::new();
            for s in &m.signals {
                let layout = |what| DbcError::Layout {
                    message: m.name.clone(),
                    signal: s.name.clone(),
                    what,
                };
                let Some(len) = len else {
                    return Err(layout("message longer than 8 bytes"));
                };
                if s.size == 0 || s.size > 64 {
                    return Err(layout("size must be 1..=64 bits"));
                }
                if s.factor == 0.0 || !s.factor.is_finite() {
                    return Err(layout("factor must be finite and non-zero"));
                }
                let codec = SignalCodec {
                    name: s.name.clone(),
                    start_bit: u32::try_from(s.start_bit).map_err(|_| layout("start bit"))?,
                    size: s.size as u32,
                    little_endian: s.byte_order == ByteOrder::LittleEndian,
                    signed: s.value_type == ValueType::Signed,
                    factor: s.factor,
                    offset: s.offset,
                    min: numeric(&s.min),
                    max: numeric(&s.max),
                };
                let limit = u32::from(len) * 8;
                if codec.bit_positions().any(|p| p >= limit) {
                    return Err(layout("bits outside the frame"));
                }
                signals.push(codec);
            }
            messages.push(MessageCodec {
                name: m.name.clone(),
                id,
                extended,
                len: len.unwrap_or(8),
                signals,
            });
        }
        Ok(Database { messages })
    }

    /// The message called `name`.
    pub fn message(&self, name: &str) -> Result<&MessageCodec, DbcError> {
        self.messages
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| DbcError::NoMessage(name.to_string()))
    }

    /// The message with identifier `id`.
    pub fn message_by_id(&self, id: u32) -> Option<&MessageCodec> {
        self.messages.iter().find(|m| m.id == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"VERSION ""

NS_ :

BS_:

BU_: A B

BO_ 100 Mixed: 8 A
 SG_ Intel : 4|12@1- (0.5,-10) [-1000|1000] "" B
 SG_ Motorola : 23|12@0+ (1,0) [0|4095] "" B
"#;

    #[test]
    fn both_byte_orders_round_trip_and_land_where_the_dbc_says() {
        let db = Database::parse(SAMPLE).unwrap();
        let m = db.message("Mixed").unwrap();
        let mut f = m.empty_frame();
        let intel = m.signal_index("Intel").unwrap();
        let moto = m.signal_index("Motorola").unwrap();
        assert!(!m.set(&mut f, intel, -20.5)); // raw -21 = 0xFEB in 12 bits
        assert!(!m.set(&mut f, moto, 0xABC as f64));
        // Intel: 12 bits from bit 4: byte0 high nibble = 0xB, byte1 = 0xFE.
        assert_eq!(f.data[0], 0xB0);
        assert_eq!(f.data[1], 0xFE);
        // Motorola: MSB at bit 23 (byte 2 bit 7): byte2 = 0xAB, byte3 high nibble = 0xC.
        assert_eq!(f.data[2], 0xAB);
        assert_eq!(f.data[3], 0xC0);
        let values = m.decode(&f);
        assert_eq!(values[0], ("Intel".to_string(), -20.5));
        assert_eq!(values[1], ("Motorola".to_string(), 2748.0));
    }

    #[test]
    fn out_of_range_values_clamp_instead_of_wrapping() {
        let db = Database::parse(SAMPLE).unwrap();
        let m = db.message("Mixed").unwrap();
        let mut f = m.empty_frame();
        assert!(m.set(&mut f, 1, 1e9));
        assert_eq!(m.decode(&f)[1].1, 4095.0);
        assert!(m.set(&mut f, 1, f64::NAN));
        assert_eq!(m.decode(&f)[1].1, 0.0);
    }

    #[test]
    fn wide_signed_signals_do_not_overflow() {
        let text = SAMPLE.replace(
            " SG_ Motorola : 23|12@0+ (1,0) [0|4095] \"\" B\n",
            " SG_ Wide : 0|64@1- (1,0) [0|0] \"\" B\n",
        );
        let db = Database::parse(&text).unwrap();
        let m = db.message("Mixed").unwrap();
        let wide = &m.signals[m.signal_index("Wide").unwrap()];
        assert_eq!(wide.physical_of(u64::MAX), -1.0);
        assert_eq!(wide.physical_of(1 << 62), 2f64.powi(62));
    }

    #[test]
    fn garbage_is_an_error() {
        assert!(matches!(
            Database::parse("BO_ nonsense"),
            Err(DbcError::Parse(_))
        ));
    }
}
