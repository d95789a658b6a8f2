//! A real mosquitto broker on loopback.

use crate::scratch::Scratch;
use crate::tools::require_tool;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A mosquitto broker on `127.0.0.1:port`, killed on drop.
#[derive(Debug)]
pub struct Mosquitto {
    child: Child,
    /// Its port.
    pub port: u16,
    _scratch: Scratch,
}

impl Mosquitto {
    /// Starts one on `port` (Nagle off, as the bench runs it: timing
    /// figures measure the broker, not the delayed ACK) and waits until it
    /// accepts connections; `None` (a SKIPPED line) where mosquitto is
    /// missing and not required.
    pub fn start(test: &str, port: u16) -> Option<Mosquitto> {
        Self::start_with(test, port, "")
    }

    /// As [`Mosquitto::start`], with `extra` lines in its config (e.g. a
    /// TLS listener).
    pub fn start_with(test: &str, port: u16, extra: &str) -> Option<Mosquitto> {
        let binary = require_tool(test, "mosquitto", "mosquitto")?;
        let scratch = Scratch::new("mosquitto");
        let conf = scratch.write(
            "mosquitto.conf",
            format!(
                "listener {port} 127.0.0.1\nallow_anonymous true\npersistence false\n\
                 set_tcp_nodelay true\n{extra}"
            ),
        );
        let child = Command::new(binary)
            .arg("-c")
            .arg(&conf)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("mosquitto starts");
        let mut broker = Mosquitto {
            child,
            port,
            _scratch: scratch,
        };
        let deadline = Instant::now() + Duration::from_secs(5);
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            if Instant::now() > deadline || broker.child.try_wait().ok().flatten().is_some() {
                panic!("{test}: mosquitto did not listen on {port}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Some(broker)
    }

    /// Kills it (the broker going away mid-run).
    pub fn kill(mut self) {
        self.stop();
    }

    fn stop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Mosquitto {
    fn drop(&mut self) {
        self.stop();
    }
}
