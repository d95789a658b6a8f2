//! Running `vrbridge` (or any peer) the way the CLI tests do: its stderr
//! into a log file in the test's scratch folder, a deadline instead of a
//! hang, its stats JSON read back.

use crate::process::{wait_or_kill, Exited};
use std::path::Path;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;

/// Spawns `cmd` with stdout discarded and stderr written to `log`.
pub fn spawn_logged(cmd: &mut Command, log: &Path) -> Child {
    let file =
        std::fs::File::create(log).unwrap_or_else(|e| panic!("log file {}: {e}", log.display()));
    cmd.stdout(Stdio::null())
        .stderr(file)
        .spawn()
        .unwrap_or_else(|e| panic!("{cmd:?} runs: {e}"))
}

/// Waits for `child` at most `limit`; past that kills it and fails the
/// test with the log at `log`.
pub fn wait_logged(mut child: Child, limit: Duration, log: &Path) -> ExitStatus {
    match wait_or_kill(&mut child, limit) {
        Exited::Itself(status) => status,
        Exited::Killed => panic!(
            "still running after {limit:?}; log {}:\n{}",
            log.display(),
            read_log(log)
        ),
    }
}

/// A log file's text (empty when there is none yet).
pub fn read_log(log: &Path) -> String {
    std::fs::read_to_string(log).unwrap_or_default()
}

/// A JSON file (stats, summaries), failing the test naming the file.
pub fn read_json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}
