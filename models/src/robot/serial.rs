//! Small robots on a serial line. The protocol (README "Robots"): 115200 8N1,
//! one command a line ending in `\n`, each answered by one line, `OK[ detail]`
//! or `ERR reason`, within the timeout:
//!
//! ```text
//! HELLO                      -> OK <robot name>     (on connect)
//! FACE <neu|hap|sad|sur|ang|evi|shy|cun>
//! LOOK <azimuth> <elevation> <vergence>             (degrees)
//! POSE <name>                                       (then its MOVEs, then PLAY
//!                                                    when the pose names a sequence)
//! MOVE <part> <ms> <deg> <deg> ...                  (iCub part names and joint order)
//! REST                                              (then its MOVEs)
//! SAY <text>                                        (one line, no newlines)
//! PLAY <sequence>                                   (a named motion: a pose's
//!                                                    sequence, a correction's gesture)
//! ```

use std::io::{Read, Write};
use std::time::{Duration, Instant};
use tutor_engine::robot::{Action, PartMove, RobotError, Sent, Transport};

pub struct SerialTransport {
    path: String,
    baud: u32,
    timeout: Duration,
    port: Option<Box<dyn serialport::SerialPort>>,
    buf: Vec<u8>,
    pub hello: Option<String>,
}

impl SerialTransport {
    pub fn new(path: &str, baud: u32, timeout: Duration) -> Self {
        Self {
            path: path.into(),
            baud,
            timeout,
            port: None,
            buf: Vec::new(),
            hello: None,
        }
    }

    pub fn describe(&self) -> String {
        format!("{} at {} baud", self.path, self.baud)
    }

    fn lost(&mut self, what: String) -> RobotError {
        self.port = None;
        self.buf.clear();
        RobotError::Link(format!("{}: {what}", self.path))
    }

    /// Send one line, read one reply line.
    fn command(&mut self, line: &str) -> Result<Sent, RobotError> {
        let clean: String = line
            .chars()
            .map(|c| if c == '\n' || c == '\r' { ' ' } else { c })
            .collect();
        let Some(port) = self.port.as_mut() else {
            return Err(RobotError::Link(format!("{}: not open", self.path)));
        };
        if let Err(e) = port
            .write_all(format!("{clean}\n").as_bytes())
            .and_then(|_| port.flush())
        {
            return Err(self.lost(format!("write failed: {e}")));
        }
        let deadline = Instant::now() + self.timeout;
        let reply = loop {
            if let Some(i) = self.buf.iter().position(|&b| b == b'\n') {
                let l: Vec<u8> = self.buf.drain(..=i).collect();
                let s = String::from_utf8_lossy(&l).trim().to_string();
                if s.is_empty() {
                    continue;
                }
                break s;
            }
            if Instant::now() >= deadline {
                return Err(self.lost(format!(
                    "no reply to {clean:?} within {} ms",
                    self.timeout.as_millis()
                )));
            }
            let mut chunk = [0u8; 256];
            let port = self.port.as_mut().expect("open");
            match port.read(&mut chunk) {
                Ok(0) => std::thread::sleep(Duration::from_millis(2)),
                Ok(n) => self.buf.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                Err(e) => return Err(self.lost(format!("read failed: {e}"))),
            }
        };
        let sent = Sent {
            target: self.path.clone(),
            command: clean.clone(),
            reply: Some(reply.clone()),
        };
        if reply == "OK" || reply.starts_with("OK ") {
            Ok(sent)
        } else if let Some(reason) = reply.strip_prefix("ERR") {
            Err(RobotError::Refused {
                target: self.path.clone(),
                command: clean,
                reply: reason.trim().to_string(),
                sent: vec![sent],
            })
        } else {
            Err(self.lost(format!("{clean:?} got {reply:?}, not OK or ERR")))
        }
    }

    fn moves(&mut self, head: &str, moves: &[PartMove]) -> Result<Vec<Sent>, RobotError> {
        let mut all = vec![self.command(head)?];
        for m in moves {
            let mut line = format!("MOVE {} {}", m.part, (m.time_s * 1000.0).round() as i64);
            for p in &m.positions {
                line.push_str(&format!(" {p:.1}"));
            }
            match self.command(&line) {
                Ok(s) => all.push(s),
                Err(e) => return Err(e.after(all)),
            }
        }
        Ok(all)
    }
}

impl Transport for SerialTransport {
    fn connect(&mut self, _peer: &str) -> Result<(), RobotError> {
        let port = serialport::new(&self.path, self.baud)
            .timeout(Duration::from_millis(20))
            .open()
            .map_err(|e| RobotError::Link(format!("cannot open {}: {e}", self.path)))?;
        self.port = Some(port);
        self.buf.clear();
        let s = self.command("HELLO")?;
        self.hello = s.reply;
        Ok(())
    }

    fn send(&mut self, action: &Action) -> Result<Vec<Sent>, RobotError> {
        if self.port.is_none() {
            self.connect("robot")?;
        }
        match action {
            Action::Expression { expression } => {
                Ok(vec![self.command(&format!("FACE {}", expression.code()))?])
            }
            Action::Look { gaze } => Ok(vec![self.command(&format!(
                "LOOK {:.1} {:.1} {:.1}",
                gaze.azimuth, gaze.elevation, gaze.vergence
            ))?]),
            Action::ShowPose {
                pose,
                moves,
                sequence,
            } => {
                let mut all = self.moves(&format!("POSE {pose}"), moves)?;
                if let Some(seq) = sequence {
                    match self.command(&format!("PLAY {seq}")) {
                        Ok(s) => all.push(s),
                        Err(e) => return Err(e.after(all)),
                    }
                }
                Ok(all)
            }
            Action::Rest { moves } => self.moves("REST", moves),
            Action::Speak { text } => Ok(vec![self.command(&format!("SAY {text}"))?]),
            Action::Gesture { name } => Ok(vec![self.command(&format!("PLAY {name}"))?]),
        }
    }

    fn close(&mut self) {
        self.port = None;
    }
}
