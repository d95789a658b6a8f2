//! The TraCI connection: a thin blocking shell around the pure codec.
//!
//! Reads wait in short slices (`POLL`) so that a SUMO child that dies is
//! noticed within one slice, whatever the overall reply timeout is: the
//! kernel usually reports the closed socket at once, and the child's exit
//! status is checked on every slice in case it does not.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::{Duration, Instant};

use super::codec::{encode_message, message_length, Command};
use super::command::{Expect, Request};
use super::reply::{parse_replies, Reply};
use crate::error::SumoError;
use crate::process::SumoChild;

/// How often a blocked read wakes up to check the child.
const POLL: Duration = Duration::from_millis(100);

/// A TraCI connection, optionally owning the SUMO process behind it.
#[derive(Debug)]
pub struct TraciClient {
    stream: TcpStream,
    child: Option<SumoChild>,
    reply_timeout: Duration,
}

impl TraciClient {
    /// Connects to `addr`, retrying until `connect_timeout` (SUMO opens its
    /// port a moment after it starts); gives up early if `child` exits.
    pub fn connect(
        addr: SocketAddr,
        mut child: Option<SumoChild>,
        connect_timeout: Duration,
        reply_timeout: Duration,
    ) -> Result<TraciClient, SumoError> {
        let start = Instant::now();
        let stream = loop {
            match TcpStream::connect_timeout(&addr, POLL) {
                Ok(s) => break s,
                Err(e) => {
                    if let Some(c) = child.as_mut() {
                        c.check_alive()?;
                    }
                    if start.elapsed() >= connect_timeout {
                        return Err(SumoError::Connect {
                            addr: addr.to_string(),
                            waited_s: start.elapsed().as_secs_f64(),
                            source: e,
                        });
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        };
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(POLL))?;
        stream.set_write_timeout(Some(reply_timeout.max(POLL)))?;
        Ok(TraciClient {
            stream,
            child,
            reply_timeout,
        })
    }

    /// Sends the requests as one message and returns one reply each. A
    /// refused command is returned as [`Reply::Failed`], not as an error, so
    /// the caller decides which refusals matter.
    pub fn exchange(&mut self, requests: &[Request]) -> Result<Vec<Reply>, SumoError> {
        let commands: Vec<Command> = requests.iter().map(|r| r.command.clone()).collect();
        let expects: Vec<(u8, Expect)> =
            requests.iter().map(|r| (r.command.id, r.expect)).collect();
        let message = encode_message(&commands);
        if let Err(e) = self.stream.write_all(&message) {
            return Err(self.explain(e));
        }
        let mut prefix = [0u8; 4];
        self.read_exact(&mut prefix)?;
        let total = message_length(prefix)?;
        let mut body = vec![0u8; total - 4];
        self.read_exact(&mut body)?;
        Ok(parse_replies(&body, &expects)?)
    }

    /// Like [`TraciClient::exchange`] but a refused command is an error.
    pub fn exchange_ok(&mut self, requests: &[Request]) -> Result<Vec<Reply>, SumoError> {
        let replies = self.exchange(requests)?;
        if let Some(Reply::Failed {
            command_id,
            status,
            message,
        }) = replies.iter().find(|r| matches!(r, Reply::Failed { .. }))
        {
            return Err(SumoError::Refused {
                command_id: *command_id,
                status: *status,
                message: message.clone(),
            });
        }
        Ok(replies)
    }

    /// The SUMO child, if this connection started it.
    pub fn child_mut(&mut self) -> Option<&mut SumoChild> {
        self.child.as_mut()
    }

    /// Takes the child out (for closing it after the connection).
    pub fn take_child(&mut self) -> Option<SumoChild> {
        self.child.take()
    }

    /// The process id of the SUMO child, if any.
    pub fn child_id(&self) -> Option<u32> {
        self.child.as_ref().map(|c| c.id())
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> Result<(), SumoError> {
        let start = Instant::now();
        let mut filled = 0;
        while filled < buf.len() {
            match self.stream.read(&mut buf[filled..]) {
                Ok(0) => return Err(self.closed()),
                Ok(n) => filled += n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    if let Some(c) = self.child.as_mut() {
                        c.check_alive()?;
                    }
                    if start.elapsed() >= self.reply_timeout {
                        return Err(SumoError::Timeout {
                            waited_s: start.elapsed().as_secs_f64(),
                        });
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(self.explain(e)),
            }
        }
        Ok(())
    }

    /// A closed socket: say why if the child has exited.
    fn closed(&mut self) -> SumoError {
        match self.child.as_mut() {
            Some(c) => c
                .wait_exit(Duration::from_millis(500))
                .unwrap_or(SumoError::Closed),
            None => SumoError::Closed,
        }
    }

    fn explain(&mut self, e: std::io::Error) -> SumoError {
        if matches!(
            e.kind(),
            ErrorKind::BrokenPipe | ErrorKind::ConnectionReset | ErrorKind::ConnectionAborted
        ) {
            self.closed()
        } else {
            SumoError::Io(e)
        }
    }
}
