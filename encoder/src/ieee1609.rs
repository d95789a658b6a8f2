//! IEEE 1609.2 (2016) Ieee1609Dot2Data in COER (X.696), read far enough to
//! find the MessageFrame inside and where the record ends: unsecured data,
//! and signed data with its header info, signer (digest, certificates or
//! self) and signature. Signatures are not checked. Records sit back to back
//! in streams and logs, so every part is walked by its declared length:
//! whatever follows the signature is the next record.

use crate::error::DecodeError;
use std::ops::Range;

/// IEEE 1609.2 protocol version.
pub(crate) const VERSION: u8 = 0x03;
/// Ieee1609Dot2Content choice tags in COER.
pub(crate) const CONTENT_UNSECURED: u8 = 0x80;
pub(crate) const CONTENT_SIGNED: u8 = 0x81;

/// A read ran past the end of the bytes, or met a value this reader refuses.
#[derive(Debug)]
enum Stop {
    Short { needed: usize },
    Invalid(String),
}

type Step<T> = Result<T, Stop>;

/// A parsed Ieee1609Dot2Data.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Parsed {
    /// Whether a SignedData was around the unsecured data.
    pub signed: bool,
    /// The unsecured data's octets (the MessageFrame).
    pub payload: Range<usize>,
    /// Where the record ends.
    pub end: usize,
}

/// Parses the Ieee1609Dot2Data at the front of `bytes`.
pub(crate) fn parse(bytes: &[u8]) -> Result<Parsed, DecodeError> {
    let mut c = Coer {
        bytes,
        at: 0,
        signed_at: None,
        depth: 0,
    };
    match c.data() {
        Ok((signed, payload)) => match payload {
            Some(payload) => Ok(Parsed {
                signed,
                payload,
                end: c.at,
            }),
            None => Err(DecodeError::NoFrame(
                "IEEE 1609.2 signed data carries only a hash of external data".into(),
            )),
        },
        Err(Stop::Short { needed }) => Err(if c.signed_at.is_some() {
            DecodeError::TruncatedEnvelope {
                envelope: "IEEE 1609.2 signed data",
                needed,
                available: bytes.len(),
            }
        } else {
            DecodeError::Truncated {
                needed,
                available: bytes.len(),
            }
        }),
        Err(Stop::Invalid(detail)) => Err(DecodeError::Invalid {
            what: "IEEE 1609.2 data".into(),
            detail,
        }),
    }
}

struct Coer<'a> {
    bytes: &'a [u8],
    at: usize,
    /// Set once a SignedData has begun: a short read after it is a
    /// truncated signed record, not a truncated frame.
    signed_at: Option<usize>,
    /// How many Ieee1609Dot2Data are open around the one being read.
    depth: usize,
}

/// Signed data inside signed data is allowed, but a datagram of nothing
/// but nested headers must not recurse thousands deep.
const MAX_NESTING: usize = 4;

