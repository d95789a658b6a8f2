//! Over-the-air and radio-side captures: 802.11 with and without a
//! radiotap header (QoS data, LLC/SNAP, WSMP), WSMP over Ethernet and over
//! Linux cooked captures (SLL, SLL2), and packets cut by the snap length.
//! The test captures are built field by field as capture tools write them;
//! tshark reads them back as WSMP, so the construction is checked by an
//! independent reader.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use test_support::Scratch;

const LINKTYPE_ETHERNET: u32 = 1;
const LINKTYPE_IEEE802_11: u32 = 105;
const LINKTYPE_LINUX_SLL: u32 = 113;
const LINKTYPE_IEEE802_11_RADIOTAP: u32 = 127;
const LINKTYPE_LINUX_SLL2: u32 = 276;
const ETHERTYPE_WSMP: [u8; 2] = [0x88, 0xdc];
const LLC_SNAP_WSMP: [u8; 8] = [0xaa, 0xaa, 0x03, 0x00, 0x00, 0x00, 0x88, 0xdc];
const SENDER_MAC: [u8; 6] = [0x02, 0x11, 0x22, 0x33, 0x44, 0x55];

fn vrbridge(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vrbridge"))
        .args(args)
        .output()
        .expect("vrbridge runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn scratch(name: &str) -> Scratch {
    Scratch::new(&format!("links-{name}"))
}

fn frames() -> Vec<Vec<u8>> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("recordings/samples/bsm-frames.hex");
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| hex::decode(l).unwrap())
        .collect()
}

/// What `decode --units` prints for `frames`, one by one as hex.
fn units_of(frames: &[Vec<u8>]) -> String {
    frames
        .iter()
        .map(|f| text(&vrbridge(&["decode", "--units", &hex::encode(f)]).stdout))
        .collect()
}

/// A WSM as a radio sends a BSM: WSMP v3 header, PSID 0x20, then IEEE
/// 1609.2 unsecured data around the frame.
fn wsm(frame: &[u8]) -> Vec<u8> {
    j2735::wrap_wsmp(j2735::PSID_BSM, &j2735::wrap_ieee1609_unsecured(frame))
}

/// A classic pcap file (little endian, µs) of `packets` as (captured
/// bytes, original length).
fn pcap(linktype: u32, snaplen: u32, packets: &[(Vec<u8>, usize)]) -> Vec<u8> {
    let mut out = 0xa1b2_c3d4u32.to_le_bytes().to_vec();
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&4u16.to_le_bytes());
    out.extend_from_slice(&[0; 8]);
    out.extend_from_slice(&snaplen.to_le_bytes());
    out.extend_from_slice(&linktype.to_le_bytes());
    for (i, (data, original)) in packets.iter().enumerate() {
        out.extend_from_slice(&1_702_563_600u32.to_le_bytes());
        out.extend_from_slice(&(i as u32 * 100_000).to_le_bytes());
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(&(*original as u32).to_le_bytes());
        out.extend_from_slice(data);
    }
    out
}

fn whole(packets: Vec<Vec<u8>>) -> Vec<(Vec<u8>, usize)> {
    packets
        .into_iter()
        .map(|p| {
            let len = p.len();
            (p, len)
        })
        .collect()
}

/// CRC-32 (IEEE 802.3), the 802.11 frame check sequence.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// An 802.11 data frame as an OCB (802.11p) radio sends it: broadcast,
/// wildcard BSSID, neither ToDS nor FromDS. QoS data has the 26-byte header.
fn ieee802_11(qos: bool, sequence: u16, body: &[u8]) -> Vec<u8> {
    let subtype: u8 = if qos { 8 } else { 0 };
    let mut frame = vec![(subtype << 4) | (2 << 2), 0x00];
    frame.extend_from_slice(&[0, 0]); // duration
    frame.extend_from_slice(&[0xff; 6]); // receiver: broadcast
    frame.extend_from_slice(&SENDER_MAC); // transmitter
    frame.extend_from_slice(&[0xff; 6]); // BSSID: wildcard in OCB
    frame.extend_from_slice(&(sequence << 4).to_le_bytes());
    if qos {
        frame.extend_from_slice(&[0x07, 0x00]); // TID 7 (voice), no ack policy bits
    }
    assert_eq!(frame.len(), if qos { 26 } else { 24 });
    frame.extend_from_slice(&LLC_SNAP_WSMP);
    frame.extend_from_slice(body);
    frame
}

