//! Child processes with a deadline: a hung peer fails the test instead of
//! hanging the suite.

use std::io::Write;
use std::process::{Child, Command, ExitStatus, Output, Stdio};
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

/// Runs `program` with `args`, `stdin` written to its standard input (then
/// closed), and returns what it printed and how it exited.
pub fn output_of(program: &str, args: &[&str], stdin: Option<&[u8]>) -> Output {
    let mut child = Command::new(program)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{program} starts: {e}"));
    let mut input = child.stdin.take().expect("a piped stdin");
    if let Some(bytes) = stdin {
        input.write_all(bytes).expect("the child reads its stdin");
    }
    drop(input);
    child.wait_with_output().expect("the child's output")
}
