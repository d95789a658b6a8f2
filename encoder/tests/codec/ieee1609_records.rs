//! IEEE 1609.2 signed records back to back: each record is walked by its
//! declared structure (header info, signer, signature), so the record after
//! it is found; a signed record cut short is reported, never passed on.

use j2735::{frames, messages, wrap_ieee1609_unsecured, DecodeError, Envelope, Message};

const CORE_ONLY: &str =
    "00142500404080c100005ad2748035a4e900080000000000800000007e7d07d07f80000aaa008008";

fn core_only(msg_cnt: u8) -> Vec<u8> {
    let mut frame = hex::decode(CORE_ONLY).unwrap();
    // msgCnt is the first 7 bits of the BSM (after its 3-bit preamble).
    frame[3] = (frame[3] & 0xE0) | (msg_cnt >> 2);
    frame[4] = (frame[4] & 0x3F) | ((msg_cnt & 0x03) << 6);
    frame
}

fn msg_cnt_of(found: &j2735::Found) -> i64 {
    found.frame.value.core_data.msg_cnt
}

/// SignerIdentifier.
enum Signer {
    Digest,
    /// One explicit certificate (with its own signature) and one implicit.
    Certificates,
    SelfSigned,
}

/// An explicit certificate with region, appPermissions, certIssuePermissions
/// and an encryption key, signed by its issuer: every part is walked.
fn explicit_certificate() -> Vec<u8> {
    let mut c = vec![0x80, 0x03, 0x00]; // signature present; version 3, explicit
    c.extend([0x80, 9, 9, 9, 9, 9, 9, 9, 9]); // issuer sha256AndDigest
    c.push(0x59); // toBeSigned: region, appPermissions, certIssuePermissions, encryptionKey
    c.extend([0x81, 4, b'o', b'b', b'u', b'1']); // id: name
    c.extend([1, 2, 3, 0, 7, 0x1F, 0x2E, 0x3D, 0x4C]); // cracaId, crlSeries, start
    c.extend([0x82, 0x00, 0x10]); // duration: minutes 16
    c.push(0x81); // region: rectangular, one rectangle
    c.extend([1, 1]);
    c.extend([0x11; 16]);
    c.extend([1, 2]); // appPermissions: 2
    c.extend([0x80, 1, 0x20, 0x80, 2, 0xAA, 0xBB]); // psid 0x20, opaque ssp
    c.extend([0x00, 2, 0x80, 0x02]); // psid 0x8002, no ssp
    c.extend([1, 1]); // certIssuePermissions: 1
    c.push(0xA0); // minChainLength and eeType present
    c.extend([0x80, 1, 1]); // explicit: one PsidSspRange
    c.extend([0x80, 1, 0x20, 0x80, 1, 1, 1, 0xCC]); // opaque ssp range of one octet string
    c.extend([1, 2]); // minChainLength 2
    c.push(0x80); // eeType app
    c.extend([0x00, 0x80, 0x82]); // encryptionKey: aes128Ccm, eciesNistP256 compressed-y-0
    c.extend([0x22; 32]);
    c.extend([0x80, 0x80, 0x83]); // verificationKey ecdsaNistP256 compressed-y-1
    c.extend([0x33; 32]);
    c.extend([0x80, 0x80]); // its signature: ecdsaNistP256, rSig x-only
    c.extend([0x44; 64]);
    c
}

/// An implicit certificate (no signature) with linkage data, as OBUs use.
fn implicit_certificate() -> Vec<u8> {
    let mut c = vec![0x00, 0x03, 0x01];
    c.extend([0x80, 8, 8, 8, 8, 8, 8, 8, 8]);
    c.push(0x10); // appPermissions only
    c.push(0x80); // id: linkageData
    c.push(0x80); // with group-linkage-value
    c.extend([0, 12]);
    c.extend([0x55; 9]);
    c.extend([0x66; 4 + 9]);
    c.extend([1, 2, 3, 0, 7, 0x1F, 0x2E, 0x3D, 0x4C]);
    c.extend([0x84, 0x00, 0xA8]); // hours 168
    c.extend([1, 1, 0x00, 1, 0x20]); // appPermissions: psid 0x20
    c.extend([0x81, 0x82]); // reconstructionValue compressed-y-0
    c.extend([0x77; 32]);
    c
}

