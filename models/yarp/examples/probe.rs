//! `cargo run --example probe -- PORT [text|tcp3|tcp4] [rpc] BOTTLE...`: send a
//! Bottle to a YARP port through the name server from `yarp conf` and print
//! any reply. A hand tool for poking a robot's ports.
use std::time::Duration;
use tutor_yarp::{bottle, Carrier, Connection, Dialect, NameServer};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [port, carrier, mode, rest @ ..] = args.as_slice() else {
        return Err("usage: probe PORT text|tcp3|tcp4 write|rpc BOTTLE...".into());
    };
    let carrier = match carrier.as_str() {
        "text" => Carrier::Text,
        "tcp3" => Carrier::Tcp(Dialect::Yarp3),
        "tcp4" => Carrier::Tcp(Dialect::Yarp4),
        c => return Err(format!("unknown carrier {c}").into()),
    };
    let ns = NameServer::from_yarp_conf();
    let reg = ns.query(port)?;
    let b = bottle::from_text(&rest.join(" "))?;
    let mut c = Connection::open(
        reg.addr()?,
        port,
        "/probe/out",
        carrier,
        Duration::from_secs(2),
    )?;
    if mode == "rpc" {
        println!("{}", bottle::to_text(&c.rpc(&b)?));
    } else {
        c.write(&b)?;
    }
    c.close();
    Ok(())
}
