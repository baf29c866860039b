//! The YARP name server: one line `NAME_SERVER <cmd>` a TCP connection, the
//! reply read until `*** end of message`.

use crate::YarpError;
use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::Duration;

#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Registration {
    pub name: String,
    pub ip: String,
    pub port: u16,
    /// The carrier the port asks senders to use: `tcp` or `text`.
    pub carrier: String,
}

impl Registration {
    pub fn addr(&self) -> Result<SocketAddr, YarpError> {
        (self.ip.as_str(), self.port)
            .to_socket_addrs()
            .ok()
            .and_then(|mut a| a.next())
            .ok_or_else(|| YarpError::NameReply {
                addr: self.ip.clone(),
                reply: format!(
                    "{} has no usable address {}:{}",
                    self.name, self.ip, self.port
                ),
            })
    }
}

#[derive(Debug, Clone)]
pub struct NameServer {
    pub addr: String,
    pub timeout: Duration,
}

impl NameServer {
    pub fn new(addr: impl Into<String>) -> Self {
        Self {
            addr: addr.into(),
            timeout: Duration::from_millis(1000),
        }
    }

    /// Where YARP itself would look: `yarp conf` writes `HOST PORT` to
    /// `$YARP_CONFIG_HOME/yarp.conf` (else `~/.config/yarp/yarp.conf`);
    /// 127.0.0.1:10000 when there is none.
    pub fn from_yarp_conf() -> Self {
        let home = std::env::var_os("YARP_CONFIG_HOME")
            .map(std::path::PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME").map(|h| std::path::PathBuf::from(h).join(".config/yarp"))
            });
        let conf = home.and_then(|h| std::fs::read_to_string(h.join("yarp.conf")).ok());
        let addr = conf
            .and_then(|c| {
                let mut w = c.split_whitespace();
                Some(format!("{}:{}", w.next()?, w.next()?.parse::<u16>().ok()?))
            })
            .unwrap_or_else(|| "127.0.0.1:10000".into());
        Self::new(addr)
    }

    fn io(&self, source: std::io::Error) -> YarpError {
        YarpError::NameServer {
            addr: self.addr.clone(),
            source,
        }
    }

    /// Send one command; the reply's lines, without the end marker.
    pub fn command(&self, cmd: &str) -> Result<Vec<String>, YarpError> {
        let addr = self
            .addr
            .to_socket_addrs()
            .map_err(|e| self.io(e))?
            .next()
            .ok_or_else(|| self.io(std::io::Error::other("no address")))?;
        let s = TcpStream::connect_timeout(&addr, self.timeout).map_err(|e| self.io(e))?;
        s.set_read_timeout(Some(self.timeout))
            .map_err(|e| self.io(e))?;
        s.set_write_timeout(Some(self.timeout))
            .map_err(|e| self.io(e))?;
        (&s).write_all(format!("NAME_SERVER {cmd}\n").as_bytes())
            .map_err(|e| self.io(e))?;
        let mut lines = Vec::new();
        let mut r = BufReader::new(s);
        loop {
            let mut line = String::new();
            let n = r.read_line(&mut line).map_err(|e| self.io(e))?;
            if n == 0 {
                return Err(self.io(std::io::Error::new(
                    std::io::ErrorKind::UnexpectedEof,
                    format!("the reply to {cmd:?} ended before '*** end of message'"),
                )));
            }
            let line = line.trim_end();
            if line.starts_with("*** end of message") {
                return Ok(lines);
            }
            lines.push(line.to_string());
        }
    }

    fn registration(&self, lines: &[String]) -> Option<Registration> {
        lines.iter().find_map(|l| parse_registration(l))
    }

    /// Where a port is; `NotRegistered` when nobody holds the name.
    pub fn query(&self, port: &str) -> Result<Registration, YarpError> {
        let lines = self.command(&format!("query {port}"))?;
        self.registration(&lines)
            .ok_or_else(|| YarpError::NotRegistered {
                addr: self.addr.clone(),
                port: port.into(),
            })
    }

    /// Register `port` at a socket we listen on, asking senders for `carrier`.
    pub fn register(
        &self,
        port: &str,
        carrier: &str,
        ip: &str,
        number: u16,
    ) -> Result<Registration, YarpError> {
        let lines = self.command(&format!("register {port} {carrier} {ip} {number}"))?;
        self.registration(&lines)
            .ok_or_else(|| YarpError::NameReply {
                addr: self.addr.clone(),
                reply: lines.join(" | "),
            })
    }

    pub fn unregister(&self, port: &str) -> Result<(), YarpError> {
        self.command(&format!("unregister {port}")).map(|_| ())
    }

    pub fn list(&self) -> Result<Vec<Registration>, YarpError> {
        Ok(self
            .command("list")?
            .iter()
            .filter_map(|l| parse_registration(l))
            .collect())
    }
}

/// `registration name /p ip 127.0.0.1 port 10003 type tcp`
pub fn parse_registration(line: &str) -> Option<Registration> {
    let w: Vec<&str> = line.split_whitespace().collect();
    let field = |k: &str| w.iter().position(|x| *x == k).and_then(|i| w.get(i + 1));
    if w.first() != Some(&"registration") {
        return None;
    }
    Some(Registration {
        name: field("name")?.to_string(),
        ip: field("ip")?.to_string(),
        port: field("port")?.parse().ok()?,
        carrier: field("type")?.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn registration_lines_parse() {
        assert_eq!(
            parse_registration("registration name /py/auto ip 127.0.0.1 port 10003 type tcp"),
            Some(Registration {
                name: "/py/auto".into(),
                ip: "127.0.0.1".into(),
                port: 10003,
                carrier: "tcp".into()
            })
        );
        assert_eq!(
            parse_registration("fallback ip 224.2.1.1 port 10000 type mcast"),
            None
        );
        assert_eq!(
            parse_registration("registration name /x ip 1.2.3.4 port nope type tcp"),
            None
        );
    }
}
