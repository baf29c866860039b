//! A robot link on its own thread: actions queue in, reports come out, and a
//! lost peer is retried with exponential backoff while the session goes on.
//! While the link is down, state actions (face, gaze, posture) are kept, the
//! newest per slot, and replayed when it comes back.

use super::{Action, LinkState, RobotDriver, RobotError, RobotReport, Sent};
use std::collections::BTreeMap;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The wire side of a driver: YARP ports, a serial line.
pub trait Transport: Send + 'static {
    /// (Re)establish the link: reach the peer, register our ports.
    fn connect(&mut self) -> Result<(), RobotError>;
    /// Carry out one action; the commands it sent and their replies.
    fn send(&mut self, action: &Action) -> Result<Vec<Sent>, RobotError>;
    /// Is the link still up? Called when idle (a name server restart is only
    /// noticed this way). The default trusts the last send.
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

struct Worker<T: Transport> {
    t: T,
    backoff: Backoff,
    out: Sender<RobotReport>,
    link: Arc<Mutex<LinkState>>,
    down: Option<(u32, Instant, String)>,
    pending: BTreeMap<&'static str, Action>,
}

impl<T: Transport> Worker<T> {
    fn set_link(&mut self, l: LinkState) {
        let mut cur = self.link.lock().expect("link lock");
        if *cur != l {
            *cur = l.clone();
            drop(cur);
            let _ = self.out.send(RobotReport::Link { link: l });
        }
    }

    fn lost(&mut self, error: String) {
        let attempt = self.down.as_ref().map(|d| d.0 + 1).unwrap_or(1);
        let wait = self.backoff.delay(attempt);
        tracing::warn!(%error, attempt, "robot link lost");
        self.down = Some((attempt, Instant::now() + wait, error.clone()));
        self.set_link(LinkState::Retrying {
            error,
            attempt,
            retry_in_ms: wait.as_millis() as u64,
        });
    }

    fn act(&mut self, a: Action) {
        if let Some((_, _, error)) = &self.down {
            let reason = format!("link down: {error}");
            if a.is_state() {
                self.pending.insert(a.slot(), a.clone());
            }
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
                if a.is_state() {
                    self.pending.insert(a.slot(), a.clone());
                }
                let _ = self.out.send(RobotReport::Skipped {
                    action: a,
                    reason: reason.clone(),
                });
                self.lost(reason);
            }
        }
    }

    fn retry(&mut self) {
        match self.t.connect() {
            Ok(()) => {
                self.down = None;
                self.set_link(LinkState::Connected);
                let replay = std::mem::take(&mut self.pending);
                let n = replay.len();
                for (_, a) in replay {
                    self.act(a);
                }
                if n > 0 && self.down.is_none() {
                    let _ = self.out.send(RobotReport::Restored { actions: n });
                }
            }
            Err(e) => self.lost(e.to_string()),
        }
    }

    fn run(mut self, rx: Receiver<Cmd>) {
        match self.t.connect() {
            Ok(()) => self.set_link(LinkState::Connected),
            Err(e) => self.lost(e.to_string()),
        }
        let mut next_check = Instant::now() + self.backoff.check_every;
        loop {
            let wake = match &self.down {
                Some((_, at, _)) => *at,
                None => next_check,
            };
            let timeout = wake.saturating_duration_since(Instant::now());
            match rx.recv_timeout(timeout) {
                Ok(Cmd::Act(a)) => {
                    if self.down.as_ref().is_some_and(|d| Instant::now() >= d.1) {
                        self.retry();
                    }
                    self.act(a)
                }
                Ok(Cmd::Flush(done)) => {
                    let _ = done.send(());
                }
                Ok(Cmd::Quit) | Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {
                    if self.down.is_some() {
                        self.retry();
                    } else {
                        if let Err(e) = self.t.check() {
                            self.lost(e.to_string());
                        }
                        next_check = Instant::now() + self.backoff.check_every;
                    }
                }
            }
        }
        self.t.close();
        self.set_link(LinkState::Closed);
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
            down: None,
            pending: BTreeMap::new(),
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
    use std::sync::atomic::{AtomicBool, Ordering};

    /// A transport whose peer can be switched off and on.
    struct Flaky {
        up: Arc<AtomicBool>,
        got: Arc<Mutex<Vec<String>>>,
    }

    impl Transport for Flaky {
        fn connect(&mut self) -> Result<(), RobotError> {
            if self.up.load(Ordering::SeqCst) {
                Ok(())
            } else {
                Err(RobotError::Link("peer is off".into()))
            }
        }
        fn send(&mut self, a: &Action) -> Result<Vec<Sent>, RobotError> {
            self.connect()?;
            self.got.lock().unwrap().push(a.label());
            Ok(vec![])
        }
    }

    fn face(e: Expression) -> Action {
        Action::Expression { expression: e }
    }

    #[test]
    fn a_lost_peer_is_retried_and_the_newest_state_replayed() {
        let up = Arc::new(AtomicBool::new(true));
        let got = Arc::new(Mutex::new(vec![]));
        let fast = Backoff {
            first: Duration::from_millis(20),
            max: Duration::from_millis(50),
            check_every: Duration::from_millis(20),
        };
        let t = Flaky {
            up: up.clone(),
            got: got.clone(),
        };
        let mut d = Supervised::start("test", "flaky".into(), t, fast);
        d.act(face(Expression::Happy));
        d.flush(Duration::from_secs(1));
        assert_eq!(d.link(), LinkState::Connected);
        up.store(false, Ordering::SeqCst);
        d.act(face(Expression::Sad));
        d.act(face(Expression::Shy));
        d.act(Action::Speak { text: "hi".into() });
        let r = d.flush(Duration::from_secs(1));
        assert!(matches!(d.link(), LinkState::Retrying { .. }), "{r:?}");
        assert_eq!(
            r.iter()
                .filter(|r| matches!(r, RobotReport::Skipped { .. }))
                .count(),
            3
        );
        up.store(true, Ordering::SeqCst);
        let t0 = Instant::now();
        while d.link() != LinkState::Connected && t0.elapsed() < Duration::from_secs(2) {
            std::thread::sleep(Duration::from_millis(10));
        }
        let r = d.flush(Duration::from_secs(1));
        assert_eq!(d.link(), LinkState::Connected);
        assert!(r.contains(&RobotReport::Restored { actions: 1 }), "{r:?}");
        // The face now is the last one asked for; the speech is not replayed.
        assert_eq!(*got.lock().unwrap(), ["expression hap", "expression shy"]);
    }

    #[test]
    fn backoff_doubles_up_to_the_cap() {
        let b = Backoff::default();
        let ms: Vec<u128> = (1..=6).map(|a| b.delay(a).as_millis()).collect();
        assert_eq!(ms, [250, 500, 1000, 2000, 4000, 4000]);
    }
}