/// A SignedData record around `frame`, as an OBU sends it.
fn signed(frame: &[u8], signer: Signer, brainpool: bool) -> Vec<u8> {
    let mut r = vec![0x03, 0x81, 0x00, 0x40];
    r.extend(wrap_ieee1609_unsecured(frame));
    // headerInfo: generationTime and generationLocation, psid 0x20.
    r.extend([0x50, 0x01, 0x20]);
    r.extend([0, 0, 0x02, 0x35, 0xDA, 0x4E, 0x89, 0xD1]);
    r.extend([0x18, 0x88, 0x12, 0x34, 0xC1, 0x2B, 0x56, 0x78, 0x00, 0x64]);
    match signer {
        Signer::Digest => r.extend([0x80, 0xAF, 0xC4, 0x62, 0x73, 0xF7, 0x60, 0x13, 0x7E]),
        Signer::Certificates => {
            r.extend([0x81, 1, 2]);
            r.extend(explicit_certificate());
            r.extend(implicit_certificate());
        }
        Signer::SelfSigned => r.push(0x82),
    }
    r.push(if brainpool { 0x81 } else { 0x80 });
    r.push(0x83); // rSig compressed-y-1
    r.extend([0x5A; 32]);
    r.extend([0xA5; 32]); // sSig
    r
}

#[test]
fn back_to_back_signed_records_each_yield_their_frame() {
    let stream = [
        signed(&core_only(1), Signer::Digest, false),
        signed(&core_only(2), Signer::Certificates, true),
        signed(&core_only(3), Signer::SelfSigned, false),
        wrap_ieee1609_unsecured(&core_only(4)),
        signed(&core_only(5), Signer::Certificates, false),
        core_only(6),
        signed(&core_only(7), Signer::Digest, true),
    ]
    .concat();
    let found: Vec<_> = frames(&stream).collect::<Result<_, _>>().unwrap();
    assert_eq!(
        found.iter().map(msg_cnt_of).collect::<Vec<_>>(),
        [1, 2, 3, 4, 5, 6, 7]
    );
    assert_eq!(found[1].envelope, Envelope::Ieee1609Signed);
    assert_eq!(found[5].envelope, Envelope::Bare);
    assert_eq!(
        &stream[found[1].frame_range.clone()],
        &core_only(2)[..],
        "the frame's own bytes"
    );
}

#[test]
fn seventy_one_signed_records_are_seventy_one_frames() {
    let stream: Vec<u8> = (0..71)
        .flat_map(|i| {
            let signer = if i % 2 == 0 {
                Signer::Digest
            } else {
                Signer::Certificates
            };
            signed(&core_only(i as u8), signer, i % 3 == 0)
        })
        .collect();
    let found: Vec<_> = frames(&stream).collect::<Result<_, _>>().unwrap();
    assert_eq!(found.len(), 71);
    assert!(found
        .iter()
        .enumerate()
        .all(|(i, f)| msg_cnt_of(f) == i as i64));
}

#[test]
fn a_truncated_signed_record_is_reported_at_every_length() {
    for signer in [Signer::Digest, Signer::Certificates] {
        let record = signed(&core_only(9), signer, false);
        let trailer_start = 4 + 3 + core_only(9).len();
        for len in trailer_start..record.len() {
            let results: Vec<_> = messages(&record[..len]).collect();
            assert_eq!(results.len(), 1, "length {len}: {results:?}");
            match &results[0] {
                Err(e) => assert!(
                    matches!(e.error, DecodeError::TruncatedEnvelope { available, .. } if available == len),
                    "length {len}: {e}"
                ),
                Ok(found) => panic!("length {len}: passed on {found:?}"),
            }
        }
    }
}

#[test]
fn a_truncated_signed_record_says_so_in_one_line() {
    let record = signed(&core_only(9), Signer::Digest, false);
    let err = frames(&record[..record.len() - 10])
        .next()
        .unwrap()
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        format!(
            "at byte 0: truncated IEEE 1609.2 signed data: needs {} bytes, has {}",
            record.len(),
            record.len() - 10
        )
    );
}