impl Coer<'_> {
    fn take(&mut self, count: usize) -> Step<Range<usize>> {
        let end = self
            .at
            .checked_add(count)
            .ok_or(Stop::Short { needed: usize::MAX })?;
        if end > self.bytes.len() {
            return Err(Stop::Short { needed: end });
        }
        let range = self.at..end;
        self.at = end;
        Ok(range)
    }

    fn byte(&mut self) -> Step<u8> {
        let range = self.take(1)?;
        Ok(self.bytes[range.start])
    }

    /// X.696 8.6: a length determinant, short (< 128) or long form.
    fn length(&mut self) -> Step<usize> {
        let first = self.byte()?;
        if first < 0x80 {
            return Ok(usize::from(first));
        }
        let count = usize::from(first & 0x7F);
        if count == 0 || count > 4 {
            return Err(Stop::Invalid(format!("{count}-octet length determinant")));
        }
        let digits = self.take(count)?;
        Ok(self.bytes[digits]
            .iter()
            .fold(0usize, |acc, &b| (acc << 8) | usize::from(b)))
    }

    /// An OCTET STRING without a fixed size, or an open type.
    fn skip_counted(&mut self) -> Step<()> {
        let len = self.length()?;
        self.take(len).map(drop)
    }

    /// A SEQUENCE OF's quantity (X.696 8.6 with a length-prefixed integer).
    fn quantity(&mut self) -> Step<usize> {
        let len = self.length()?;
        if len > 4 {
            return Err(Stop::Invalid(format!("{len}-octet SEQUENCE OF quantity")));
        }
        let digits = self.take(len)?;
        Ok(self.bytes[digits]
            .iter()
            .fold(0usize, |acc, &b| (acc << 8) | usize::from(b)))
    }

    /// A choice tag (context class; small tag numbers only, as 1609.2 uses).
    fn tag(&mut self) -> Step<u8> {
        let tag = self.byte()?;
        if tag & 0xC0 != 0x80 || tag & 0x3F == 0x3F {
            return Err(Stop::Invalid(format!("choice tag {tag:#04x}")));
        }
        Ok(tag & 0x3F)
    }

    /// X.696 16.4: the extension additions of a SEQUENCE whose extension
    /// bit was set: a presence bitmap (a BIT STRING with its length), then
    /// each present addition as an open type.
    fn skip_extension_additions(&mut self) -> Step<()> {
        let len = self.length()?;
        if len == 0 {
            return Err(Stop::Invalid("empty extension bitmap".into()));
        }
        let bitmap = self.take(len)?;
        let unused = u32::from(self.bytes[bitmap.start]);
        let bits = &self.bytes[bitmap.start + 1..bitmap.end];
        let mut present = bits.iter().map(|b| b.count_ones()).sum::<u32>();
        if let Some(&last) = bits.last() {
            present -= (last & ((1u16 << unused.min(8)) - 1) as u8).count_ones();
        }
        for _ in 0..present {
            self.skip_counted()?;
        }
        Ok(())
    }

    /// A CHOICE alternative after the extension marker: an open type.
    fn skip_extension_alternative(&mut self, tag: u8, root: u8, what: &str) -> Step<()> {
        if tag < root {
            return Err(Stop::Invalid(format!("{what} tag {tag} not handled")));
        }
        self.skip_counted()
    }

    /// Ieee1609Dot2Data: `(signed, unsecured payload)`; `None` when signed
    /// data carries only an external-data hash.
    fn data(&mut self) -> Step<(bool, Option<Range<usize>>)> {
        let version = self.byte()?;
        if version != VERSION {
            return Err(Stop::Invalid(format!("protocol version {version}")));
        }
        match self.byte()? {
            CONTENT_UNSECURED => {
                let len = self.length()?;
                Ok((false, Some(self.take(len)?)))
            }
            CONTENT_SIGNED => {
                if self.depth >= MAX_NESTING {
                    return Err(Stop::Invalid(format!(
                        "signed data nested over {MAX_NESTING} deep"
                    )));
                }
                self.signed_at.get_or_insert(self.at);
                self.depth += 1;
                let payload = self.signed_data()?;
                self.depth -= 1;
                Ok((true, payload))
            }
            0x82 => Err(Stop::Invalid("encrypted data is not read".into())),
            other => Err(Stop::Invalid(format!("content tag {other:#04x}"))),
        }
    }

    /// SignedData { hashId, tbsData { payload, headerInfo }, signer, signature }.
    fn signed_data(&mut self) -> Step<Option<Range<usize>>> {
        self.byte()?; // hashId: sha256, sha384 or sm3, one octet
                      // SignedDataPayload { data OPTIONAL, extDataHash OPTIONAL, ... }
        let preamble = self.byte()?;
        let mut payload = None;
        if preamble & 0x40 != 0 {
            payload = self.data()?.1;
        }
        if preamble & 0x20 != 0 {
            let tag = self.tag()?;
            match tag {
                0 => self.take(32).map(drop)?,
                _ => self.skip_extension_alternative(tag, 1, "HashedData")?,
            }
        }
        if preamble & 0x80 != 0 {
            self.skip_extension_additions()?;
        }
        self.header_info()?;
        self.signer()?;
        self.signature()?;
        Ok(payload)
    }

    /// HeaderInfo: psid, then six optional parts, then extension additions.
    fn header_info(&mut self) -> Step<()> {
        let preamble = self.byte()?;
        self.skip_counted()?; // psid
        if preamble & 0x40 != 0 {
            self.take(8)?; // generationTime
        }
        if preamble & 0x20 != 0 {
            self.take(8)?; // expiryTime
        }
        if preamble & 0x10 != 0 {
            self.take(10)?; // generationLocation: lat, long, elevation
        }
        if preamble & 0x08 != 0 {
            self.take(3)?; // p2pcdLearningRequest
        }
        if preamble & 0x04 != 0 {
            // MissingCrlIdentifier { cracaId, crlSeries, ... }
            let ext = self.byte()?;
            self.take(5)?;
            if ext & 0x80 != 0 {
                self.skip_extension_additions()?;
            }
        }
        if preamble & 0x02 != 0 {
            match self.tag()? {
                0 => self.public_encryption_key()?,
                1 => match self.tag()? {
                    0 => self.take(16).map(drop)?, // aes128Ccm
                    tag => self.skip_extension_alternative(tag, 1, "SymmetricEncryptionKey")?,
                },
                tag => return Err(Stop::Invalid(format!("EncryptionKey tag {tag}"))),
            }
        }
        if preamble & 0x80 != 0 {
            self.skip_extension_additions()?;
        }
        Ok(())
    }

    /// SignerIdentifier: digest, certificates, or self.
    fn signer(&mut self) -> Step<()> {
        match self.tag()? {
            0 => self.take(8).map(drop),
            1 => {
                for _ in 0..self.quantity()? {
                    self.certificate()?;
                }
                Ok(())
            }
            2 => Ok(()),
            tag => self.skip_extension_alternative(tag, 3, "SignerIdentifier"),
        }
    }

    /// Signature: an ECDSA P-256 signature (NIST or Brainpool), or an
    /// extension alternative (P-384, SM2) as an open type.
    fn signature(&mut self) -> Step<()> {
        match self.tag()? {
            0 | 1 => {
                self.curve_point()?; // rSig
                self.take(32).map(drop) // sSig
            }
            tag => self.skip_extension_alternative(tag, 2, "Signature"),
        }
    }

    /// EccP256CurvePoint.
    fn curve_point(&mut self) -> Step<()> {
        match self.tag()? {
            0 | 2 | 3 => self.take(32).map(drop),
            1 => Ok(()),
            4 => self.take(64).map(drop),
            tag => Err(Stop::Invalid(format!("EccP256CurvePoint tag {tag}"))),
        }
    }

    /// PublicEncryptionKey { supportedSymmAlg, publicKey }.
    fn public_encryption_key(&mut self) -> Step<()> {
        self.byte()?;
        match self.tag()? {
            0 | 1 => self.curve_point(),
            tag => self.skip_extension_alternative(tag, 2, "BasePublicEncryptionKey"),
        }
    }

    /// Certificate (CertificateBase): version, type, issuer, toBeSigned,
    /// signature OPTIONAL.
    fn certificate(&mut self) -> Step<()> {
        let preamble = self.byte()?;
        self.take(2)?; // version, type
        match self.tag()? {
            0 => self.take(8).map(drop)?, // sha256AndDigest
            1 => self.take(1).map(drop)?, // self: HashAlgorithm
            tag => self.skip_extension_alternative(tag, 2, "IssuerIdentifier")?,
        }
        self.tbs_certificate()?;
        if preamble & 0x80 != 0 {
            self.signature()?;
        }
        Ok(())
    }

    fn tbs_certificate(&mut self) -> Step<()> {
        let preamble = self.byte()?;
        match self.tag()? {
            0 => {
                // LinkageData { iCert, linkage-value, group-linkage-value OPTIONAL }
                let group = self.byte()? & 0x80 != 0;
                self.take(2 + 9)?;
                if group {
                    self.take(4 + 9)?;
                }
            }
            1 | 2 => self.skip_counted()?, // name, binaryId
            3 => {}                        // none
            tag => self.skip_extension_alternative(tag, 4, "CertificateId")?,
        }
        self.take(3 + 2 + 4)?; // cracaId, crlSeries, validityPeriod.start
        match self.tag()? {
            0..=6 => self.take(2).map(drop)?, // validityPeriod.duration
            tag => return Err(Stop::Invalid(format!("Duration tag {tag}"))),
        }
        if preamble & 0x40 != 0 {
            self.geographic_region()?;
        }
        if preamble & 0x20 != 0 {
            self.take(1)?; // assuranceLevel
        }
        if preamble & 0x10 != 0 {
            for _ in 0..self.quantity()? {
                // PsidSsp { psid, ssp OPTIONAL }
                let has_ssp = self.byte()? & 0x80 != 0;
                self.skip_counted()?;
                if has_ssp {
                    match self.tag()? {
                        0 => self.skip_counted()?,
                        tag => {
                            self.skip_extension_alternative(tag, 1, "ServiceSpecificPermissions")?
                        }
                    }
                }
            }
        }
        for present in [preamble & 0x08 != 0, preamble & 0x04 != 0] {
            if present {
                for _ in 0..self.quantity()? {
                    self.psid_group_permissions()?;
                }
            }
        }
        // canRequestRollover (0x02) is a NULL: nothing on the wire.
        if preamble & 0x01 != 0 {
            self.public_encryption_key()?;
        }
        match self.tag()? {
            0 => match self.tag()? {
                0 | 1 => self.curve_point()?,
                tag => self.skip_extension_alternative(tag, 2, "PublicVerificationKey")?,
            },
            1 => self.curve_point()?,
            tag => self.skip_extension_alternative(tag, 2, "VerificationKeyIndicator")?,
        }
        if preamble & 0x80 != 0 {
            self.skip_extension_additions()?;
        }
        Ok(())
    }

    fn geographic_region(&mut self) -> Step<()> {
        match self.tag()? {
            0 => self.take(10).map(drop), // circular: center, radius
            1 => {
                let count = self.quantity()?;
                self.take(count.saturating_mul(16)).map(drop)
            }
            2 => {
                let count = self.quantity()?;
                self.take(count.saturating_mul(8)).map(drop)
            }
            3 => {
                for _ in 0..self.quantity()? {
                    match self.tag()? {
                        0 => self.take(2).map(drop)?, // countryOnly
                        1 => {
                            self.take(2)?;
                            let regions = self.quantity()?;
                            self.take(regions)?;
                        }
                        2 => {
                            self.take(2)?;
                            for _ in 0..self.quantity()? {
                                self.take(1)?;
                                let subregions = self.quantity()?;
                                self.take(subregions.saturating_mul(2))?;
                            }
                        }
                        tag => self.skip_extension_alternative(tag, 3, "IdentifiedRegion")?,
                    }
                }
                Ok(())
            }
            tag => self.skip_extension_alternative(tag, 4, "GeographicRegion"),
        }
    }

    /// PsidGroupPermissions { subjectPermissions, minChainLength DEFAULT,
    /// chainLengthRange DEFAULT, eeType DEFAULT }.
    fn psid_group_permissions(&mut self) -> Step<()> {
        let preamble = self.byte()?;
        match self.tag()? {
            0 => {
                for _ in 0..self.quantity()? {
                    // PsidSspRange { psid, sspRange OPTIONAL }
                    let has_range = self.byte()? & 0x80 != 0;
                    self.skip_counted()?;
                    if has_range {
                        match self.tag()? {
                            0 => {
                                for _ in 0..self.quantity()? {
                                    self.skip_counted()?;
                                }
                            }
                            1 => {}
                            tag => self.skip_extension_alternative(tag, 2, "SspRange")?,
                        }
                    }
                }
            }
            1 => {}
            tag => self.skip_extension_alternative(tag, 2, "SubjectPermissions")?,
        }
        if preamble & 0x80 != 0 {
            self.skip_counted()?; // minChainLength, an unconstrained INTEGER
        }
        if preamble & 0x40 != 0 {
            self.skip_counted()?; // chainLengthRange
        }
        if preamble & 0x20 != 0 {
            self.take(1)?; // eeType: BIT STRING SIZE(8)
        }
        Ok(())
    }
}

/// Wraps a frame in IEEE 1609.2 unsecured data: `03 80 <COER length> <frame>`.
pub(crate) fn wrap_unsecured(frame: &[u8]) -> Vec<u8> {
    let mut out = vec![VERSION, CONTENT_UNSECURED];
    push_length(&mut out, frame.len());
    out.extend_from_slice(frame);
    out
}

/// Appends a COER length determinant.
pub(crate) fn push_length(out: &mut Vec<u8>, len: usize) {
    if len < 0x80 {
        out.push(len as u8);
    } else {
        let digits = (len as u32).to_be_bytes();
        let skip = digits.iter().take_while(|&&b| b == 0).count();
        out.push(0x80 | (4 - skip) as u8);
        out.extend_from_slice(&digits[skip..]);
    }
}
