//! A connection from one of our ports to a YARP port, over the text carrier
//! (lines; what iCub's rpc modules and `yarp read` take) or the tcp carrier
//! (binary Bottles, YARP's default).

use crate::bottle::{self, BinaryReader, Bottle, Dialect};
use crate::YarpError;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Carrier {
    Text,
    Tcp(Dialect),
}

/// Replies larger than this are refused rather than buffered.
const MAX_REPLY: usize = 1 << 20;

pub struct Connection {
    target: String,
    addr: SocketAddr,
    carrier: Carrier,
    reader: BufReader<TcpStream>,
    writer: TcpStream,
}

impl Connection {
    /// Connect as `from` (the sender's port name) to `target` at `addr`.
    pub fn open(
        addr: SocketAddr,
        target: &str,
        from: &str,
        carrier: Carrier,
        timeout: Duration,
    ) -> Result<Self, YarpError> {
        let io = |source| YarpError::Port {
            port: target.into(),
            addr: addr.to_string(),
            source,
        };
        let s = TcpStream::connect_timeout(&addr, timeout).map_err(io)?;
        s.set_nodelay(true).map_err(io)?;
        s.set_read_timeout(Some(timeout)).map_err(io)?;
        s.set_write_timeout(Some(timeout)).map_err(io)?;
        let writer = s.try_clone().map_err(io)?;
        let mut c = Self {
            target: target.into(),
            addr,
            carrier,
            reader: BufReader::new(s),
            writer,
        };
        c.handshake(from)?;
        Ok(c)
    }

    pub fn target(&self) -> &str {
        &self.target
    }

    fn io(&self, source: std::io::Error) -> YarpError {
        YarpError::Port {
            port: self.target.clone(),
            addr: self.addr.to_string(),
            source,
        }
    }

    fn protocol(&self, message: impl Into<String>) -> YarpError {
        YarpError::Protocol {
            port: self.target.clone(),
            message: message.into(),
        }
    }

    fn handshake(&mut self, from: &str) -> Result<(), YarpError> {
        match self.carrier {
            Carrier::Text => {
                self.send(format!("CONNECT {from}\r\n").as_bytes())?;
                let line = self.line()?;
                if !line.starts_with("Welcome") {
                    return Err(self.protocol(format!("expected 'Welcome', got {line:?}")));
                }
            }
            Carrier::Tcp(_) => {
                // 'YA' int32(7777 + 3 + 128: acks) 'RP', then the sender's name.
                let mut hdr = vec![0x59, 0x41];
                hdr.extend_from_slice(&((7777 + 3 + 128) as u32).to_le_bytes());
                hdr.extend_from_slice(b"RP");
                let name = format!("{from}\0");
                hdr.extend_from_slice(&(name.len() as i32).to_le_bytes());
                hdr.extend_from_slice(name.as_bytes());
                self.send(&hdr)?;
                let mut reply = [0u8; 8];
                self.reader.read_exact(&mut reply).map_err(|e| self.io(e))?;
                if &reply[..2] != b"YA" || &reply[6..] != b"RP" {
                    return Err(self.protocol(format!("bad tcp handshake reply {reply:02x?}")));
                }
            }
        }
        Ok(())
    }

    fn send(&mut self, b: &[u8]) -> Result<(), YarpError> {
        self.writer.write_all(b).map_err(|e| self.io(e))?;
        self.writer.flush().map_err(|e| self.io(e))
    }

    fn line(&mut self) -> Result<String, YarpError> {
        let mut line = String::new();
        let n = (&mut self.reader)
            .take(MAX_REPLY as u64)
            .read_line(&mut line)
            .map_err(|e| self.io(e))?;
        if n == 0 {
            return Err(self.io(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "the port closed the connection",
            )));
        }
        Ok(line.trim_end_matches(['\r', '\n']).to_string())
    }

    /// The tcp carrier's framed message: index header, the command block
    /// (`~D` one-way, `~d` reply wanted) and the Bottle.
    fn tcp_message(b: &Bottle, reply: bool, d: Dialect) -> Vec<u8> {
        let body = bottle::to_binary(b, d);
        let cmd = [0, 0, 0, 0, 0x7e, if reply { b'd' } else { b'D' }, 0, 1];
        let mut m = vec![0x59, 0x41, 10, 0, 0, 0, b'R', b'P', 2, 1];
        m.extend_from_slice(&[0xff; 8]);
        m.extend_from_slice(&(cmd.len() as i32).to_le_bytes());
        m.extend_from_slice(&(body.len() as i32).to_le_bytes());
        m.extend_from_slice(&0i32.to_le_bytes());
        m.extend_from_slice(&cmd);
        m.extend_from_slice(&body);
        m
    }

    fn read_ack(&mut self) -> Result<(), YarpError> {
        let mut ack = [0u8; 8];
        self.reader.read_exact(&mut ack).map_err(|e| self.io(e))?;
        if &ack[..2] != b"YA" || &ack[6..] != b"RP" {
            return Err(self.protocol(format!("bad ack {ack:02x?}")));
        }
        Ok(())
    }

    /// One-way data.
    pub fn write(&mut self, b: &Bottle) -> Result<(), YarpError> {
        match self.carrier {
            Carrier::Text => {
                let msg = format!("D\n{}\n", bottle::to_text(b));
                self.send(msg.as_bytes())
            }
            Carrier::Tcp(d) => {
                self.send(&Self::tcp_message(b, false, d))?;
                self.read_ack()
            }
        }
    }

    /// A command and its reply (what `yarp rpc` does).
    pub fn rpc(&mut self, b: &Bottle) -> Result<Bottle, YarpError> {
        match self.carrier {
            Carrier::Text => {
                let msg = format!("d\n{}\n", bottle::to_text(b));
                self.send(msg.as_bytes())?;
                let line = self.line()?;
                Ok(bottle::from_text(&line)?)
            }
            Carrier::Tcp(d) => {
                self.send(&Self::tcp_message(b, true, d))?;
                let mut r = BinaryReader::new(&mut self.reader, d, MAX_REPLY);
                let reply = r.read_bottle()?;
                self.read_ack()?;
                Ok(reply)
            }
        }
    }

    /// Say goodbye so the peer drops the connection cleanly.
    pub fn close(mut self) {
        let _ = match self.carrier {
            Carrier::Text => self.send(b"q\n"),
            Carrier::Tcp(_) => Ok(()),
        };
        let _ = self.writer.shutdown(std::net::Shutdown::Both);
    }
}
