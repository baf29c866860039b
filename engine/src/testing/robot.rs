//! A FAKE robot link: a [`Transport`] whose peers can be switched off and on,
//! for the supervisor's tests and the robot contracts.

use crate::robot::supervisor::Transport;
use crate::robot::{Action, RobotError, Sent};
use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};

#[derive(Debug, Default)]
struct Link {
    down: BTreeSet<String>,
    sent: Vec<String>,
}

/// FAKE transport with two peers: `face` carries expressions, `body`
/// everything else (the hub is `supervisor::HUB`). A peer that is switched
/// off refuses to connect and to send, as a closed port would. Clones share
/// the link, so a test keeps one to switch peers and read what was sent.
#[derive(Debug, Clone, Default)]
pub struct FakeTransport {
    link: Arc<Mutex<Link>>,
}

impl FakeTransport {
    pub fn new() -> Self {
        Self::default()
    }

    /// Switch `peer` on or off.
    pub fn set_up(&self, peer: &str, up: bool) {
        let mut l = self.link.lock().expect("fake link lock");
        if up {
            l.down.remove(peer);
        } else {
            l.down.insert(peer.into());
        }
    }

    /// The label of every action carried, in order.
    pub fn sent(&self) -> Vec<String> {
        self.link.lock().expect("fake link lock").sent.clone()
    }

    fn up(&self, peer: &str) -> bool {
        !self
            .link
            .lock()
            .expect("fake link lock")
            .down
            .contains(peer)
    }
}

impl Transport for FakeTransport {
    fn connect(&mut self, peer: &str) -> Result<(), RobotError> {
        if self.up(peer) {
            Ok(())
        } else {
            Err(RobotError::Link(format!("{peer} is off")))
        }
    }

    fn peer(&self, a: &Action) -> String {
        match a {
            Action::Expression { .. } => "face".into(),
            _ => "body".into(),
        }
    }

    fn send(&mut self, a: &Action) -> Result<Vec<Sent>, RobotError> {
        let p = self.peer(a);
        self.connect(&p)?;
        let label = a.label();
        self.link
            .lock()
            .expect("fake link lock")
            .sent
            .push(label.clone());
        Ok(vec![Sent {
            target: p,
            command: label,
            reply: Some("ok".into()),
        }])
    }
}