/// A radiotap header (radiotap.org): TSFT, Flags, Rate, Channel and
/// antenna signal present, each at its natural alignment.
fn radiotap(with_fcs: bool) -> Vec<u8> {
    let present: u32 = (1 << 0) | (1 << 1) | (1 << 2) | (1 << 3) | (1 << 5);
    let mut header = vec![0u8, 0u8, 0, 0]; // version 0, pad, length (below)
    header.extend_from_slice(&present.to_le_bytes());
    header.extend_from_slice(&1_234_567u64.to_le_bytes()); // TSFT at 8, 8-aligned
    header.push(if with_fcs { 0x10 } else { 0x00 }); // Flags: 0x10 = FCS at end
    header.push(12); // Rate: 6 Mb/s in 500 kb/s units
    header.extend_from_slice(&5860u16.to_le_bytes()); // Channel 172: 5860 MHz, 2-aligned at 18
    header.extend_from_slice(&0x0140u16.to_le_bytes()); // OFDM, 5 GHz
    header.push((-62i8) as u8); // dBm antenna signal
    let len = header.len() as u16;
    header[2..4].copy_from_slice(&len.to_le_bytes());
    header
}

fn with_fcs(frame: Vec<u8>) -> Vec<u8> {
    let fcs = crc32(&frame);
    let mut out = frame;
    out.extend_from_slice(&fcs.to_le_bytes());
    out
}

fn ethernet_wsmp(body: &[u8]) -> Vec<u8> {
    let mut packet = vec![0xff; 6];
    packet.extend_from_slice(&SENDER_MAC);
    packet.extend_from_slice(&ETHERTYPE_WSMP);
    packet.extend_from_slice(body);
    packet
}

fn sll_wsmp(body: &[u8]) -> Vec<u8> {
    let mut packet = 1u16.to_be_bytes().to_vec(); // sent to us by broadcast
    packet.extend_from_slice(&1u16.to_be_bytes()); // ARPHRD_ETHER
    packet.extend_from_slice(&6u16.to_be_bytes());
    packet.extend_from_slice(&SENDER_MAC);
    packet.extend_from_slice(&[0, 0]);
    packet.extend_from_slice(&ETHERTYPE_WSMP);
    packet.extend_from_slice(body);
    packet
}

