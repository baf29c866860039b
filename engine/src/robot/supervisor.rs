//! A robot link on its own thread: actions queue in, reports come out, and a
//! lost peer is retried with exponential backoff while the session goes on.
//! Peers fail apart: iCub's face module can be gone while its arms still
//! move, so only the actions for a lost peer wait. Meanwhile its state
//! actions (face, gaze, posture) are kept, the newest per slot, and replayed
//! when it comes back.

use super::{Action, LinkState, RobotDriver, RobotError, RobotReport, Sent};
use std::collections::BTreeMap;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The peer the idle health check is about (a YARP name server).
pub const HUB: &str = "hub";

/// The wire side of a driver: YARP ports, a serial line.
pub trait Transport: Send + 'static {
    /// (Re)establish the link to one peer (or the `HUB`): reach it, register
    /// our ports.
    fn connect(&mut self, peer: &str) -> Result<(), RobotError>;
    /// Which peer carries an action (one for a serial line).
    fn peer(&self, _action: &Action) -> String {
        "robot".into()
    }
    /// Carry out one action; the commands it sent and their replies.
    fn send(&mut self, action: &Action) -> Result<Vec<Sent>, RobotError>;
    /// Is the hub still there? Called when idle (a name server restart is only
    /// noticed this way). A failure holds up no action by itself.
    fn check(&mut self) -> Result<(), RobotError> {
        Ok(())
    }
    fn close(&mut self) {}
}

#[derive(Debug, Clone)]
pub struct Backoff {
    pub first: Duration,
    pub max: Duration,
    /// How often a healthy idle link is checked.
    pub check_every: Duration,
}

impl Default for Backoff {
    fn default() -> Self {
        Self {
            first: Duration::from_millis(250),
            max: Duration::from_secs(4),
            check_every: Duration::from_secs(1),
        }
    }
}

impl Backoff {
    pub fn delay(&self, attempt: u32) -> Duration {
        let d = self
            .first
            .saturating_mul(1u32 << attempt.saturating_sub(1).min(16));
        d.min(self.max)
    }
}

enum Cmd {
    Act(Action),
    Flush(Sender<()>),
    Quit,
}

pub struct Supervised {
    kind: String,
    describe: String,
    tx: Sender<Cmd>,
    reports: Receiver<RobotReport>,
    link: Arc<Mutex<LinkState>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

/// A peer that is down: which try is next, when, and why.
struct Down {
    attempt: u32,
    at: Instant,
    error: String,
    /// Its state actions, the newest per slot.
    pending: BTreeMap<&'static str, Action>,
}

struct Worker<T: Transport> {
    t: T,
    backoff: Backoff,
    out: Sender<RobotReport>,
    link: Arc<Mutex<LinkState>>,
    down: BTreeMap<String, Down>,
}

impl<T: Transport> Worker<T> {
    fn publish(&mut self) {
        let l = if self.down.is_empty() {
            LinkState::Connected
        } else {
            let error = self
                .down
                .iter()
                .map(|(p, d)| format!("{p}: {}", d.error))
                .collect::<Vec<_>>()
                .join("; ");
            let now = Instant::now();
            LinkState::Retrying {
                error,
                attempt: self.down.values().map(|d| d.attempt).max().unwrap_or(1),
                retry_in_ms: self
                    .down
                    .values()
                    .map(|d| d.at.saturating_duration_since(now).as_millis() as u64)
                    .min()
                    .unwrap_or(0),
            }
        };
        let mut cur = self.link.lock().expect("link lock");
        let changed = match (&*cur, &l) {
            (
                LinkState::Retrying {
                    error: a,
                    attempt: x,
                    ..
                },
                LinkState::Retrying {
                    error: b,
                    attempt: y,
                    ..
                },
            ) => a != b || x != y,
            (a, b) => a != b,
        };
        if changed {
            *cur = l.clone();
            drop(cur);
            let _ = self.out.send(RobotReport::Link { link: l });
        }
    }

    fn lost(&mut self, peer: &str, error: String) {
        let attempt = self.down.get(peer).map(|d| d.attempt + 1).unwrap_or(1);
        let wait = self.backoff.delay(attempt);
        tracing::warn!(%error, peer, attempt, "robot link lost");
        let pending = self
            .down
            .remove(peer)
            .map(|d| d.pending)
            .unwrap_or_default();
        self.down.insert(
            peer.to_string(),
            Down {
                attempt,
                at: Instant::now() + wait,
                error,
                pending,
            },
        );
        self.publish();
    }

    fn keep(&mut self, peer: &str, a: &Action) {
        if let (true, Some(d)) = (a.is_state(), self.down.get_mut(peer)) {
            d.pending.insert(a.slot(), a.clone());
        }
    }

    fn act(&mut self, a: Action) {
        let peer = self.t.peer(&a);
        if let Some(d) = self.down.get(&peer) {
            let reason = format!("link down: {}", d.error);
            self.keep(&peer, &a);
            let _ = self.out.send(RobotReport::Skipped { action: a, reason });
            return;
        }
        let t0 = Instant::now();
        match self.t.send(&a) {
            Ok(sent) => {
                let ms = t0.elapsed().as_secs_f64() * 1000.0;
                let _ = self.out.send(RobotReport::Done {
                    action: a,
                    sent,
                    ms,
                });
            }
            Err(RobotError::Refused { reply, sent, .. }) => {
                let _ = self.out.send(RobotReport::Refused {
                    action: a,
                    sent,
                    reason: reply,
                });
            }
            Err(e) => {
                let reason = e.to_string();
                self.lost(&peer, reason.clone());
                self.keep(&peer, &a);
                let _ = self.out.send(RobotReport::Skipped { action: a, reason });
            }
        }
    }