/// Real records from public OBU logs (usdot-jpo-ode/jpo-ode `data/`,
/// Apache-2.0; see PROVENANCE in the shared samples): a Commsignia BSM
/// (WSMP, signed, digest signer), a Wyoming BSM signed with a certificate,
/// and a Wyoming TIM signed with a certificate.
const COMMSIGNIA_WSMP_SIGNED_BSM: &str = "03002080a603810040038049001446594\
4a9ea8c588326e2610f965c6542a5361414100070000000fdfa1fa1007fff80005a0fa0007cc040ff45403ccf85fffc0fe85c0498fdffffc0fe923e98ee4ffffcfffec800400120000235da4e89d1f880afc46273f760137e80837314547c8125331d60f0067b7adf083be2dcd2143d478397ac589215a25170700831c044f79407bd914e1bd5432647442bbc0f74c3a2bd9a0efe95a69b1ad243";
const WYDOT_CERTIFICATE_SIGNED_BSM: &str = "038100400380570014544d8c4c9510b842a7165b181673b7ca2b642faa7ffff238cd6bfd7d07d07f7fff80007796b2007cc040f738b89d701604ac0ec24ae5a90400b160e41225fed056103afffec800101000824d03440000010f12fc004001200001ac7754ed3f8e8101010003018099a23ff01ff0663c50808000cc1a4aae4e85cb94c53f0000000f1a4aae4e85cb94c53f39692100011c12df138400a98301018003480104000120000126800240828005008001f04000018481836c1e1dac11a6feda4d8ff05bbbceddb230f906ee7f071340d8c6adf7cb6936bd8082b29a4d8caa9546ce6e9963465739d8d8a132788447039b669ab31de8b8723e413083665a550683e0c0c85fa03471850f8687a102066cf50a81384e4898bf8ebe";
const WYDOT_CERTIFICATE_SIGNED_TIM: &str = "03810040038072001f6f7016b7243000000000000000150f775d9b0309c22a94dd19dc23b20ffff93f135b927d00a107f9de7a7969ebceff3d3cb4f5e77d8df657e9c1a8b5bc58d1183264d60000000022a94dd19dc23b20ba98dfffe200031dc2440145529b1c31dc261d6c55299ca084000e009eeebb36006001830001ab50d89c1c1c0001ab5432eaac1c8101010003018099a23ff01ff0663c508208866bd21f51482b2839692100031bfa8bf08400a983010180034801010001838182c1257268e33416383392c232f53f5ab623d70f3536d11e4c52b3009b6b7ca7b58082e2f6c1598e2e783cd1bf0a172c4903cc18fba8970577aed14e2643e11d971aa8e9b736cb0c3ac1bf3165ace41d8d840a4ef42ca6fb0c6831c66d4b588c699743";

#[test]
fn real_signed_records_back_to_back_end_where_their_signatures_end() {
    let records = [
        WYDOT_CERTIFICATE_SIGNED_BSM,
        WYDOT_CERTIFICATE_SIGNED_TIM,
        COMMSIGNIA_WSMP_SIGNED_BSM,
        WYDOT_CERTIFICATE_SIGNED_BSM,
    ]
    .map(|h| hex::decode(h).unwrap());
    let stream = records.concat();
    let found: Vec<Message> = messages(&stream).collect::<Result<_, _>>().unwrap();
    assert_eq!(
        found.iter().map(Message::message_id).collect::<Vec<_>>(),
        [20, 31, 20, 20]
    );
    let mut offset = 0;
    for (message, record) in found.iter().zip(&records) {
        let at = match message {
            Message::Bsm(f) => f.offset,
            Message::Other(o) => o.offset,
        };
        assert_eq!(at, offset);
        offset += record.len();
    }
    let Message::Bsm(commsignia) = &found[2] else {
        panic!("a BSM")
    };
    assert_eq!(
        commsignia.envelope,
        Envelope::Wsmp {
            psid: 0x20,
            ieee1609: true
        }
    );
}

#[test]
fn signed_data_nested_without_end_is_an_error_not_a_deep_recursion() {
    // 20,000 openings of SignedData, each holding the next: a 64 KiB
    // datagram of them must not exhaust a thread's stack.
    let buffer: Vec<u8> = std::iter::repeat_n([0x03, 0x81, 0x00, 0x40], 20_000)
        .flatten()
        .collect();
    let results: Vec<_> = std::thread::Builder::new()
        .stack_size(256 * 1024)
        .spawn(move || {
            messages(&buffer)
                .map(|r| r.map(|m| m.message_id()))
                .collect()
        })
        .unwrap()
        .join()
        .unwrap();
    assert!(results.iter().all(Result::is_err), "{results:?}");
}
