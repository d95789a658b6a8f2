//! `vrbridge decode`: J2735 frames to JSON lines or CSV, from hex, binary
//! frames, or a recording (pcap, pcapng, JSON lines, ODE log).

use crate::input::{self, Input, Source};
use j2735::{frames, Bsm, VrTag};
use std::io::Write;
use std::process::ExitCode;

/// Arguments of `vrbridge decode`.
#[derive(clap::Args)]
pub struct DecodeArgs {
    /// The J2735 form: field names and raw integers, one object per frame (default).
    #[arg(long, conflicts_with_all = ["units", "csv"])]
    json: bool,
    /// SI units and the VR tag instead of raw integers.
    #[arg(long, conflicts_with = "csv")]
    units: bool,
    /// CSV in SI units, one row per frame: time, id, position, speed,
    /// heading and the VR tag.
    #[arg(long)]
    csv: bool,
    /// A hex string, a file (hex per line, binary frames back to back, a
    /// pcap/pcapng capture, a JSON-lines recording, an ODE bsmTx*/rxMsg*
    /// log), or - for stdin.
    input: Option<String>,
}

/// One line of `--units` output.
#[derive(serde::Serialize)]
struct UnitsLine {
    #[serde(rename = "messageId")]
    message_id: i64,
    bsm: Bsm,
    vr: VrTag,
}

/// How a decoded frame is printed.
#[derive(Clone, Copy)]
enum Form {
    Raw,
    Units,
    Csv,
}

/// The CSV columns, SI units in their names.
const CSV_HEADER: &str = "time_unix_s,id,latitude_deg,longitude_deg,speed_mps,heading_deg,\
                          time_to_merge_s,distance_to_mz_m,control_zone";

/// An optional value as a CSV cell: empty when unavailable.
fn cell<T: std::fmt::Display>(value: Option<T>) -> String {
    value.map(|v| v.to_string()).unwrap_or_default()
}

fn csv_row(time_unix_us: Option<i64>, frame: &j2735::raw::MessageFrame) -> String {
    let bsm = Bsm::from_raw(&frame.value);
    let tag = VrTag::unpack(&frame.value.core_data);
    // Microseconds as seconds with six decimals, exact (no float rounding).
    let time = time_unix_us.map(|us| {
        let sign = if us < 0 { "-" } else { "" };
        format!(
            "{sign}{}.{:06}",
            us.unsigned_abs() / 1_000_000,
            us.unsigned_abs() % 1_000_000
        )
    });
    [
        cell(time),
        hex::encode_upper(bsm.temporary_id),
        cell(bsm.latitude_deg),
        cell(bsm.longitude_deg),
        cell(bsm.speed_mps),
        cell(bsm.heading_deg),
        cell(tag.time_to_merge_s),
        cell(tag.distance_to_mz_m),
        cell(tag.control_zone),
    ]
    .join(",")
}

fn print_frame(
    out: &mut impl Write,
    form: Form,
    time_unix_us: Option<i64>,
    frame: &j2735::raw::MessageFrame,
) -> anyhow::Result<()> {
    match form {
        Form::Raw => serde_json::to_writer(&mut *out, frame)?,
        Form::Units => {
            let bsm = Bsm::from_raw(&frame.value);
            let tag = VrTag::unpack(&frame.value.core_data);
            serde_json::to_writer(
                &mut *out,
                &UnitsLine {
                    message_id: frame.message_id,
                    bsm,
                    vr: tag,
                },
            )?;
        }
        Form::Csv => out.write_all(csv_row(time_unix_us, frame).as_bytes())?,
    }
    out.write_all(b"\n")?;
    Ok(())
}

/// Decodes every frame of one record; returns how many were bad.
fn decode_record(
    out: &mut impl Write,
    form: Form,
    time_unix_us: Option<i64>,
    bytes: &[u8],
    origin: &str,
) -> anyhow::Result<usize> {
    let mut bad = 0;
    for item in frames(bytes) {
        match item {
            Ok(found) => print_frame(out, form, time_unix_us, &found.frame)?,
            Err(err) => {
                bad += 1;
                eprintln!("error: {origin}: {err}");
            }
        }
    }
    Ok(bad)
}

/// Decodes every record of a recording; returns how many were bad. A
/// damaged file gives its good records, then the error counts as one bad.
fn decode_recording(
    out: &mut impl Write,
    form: Form,
    format: recordings::Format,
    input: impl std::io::BufRead,
) -> anyhow::Result<usize> {
    let mut bad = 0;
    let mut records = recordings::read_from(format, input);
    for (index, item) in records.by_ref().enumerate() {
        match item {
            Ok(record) => {
                let origin = format!("record {}", index + 1);
                bad += decode_record(out, form, record.time_unix_us, &record.payload, &origin)?;
            }
            Err(err) => {
                bad += 1;
                eprintln!("error: {format:?} recording: {err}");
            }
        }
    }
    let skipped = records.skipped();
    if skipped.total() > 0 {
        // Other traffic in a capture is normal: say so, but it is not an error.
        eprintln!(
            "skipped {} packet(s) without a UDP datagram ({} not UDP, {} short, {} fragments)",
            skipped.total(),
            skipped.not_udp,
            skipped.short,
            skipped.fragments
        );
    }
    Ok(bad)
}

/// Runs the subcommand.
pub fn run(args: DecodeArgs) -> anyhow::Result<ExitCode> {
    let form = if args.csv {
        Form::Csv
    } else if args.units {
        Form::Units
    } else {
        Form::Raw
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if args.csv {
        writeln!(out, "{CSV_HEADER}")?;
    }
    let mut bad = 0;
    match input::read_source(args.input.as_deref())? {
        Source::Recording { format, input } => {
            bad += decode_recording(&mut out, form, format, input)?
        }
        Source::Plain(Input::Binary(bytes)) => {
            bad += decode_record(&mut out, form, None, &bytes, "input")?
        }
        Source::Plain(Input::Lines(lines)) => {
            for (number, line) in lines {
                let origin = format!("line {number}");
                let compact: String = line.split_whitespace().collect();
                match hex::decode(&compact) {
                    Ok(bytes) => bad += decode_record(&mut out, form, None, &bytes, &origin)?,
                    Err(err) => {
                        bad += 1;
                        eprintln!("error: {origin}: not hex: {err}");
                    }
                }
            }
        }
    }
    out.flush()?;
    if bad > 0 {
        eprintln!("{bad} bad frame(s)");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
