//! `vrbridge decode` on recordings: pcapng, pcap from stdin, JSON lines,
//! ODE logs, damaged files, and `--csv`.

use std::path::PathBuf;
use std::process::Output;

fn vrbridge(args: &[&str], stdin: Option<&[u8]>) -> Output {
    test_support::output_of(env!("CARGO_BIN_EXE_vrbridge"), args, stdin)
}

fn sample(name: &str) -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("recordings/samples")
        .join(name)
        .display()
        .to_string()
}

fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Each line as JSON, without the `log` object ODE logs add.
fn without_log(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("log");
            v
        })
        .collect()
}

/// What `decode` prints for the bundled hex frames, in that order.
fn expected_from_hex(flag: &str) -> String {
    let out = vrbridge(&["decode", flag, &sample("bsm-frames.hex")], None);
    assert!(out.status.success());
    stdout(&out)
}

#[test]
fn every_recording_format_decodes_to_the_same_lines_as_the_frames() {
    for flag in ["--json", "--units"] {
        let once = expected_from_hex(flag);
        // The bench sample holds the frames twice (sent over UDP, received over MQTT).
        let twice = format!("{once}{once}");
        for (name, want) in [
            ("bench-sample.pcapng", &twice),
            ("bench-sample.jsonl", &twice),
            ("bsmTx-sample.bin", &once),
            ("rxMsg-sample.bin", &once),
        ] {
            let out = vrbridge(&["decode", flag, &sample(name)], None);
            assert!(
                out.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
            // ODE logs add their own fields ("log") to each line.
            assert_eq!(
                without_log(&stdout(&out)),
                without_log(want),
                "{name} {flag}"
            );
        }
    }
}

#[test]
fn a_capture_is_found_by_its_magic_even_from_stdin() {
    let bytes = std::fs::read(sample("bench-sample.pcapng")).unwrap();
    let out = vrbridge(&["decode", "--units"], Some(&bytes));
    assert!(out.status.success());
    let once = expected_from_hex("--units");
    assert_eq!(stdout(&out), format!("{once}{once}"));
}

#[test]
fn csv_has_si_columns_and_the_capture_time() {
    let out = vrbridge(
        &[
            "decode",
            "--csv",
            "--vr-tag",
            "always",
            &sample("bench-sample.pcapng"),
        ],
        None,
    );
    assert!(out.status.success());
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines[0],
        "time_unix_s,id,latitude_deg,longitude_deg,speed_mps,heading_deg,time_to_merge_s,distance_to_mz_m,control_zone"
    );
    assert_eq!(lines.len(), 1 + 8);
    assert_eq!(
        lines[1],
        "1702563600.000000,BEA10000,41.1642143,-104.843412,0,191.125,188.22,0,"
    );
    // The MQTT half was received 1.234 ms past its 100 ms slot.
    assert!(
        lines[5].starts_with("1702563600.401234,BEA10000,"),
        "{}",
        lines[5]
    );
    for line in &lines[1..] {
        assert_eq!(line.split(',').count(), 9, "{line}");
    }
}

#[test]
fn a_truncated_capture_gives_its_good_frames_then_fails_with_the_reason() {
    let bytes = std::fs::read(sample("bench-sample.pcapng")).unwrap();
    let dir = test_support::Scratch::new("rec-decode-truncated");
    let cut = dir.join("cut.pcapng");
    std::fs::write(&cut, &bytes[..bytes.len() - 10]).unwrap();
    let out = vrbridge(&["decode", "--csv", cut.to_str().unwrap()], None);
    assert!(!out.status.success());
    assert_eq!(stdout(&out).lines().count(), 1 + 7);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("truncated at byte"), "{err}");
}

#[test]
fn hex_lines_with_times_keep_them_in_csv() {
    let frames = std::fs::read_to_string(sample("bsm-frames.hex")).unwrap();
    let hex: Vec<&str> = frames
        .lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .collect();
    let text = format!("1702563600.25 {}\n1702563600.35,{}\n", hex[0], hex[1]);
    let out = vrbridge(&["decode", "--csv"], Some(text.as_bytes()));
    assert!(out.status.success());
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[1].starts_with("1702563600.250000,BEA10000,"),
        "{text}"
    );
    assert!(
        lines[2].starts_with("1702563600.350000,24EF0000,"),
        "{text}"
    );
}