fn sll2_wsmp(body: &[u8]) -> Vec<u8> {
    let mut packet = ETHERTYPE_WSMP.to_vec();
    packet.extend_from_slice(&[0, 0]); // reserved
    packet.extend_from_slice(&3u32.to_be_bytes()); // interface index
    packet.extend_from_slice(&1u16.to_be_bytes()); // ARPHRD_ETHER
    packet.push(1); // broadcast
    packet.push(6);
    packet.extend_from_slice(&SENDER_MAC);
    packet.extend_from_slice(&[0, 0]);
    assert_eq!(packet.len(), 20);
    packet.extend_from_slice(body);
    packet
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> String {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path.display().to_string()
}

fn tshark_verbose(file: &str) -> String {
    let out = Command::new("tshark")
        .args(["-r", file, "-V"])
        .output()
        .expect("tshark is installed (scripts/test.sh installs it)");
    assert!(out.status.success(), "{}", text(&out.stderr));
    text(&out.stdout)
}

#[test]
fn over_the_air_and_radio_side_captures_give_their_frames() {
    let test = "over_the_air_and_radio_side_captures_give_their_frames";
    if test_support::require_tool(test, "tshark", "tshark").is_none() {
        return;
    }
    let dir = scratch("air");
    let f = frames();
    let want = units_of(&f);
    let wsms: Vec<Vec<u8>> = f.iter().map(|frame| wsm(frame)).collect();
    let captures = [
        (
            "radiotap.pcap",
            LINKTYPE_IEEE802_11_RADIOTAP,
            wsms.iter()
                .enumerate()
                .map(|(i, w)| {
                    // Every other packet carries its FCS, as many drivers deliver it.
                    let fcs = i % 2 == 1;
                    let mut packet = radiotap(fcs);
                    let frame = ieee802_11(true, i as u16, w);
                    packet.extend(if fcs { with_fcs(frame) } else { frame });
                    packet
                })
                .collect::<Vec<_>>(),
        ),
        (
            "wlan.pcap",
            LINKTYPE_IEEE802_11,
            wsms.iter()
                .enumerate()
                .map(|(i, w)| ieee802_11(i % 2 == 0, i as u16, w))
                .collect(),
        ),
        (
            "ethernet.pcap",
            LINKTYPE_ETHERNET,
            wsms.iter().map(|w| ethernet_wsmp(w)).collect(),
        ),
        (
            "sll.pcap",
            LINKTYPE_LINUX_SLL,
            wsms.iter().map(|w| sll_wsmp(w)).collect(),
        ),
        (
            "sll2.pcap",
            LINKTYPE_LINUX_SLL2,
            wsms.iter().map(|w| sll2_wsmp(w)).collect(),
        ),
    ];
    for (name, linktype, packets) in captures {
        let path = write(&dir, name, &pcap(linktype, 65535, &whole(packets)));
        let out = vrbridge(&["decode", "--units", &path]);
        assert!(out.status.success(), "{name}: {}", text(&out.stderr));
        assert_eq!(text(&out.stdout), want, "{name}");
        {
            // An independent reader sees the same layers, down to WSMP and 1609.2.
            let dissected = tshark_verbose(&path);
            assert!(
                dissected.contains("Wave Short Message Protocol"),
                "{name}: {dissected}"
            );
            assert!(
                dissected.contains("PSID: psid-vehicle-to-vehicle-safety-and-awarenesss(32)"),
                "{name}: {dissected}"
            );
            assert!(
                dissected.contains("Ieee1609Dot2Data"),
                "{name}: {dissected}"
            );
            for frame in &f {
                let start = format!("unsecuredData: {}", &hex::encode(frame)[..16]);
                assert!(
                    dissected.contains(&start),
                    "{name}: no {start}: {dissected}"
                );
            }
        }
    }
    let radiotap = tshark_verbose(&dir.join("radiotap.pcap").display().to_string());
    assert!(radiotap.contains("IEEE 802.11 QoS Data"), "{radiotap}");
    assert!(radiotap.contains("Logical-Link Control"), "{radiotap}");
    assert!(!radiotap.contains("[FCS Status: Bad]"), "{radiotap}");
}

#[test]
fn packets_cut_by_the_snap_length_are_numbered_errors() {
    let dir = scratch("snaplen");
    let f = frames();
    // Ethernet/IPv4/UDP of a radio's forward stream, and WSMP over Ethernet,
    // captured with a snap length that only the shortest frame fits in.
    let udp = |frame: &[u8]| {
        let mut packet = vec![0x02, 0, 0, 0, 0, 2, 0x02, 0, 0, 0, 0, 1, 0x08, 0x00];
        let udp_len = 8 + frame.len();
        let mut ip = vec![
            0x45, 0, 0, 0, 0, 0, 0x40, 0, 64, 17, 0, 0, 10, 0, 0, 1, 10, 0, 0, 2,
        ];
        ip[2..4].copy_from_slice(&((20 + udp_len) as u16).to_be_bytes());
        packet.extend(ip);
        packet.extend_from_slice(&5398u16.to_be_bytes());
        packet.extend_from_slice(&5398u16.to_be_bytes());
        packet.extend_from_slice(&(udp_len as u16).to_be_bytes());
        packet.extend_from_slice(&[0, 0]);
        packet.extend_from_slice(frame);
        packet
    };
    let shortest = f.iter().map(Vec::len).min().unwrap();
    let snap = 14 + 20 + 8 + shortest;
    let cut = |packet: Vec<u8>| {
        let len = packet.len();
        (packet[..len.min(snap)].to_vec(), len)
    };
    let short = f.iter().position(|x| x.len() == shortest).unwrap();
    let long = f.iter().position(|x| x.len() > shortest + 8).unwrap();
    let packets = vec![
        cut(udp(&f[long])),
        cut(udp(&f[short])),
        cut(ethernet_wsmp(&wsm(&f[long]))),
    ];
    let path = write(
        &dir,
        "snapped.pcap",
        &pcap(LINKTYPE_ETHERNET, snap as u32, &packets),
    );
    let out = vrbridge(&["decode", "--units", &path]);
    let stderr = text(&out.stderr);
    assert!(!out.status.success(), "cut packets are errors: {stderr}");
    assert!(
        stderr.contains(&format!("packet 1: cut by the snap length, {snap} of")),
        "{stderr}"
    );
    assert!(
        stderr.contains("packet 3: cut by the snap length"),
        "{stderr}"
    );
    assert_eq!(text(&out.stdout), units_of(&f[short..short + 1]));
}
