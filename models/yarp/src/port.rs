//! One of our own ports: registered with the name server at a socket we
//! listen on, as `type text`, so any YARP sender (`yarp write`, `yarp connect
//! /x /tutor/in`) reaches it with the text carrier. Bottles it receives come
//! out of `recv`; a command that wants a reply gets `[ok]`.

use crate::bottle::{self, Bottle};
use crate::name::NameServer;
use crate::YarpError;
use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

pub struct InputPort {
    name: String,
    ns: NameServer,
    port: u16,
    rx: mpsc::Receiver<Bottle>,
    stop: Arc<AtomicBool>,
}

impl InputPort {
    pub fn open(ns: &NameServer, name: &str, ip: &str) -> Result<Self, YarpError> {
        let io = |source| YarpError::Port {
            port: name.into(),
            addr: format!("{ip}:0"),
            source,
        };
        let listener = TcpListener::bind((ip, 0)).map_err(io)?;
        let port = listener.local_addr().map_err(io)?.port();
        ns.register(name, "text", ip, port)?;
        let (tx, rx) = mpsc::channel();
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = stop.clone();
        std::thread::spawn(move || {
            for s in listener.incoming() {
                if stop2.load(Ordering::Relaxed) {
                    break;
                }
                let Ok(s) = s else { continue };
                let tx = tx.clone();
                std::thread::spawn(move || serve(s, tx));
            }
        });
        Ok(Self {
            name: name.into(),
            ns: ns.clone(),
            port,
            rx,
            stop,
        })
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn socket_port(&self) -> u16 {
        self.port
    }

    /// Registered at the name server now (it may have restarted and lost us).
    pub fn registered(&self) -> Result<bool, YarpError> {
        match self.ns.query(&self.name) {
            Ok(r) => Ok(r.port == self.port),
            Err(YarpError::NotRegistered { .. }) => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// Register again, after a name server restart.
    pub fn reregister(&self, ip: &str) -> Result<(), YarpError> {
        self.ns
            .register(&self.name, "text", ip, self.port)
            .map(|_| ())
    }

    pub fn recv(&self, timeout: Duration) -> Option<Bottle> {
        self.rx.recv_timeout(timeout).ok()
    }
}

impl Drop for InputPort {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        let _ = self.ns.unregister(&self.name);
        // Wake the accept loop so it sees the flag.
        let _ = TcpStream::connect_timeout(
            &std::net::SocketAddr::from(([127, 0, 0, 1], self.port)),
            Duration::from_millis(100),
        );
    }
}

fn serve(s: TcpStream, tx: mpsc::Sender<Bottle>) {
    let Ok(mut w) = s.try_clone() else { return };
    let mut r = BufReader::new(s);
    let mut line = String::new();
    let mut read = |line: &mut String| {
        line.clear();
        matches!(r.read_line(line), Ok(n) if n > 0)
    };
    if !read(&mut line) || !line.starts_with("CONNECT ") {
        return;
    }
    let from = line["CONNECT ".len()..].trim().to_string();
    if w.write_all(format!("Welcome {from}\r\n").as_bytes())
        .is_err()
    {
        return;
    }
    while read(&mut line) {
        let cmd = line.trim().to_string();
        let wants_reply = match cmd.as_str() {
            "d" => true,
            "D" => false,
            "q" => return,
            _ => continue,
        };
        if !read(&mut line) {
            return;
        }
        if let Ok(b) = bottle::from_text(line.trim_end()) {
            let _ = tx.send(b);
        }
        if wants_reply && w.write_all(b"[ok]\r\n").is_err() {
            return;
        }
    }
}
