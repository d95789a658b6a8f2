//! `vrbridge encode`: JSON lines (the `decode` form) to UPER hex.

use crate::input::{self, Input};
use j2735::{encode_frame, raw::MessageFrame};
use std::io::Write;
use std::process::ExitCode;

/// Arguments of `vrbridge encode`.
#[derive(clap::Args)]
pub(crate) struct EncodeArgs {
    /// A file of JSON objects, one per line, or - for stdin (default).
    input: Option<String>,
}

/// Encodes one JSON line; the error names the field.
fn encode_line(line: &str) -> Result<String, String> {
    let mut deserializer = serde_json::Deserializer::from_str(line);
    let frame: MessageFrame = serde_path_to_error::deserialize(&mut deserializer).map_err(|e| {
        let path = e.path().to_string();
        format!("field {path}: {}", e.into_inner())
    })?;
    encode_frame(&frame)
        .map(hex::encode)
        .map_err(|e| format!("field {e}"))
}

/// Runs the subcommand.
pub(crate) fn run(args: EncodeArgs) -> anyhow::Result<ExitCode> {
    let lines = match input::read(args.input.as_deref())? {
        Input::Lines(lines) => lines,
        Input::Binary(_) => anyhow::bail!("encode reads JSON text, not binary data"),
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let mut bad = 0;
    for (number, line) in lines {
        match encode_line(&line) {
            Ok(hex) => writeln!(out, "{hex}")?,
            Err(err) => {
                bad += 1;
                eprintln!("error: line {number}: {err}");
            }
        }
    }
    out.flush()?;
    if bad > 0 {
        eprintln!("{bad} bad line(s)");
        return Ok(ExitCode::FAILURE);
    }
    Ok(ExitCode::SUCCESS)
}