    /// Try every peer whose time has come.
    fn retry_due(&mut self) {
        let now = Instant::now();
        let due: Vec<String> = self
            .down
            .iter()
            .filter(|(_, d)| d.at <= now)
            .map(|(p, _)| p.clone())
            .collect();
        for peer in due {
            match self.t.connect(&peer) {
                Ok(()) => {
                    let d = self.down.remove(&peer).expect("down");
                    self.publish();
                    let n = d.pending.len();
                    for (_, a) in d.pending {
                        self.act(a);
                    }
                    if n > 0 && !self.down.contains_key(&peer) {
                        let _ = self.out.send(RobotReport::Restored { actions: n });
                    }
                }
                Err(e) => self.lost(&peer, e.to_string()),
            }
        }
    }

    fn run(mut self, rx: Receiver<Cmd>) {
        match self.t.connect(HUB) {
            Ok(()) => self.publish(),
            Err(e) => self.lost(HUB, e.to_string()),
        }
        let mut next_check = Instant::now() + self.backoff.check_every;
        loop {
            let wake = self
                .down
                .values()
                .map(|d| d.at)
                .min()
                .unwrap_or(next_check)
                .min(next_check);
            let timeout = wake.saturating_duration_since(Instant::now());
            match rx.recv_timeout(timeout) {
                Ok(Cmd::Act(a)) => {
                    self.retry_due();
                    self.act(a)
                }
                Ok(Cmd::Flush(done)) => {
                    let _ = done.send(());
                }
                Ok(Cmd::Quit) | Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {
                    self.retry_due();
                    if Instant::now() >= next_check {
                        if !self.down.contains_key(HUB) {
                            if let Err(e) = self.t.check() {
                                self.lost(HUB, e.to_string());
                            }
                        }
                        next_check = Instant::now() + self.backoff.check_every;
                    }
                }
            }
        }
        self.t.close();
        *self.link.lock().expect("link lock") = LinkState::Closed;
        let _ = self.out.send(RobotReport::Link {
            link: LinkState::Closed,
        });
    }
}

impl Supervised {
    pub fn start<T: Transport>(kind: &str, describe: String, t: T, backoff: Backoff) -> Self {
        let (tx, rx) = mpsc::channel();
        let (out, reports) = mpsc::channel();
        let link = Arc::new(Mutex::new(LinkState::Retrying {
            error: "connecting".into(),
            attempt: 0,
            retry_in_ms: 0,
        }));
        let w = Worker {
            t,
            backoff,
            out,
            link: link.clone(),
            down: BTreeMap::new(),
        };
        let thread = std::thread::Builder::new()
            .name(format!("robot-{kind}"))
            .spawn(move || w.run(rx))
            .expect("spawn robot thread");
        Self {
            kind: kind.into(),
            describe,
            tx,
            reports,
            link,
            thread: Some(thread),
        }
    }
}

impl RobotDriver for Supervised {
    fn kind(&self) -> &str {
        &self.kind
    }

    fn describe(&self) -> String {
        self.describe.clone()
    }

    fn act(&mut self, action: Action) {
        let _ = self.tx.send(Cmd::Act(action));
    }

    fn poll(&mut self) -> Vec<RobotReport> {
        self.reports.try_iter().collect()
    }

    fn flush(&mut self, timeout: Duration) -> Vec<RobotReport> {
        let (done, wait) = mpsc::channel();
        if self.tx.send(Cmd::Flush(done)).is_ok() {
            let _ = wait.recv_timeout(timeout);
        }
        self.poll()
    }

    fn link(&self) -> LinkState {
        self.link.lock().expect("link lock").clone()
    }
}

impl Drop for Supervised {
    fn drop(&mut self) {
        let _ = self.tx.send(Cmd::Quit);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Expression;
    use crate::testing::FakeTransport;

    fn face(e: Expression) -> Action {
        Action::Expression { expression: e }
    }

    #[test]
    fn a_lost_peer_is_retried_and_the_newest_state_replayed() {
        let link = FakeTransport::new();
        let fast = Backoff {
            first: Duration::from_millis(20),
            max: Duration::from_millis(50),
            check_every: Duration::from_millis(20),
        };
        let mut d = Supervised::start("test", "flaky".into(), link.clone(), fast);
        d.act(face(Expression::Happy));
        d.flush(Duration::from_secs(1));
        assert_eq!(d.link(), LinkState::Connected);
        link.set_up("face", false);
        d.act(face(Expression::Sad));
        d.act(face(Expression::Shy));
        // The other peer is not held up.
        d.act(Action::Speak { text: "hi".into() });
        let r = d.flush(Duration::from_secs(1));
        assert!(matches!(d.link(), LinkState::Retrying { .. }), "{r:?}");
        assert_eq!(
            r.iter()
                .filter(|r| matches!(r, RobotReport::Skipped { .. }))
                .count(),
            2
        );
        link.set_up("face", true);
        let t0 = Instant::now();
        while d.link() != LinkState::Connected && t0.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(10));
        }
        let r = d.flush(Duration::from_secs(1));
        assert_eq!(d.link(), LinkState::Connected);
        assert!(r.contains(&RobotReport::Restored { actions: 1 }), "{r:?}");
        // The face now is the last one asked for; the sad one was never shown.
        assert_eq!(
            link.sent(),
            ["expression hap", "speak \"hi\"", "expression shy"]
        );
    }

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let b = Backoff::default();
        let ms: Vec<u128> = (1..=6).map(|a| b.delay(a).as_millis()).collect();
        assert_eq!(ms, [250, 500, 1000, 2000, 4000, 4000]);
    }
}
