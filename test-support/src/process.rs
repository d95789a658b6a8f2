//! Child processes with a deadline: a hung peer fails the test instead of
//! hanging the suite.

use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// How a waited-for child ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Exited {
    /// It exited by itself.
    Itself(ExitStatus),
    /// It was still running at the deadline and was killed.
    Killed,
}

/// Waits for `child` at most `limit`; kills it past that.
pub fn wait_or_kill(child: &mut Child, limit: Duration) -> Exited {
    let deadline = Instant::now() + limit;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => return Exited::Itself(status),
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                return Exited::Killed;
            }
        }
    }
}
