//! GPS intake against real receiver output: sentences as published for
//! SiRF-based receivers (the BU-353-S4's chipset) and the NMEA reference
//! examples, with bad checksums, partial lines, foreign sentences, void
//! fixes and noise mixed in, fed in awkward chunk sizes.

use car::gps::nmea_in::NmeaDecoder;
use car::gps::MPS_PER_KNOT;

/// A receiver's stream as a serial port delivers it: the first line cut
/// (the port was opened mid-sentence), CRLF endings.
const STREAM: &str = concat!(
    "1.03,61.7,M,55.2,M,,*76\r\n", // partial first line
    "$GPGGA,092750.000,5321.6802,N,00630.3372,W,1,8,1.03,61.7,M,55.2,M,,*76\r\n", // SiRF GGA
    "$GPGSA,A,3,10,07,05,02,29,04,08,13,,,,,1.72,1.03,1.38*0A\r\n", // not used
    "$GPGSV,3,1,11,10,63,137,17,07,61,098,15,05,59,290,20,08,54,157,30*70\r\n", // not used
    "$GPRMC,092750.000,A,5321.6802,N,00630.3372,W,0.02,31.66,280511,,,A*43\r\n", // SiRF RMC
    "$GPRMC,092750.000,A,5321.6802,N,00630.3372,W,9.02,31.66,280511,,,A*43\r\n", // one digit flipped: bad checksum
    "$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48\r\n",                             // VTG
    "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n",     // reference GGA
    "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48\r\n",     // wrong checksum
    "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\r\n",  // reference RMC
    "$GPRMC,092751.000,V,,,,,,,280511,,,N*4A\r\n", // receiver has no fix
    "\u{0}\u{7f}garbage without a dollar\r\n",
    "$GPRMC,123519,A,4807.038,N,0113", // cut off: no line end yet
);

#[test]
fn real_sentences_decode_and_everything_else_is_counted() {
    for chunk in [1usize, 7, 64, 4096] {
        let mut d = NmeaDecoder::new();
        let mut fixes = Vec::new();
        for piece in STREAM.as_bytes().chunks(chunk) {
            fixes.extend(d.push(piece));
        }
        assert_eq!(fixes.len(), 5, "chunk {chunk}: {fixes:?}");
        let c = d.counters();
        assert_eq!(c.bad_checksum, 2, "chunk {chunk}: {c:?}");
        assert_eq!(c.no_fix, 1);
        // Partial first line, GSA, GSV, noise.
        assert_eq!(c.skipped, 4, "chunk {chunk}: {c:?}");

        let gga = fixes[0];
        assert!((gga.latitude_deg.unwrap() - (53.0 + 21.6802 / 60.0)).abs() < 1e-9);
        assert!((gga.longitude_deg.unwrap() + (6.0 + 30.3372 / 60.0)).abs() < 1e-9);
        assert_eq!(gga.time_of_day_ms, Some((9 * 3600 + 27 * 60 + 50) * 1000));
        assert_eq!(gga.speed_mps, None);
        assert_eq!(gga.unix_ms, None, "no date seen yet");

        let rmc = fixes[1];
        assert!((rmc.speed_mps.unwrap() - 0.02 * MPS_PER_KNOT).abs() < 1e-6);
        // 2011-05-28 09:27:50 UTC.
        assert_eq!(rmc.unix_ms, Some(1_306_574_870_000));

        let vtg = fixes[2];
        assert!((vtg.speed_mps.unwrap() - 5.5 * MPS_PER_KNOT).abs() < 1e-6);
        assert_eq!(vtg.latitude_deg, None);

        // The reference GGA now dates itself from the last RMC's date.
        assert_eq!(
            fixes[3].unix_ms,
            Some(1_306_540_800_000 + (12 * 3600 + 35 * 60 + 19) * 1000)
        );
        let rmc2 = fixes[4];
        assert!((rmc2.speed_mps.unwrap() - 22.4 * MPS_PER_KNOT).abs() < 1e-5);
        assert!((rmc2.course_deg.unwrap() - 84.4).abs() < 1e-4);
        // 1994-03-23 12:35:19 UTC.
        assert_eq!(rmc2.unix_ms, Some(764_426_119_000));
    }
}

#[test]
fn our_own_sentences_read_back() {
    use car::gps::nmea_out::{epoch_sentences, Epoch};
    let e = Epoch {
        unix_ms: 1_702_566_000_120,
        latitude_deg: 42.2995,
        longitude_deg: -83.6983,
        speed_mps: 17.88,
        course_deg: 90.0,
    };
    let mut d = NmeaDecoder::new();
    let fixes = d.push(epoch_sentences(&e).concat().as_bytes());
    assert_eq!(fixes.len(), 3);
    assert!((fixes[0].latitude_deg.unwrap() - 42.2995).abs() < 1e-6);
    assert!((fixes[1].longitude_deg.unwrap() + 83.6983).abs() < 1e-6);
    assert!((fixes[1].speed_mps.unwrap() - 17.88).abs() < 1e-3);
    assert_eq!(fixes[1].unix_ms, Some(1_702_566_000_120));
    assert!((fixes[2].speed_mps.unwrap() - 17.88).abs() < 1e-3);
}
