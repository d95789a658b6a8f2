//! Starting and stopping the `sumo` process: a free port, its error output
//! kept in a file (so an early exit can say why), exit checks.

use std::fs::File;
use std::net::{Ipv4Addr, SocketAddr, TcpListener};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use super::error::SumoError;

/// How much of SUMO's error output an error message quotes.
const STDERR_TAIL_BYTES: usize = 2000;

/// A running SUMO child process.
#[derive(Debug)]
pub struct SumoChild {
    child: Child,
    /// SUMO's stderr: an unnamed temporary file (unlinked from the start),
    /// so nothing is left behind even when this process is killed.
    stderr: File,
    exited: Option<String>,
}

/// A TCP port free on loopback right now. SUMO binds it a moment later; the
/// small race with another program is accepted (a clash is a clear
/// connection error, not a hang).
pub fn free_port() -> Result<u16, SumoError> {
    let l = TcpListener::bind((Ipv4Addr::LOCALHOST, 0))?;
    Ok(l.local_addr()?.port())
}

impl SumoChild {
    /// Starts `program` with `args`, stdout discarded, stderr into an
    /// unnamed temporary file (its tail is quoted if SUMO dies). Sets `SUMO_HOME` for the child when
    /// the environment lacks it and Debian's location exists.
    pub fn spawn(program: &Path, args: &[String]) -> Result<SumoChild, SumoError> {
        let log_error = |source| SumoError::File {
            path: std::env::temp_dir(),
            source,
        };
        let stderr_log = tempfile::tempfile().map_err(log_error)?;
        let stderr = stderr_log.try_clone().map_err(log_error)?;
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(stderr);
        if std::env::var_os("SUMO_HOME").is_none() && Path::new(DEBIAN_SUMO_HOME).is_dir() {
            cmd.env("SUMO_HOME", DEBIAN_SUMO_HOME);
        }
        let child = cmd.spawn().map_err(|source| SumoError::Spawn {
            program: program.display().to_string(),
            source,
        })?;
        Ok(SumoChild {
            child,
            stderr: stderr_log,
            exited: None,
        })
    }

    /// The OS process id.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// `Err(Exited)` once the process has exited.
    pub fn check_alive(&mut self) -> Result<(), SumoError> {
        if let Some(status) = &self.exited {
            return Err(self.exited_error(status.clone()));
        }
        match self.child.try_wait()? {
            None => Ok(()),
            Some(status) => {
                let s = status.to_string();
                self.exited = Some(s.clone());
                Err(self.exited_error(s))
            }
        }
    }

    /// Waits up to `timeout` for the process to exit; the exit as an error,
    /// or `None` if it is still running.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<SumoError> {
        let start = Instant::now();
        loop {
            if let Err(e) = self.check_alive() {
                return Some(e);
            }
            if start.elapsed() >= timeout {
                return None;
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Waits up to `timeout` for a clean exit, then kills the process.
    pub fn stop(&mut self, timeout: Duration) {
        if self.wait_exit(timeout).is_none() {
            // Still running after CLOSE (or never told): end it by its pid.
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    fn exited_error(&self, status: String) -> SumoError {
        let text = read_tail(&self.stderr, STDERR_TAIL_BYTES);
        let tail = String::from_utf8_lossy(&text).trim().to_string();
        SumoError::Exited {
            status,
            stderr_tail: if tail.is_empty() {
                String::new()
            } else {
                format!(": {tail}")
            },
        }
    }
}

/// The last `max` bytes of `file`, read through its own handle.
fn read_tail(file: &File, max: usize) -> Vec<u8> {
    use std::io::{Read, Seek, SeekFrom};
    let mut handle = file;
    let len = handle.seek(SeekFrom::End(0)).unwrap_or(0);
    let start = len.saturating_sub(max as u64);
    let mut out = Vec::new();
    if handle.seek(SeekFrom::Start(start)).is_ok() {
        let _ = handle.take(max as u64).read_to_end(&mut out);
    }
    out
}

impl Drop for SumoChild {
    fn drop(&mut self) {
        self.stop(Duration::ZERO);
    }
}

/// Where Debian's `sumo` package puts SUMO's data.
pub const DEBIAN_SUMO_HOME: &str = "/usr/share/sumo";

/// A per-process counter so parallel simulators (and parallel scenario
/// builds) get distinct file names.
pub(crate) fn unique_suffix() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static NEXT: AtomicU64 = AtomicU64::new(0);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

/// Loopback address for a port.
pub fn loopback(port: u16) -> SocketAddr {
    SocketAddr::from((Ipv4Addr::LOCALHOST, port))
}
