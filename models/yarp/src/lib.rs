//! A native YARP client in plain `std`, so the tutor talks to iCub without
//! linking YARP (which Debian does not package). Everything here was checked
//! against bytes captured from a real YARP 3.5 (`../shared/reference/yarp.md`):
//! the name server's line protocol, the text carrier, the binary tcp carrier
//! and the Bottle encoding with the float tags that changed in YARP 4.

pub mod bottle;
pub mod carrier;
pub mod name;
pub mod port;

pub use bottle::{Bottle, Dialect, Value};
pub use carrier::{Carrier, Connection};
pub use name::{NameServer, Registration};
pub use port::InputPort;

#[derive(Debug, thiserror::Error)]
pub enum YarpError {
    #[error("name server {addr}: {source}")]
    NameServer {
        addr: String,
        source: std::io::Error,
    },
    #[error("name server {addr}: no port is registered as {port}")]
    NotRegistered { addr: String, port: String },
    #[error("name server {addr}: unexpected reply {reply:?}")]
    NameReply { addr: String, reply: String },
    #[error("port {port} at {addr}: {source}")]
    Port {
        port: String,
        addr: String,
        source: std::io::Error,
    },
    #[error("port {port}: {message}")]
    Protocol { port: String, message: String },
    #[error(transparent)]
    Bottle(#[from] bottle::BottleError),
}
