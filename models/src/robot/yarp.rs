//! iCub over YARP, with our own client (`tutor-yarp`). Every action is an rpc
//! to one of the robot's modules, each answered `[ok]`/`[ack]` or
//! `[fail]`/`[nack]`:
//! - face: `set all hap` to `/<robot>/face/emotions/in` (emotionInterface)
//! - gaze: `look ang (abs azi ele ver)` to `/iKinGazeCtrl/rpc`
//! - body: `ctpq time T off 0 pos (deg ...)` to `/ctpservice/<part>/rpc`
//! - speech: `"text"` written to `/iSpeak` (when the robot speaks for itself)
//! - motion sequences (a pose's `[icub] sequence`, a correction's gesture):
//!   `play <name>` to `/motionPlayer/rpc` (config `motion`). iCub has no one
//!   standard player of named sequences (labs script ctpService `ctpf`
//!   files, yarpmotiongui or their own module), so tutor names the request
//!   and the port and a lab points it at theirs, or at a small rpc server
//!   that maps the name to its files; it answers like every other module.
//!
//! Our ports are registered with the name server (`<prefix>/face:o`, ...) and
//! re-registered after it restarts.

use serde::Deserialize;
use std::collections::BTreeMap;
use std::time::Duration;
use tutor_engine::robot::supervisor::HUB;
use tutor_engine::robot::{Action, PartMove, RobotError, Sent, Transport};

/// The peer that carries poses: every ctpService part.
const BODY: &str = "body (ctpService)";
use tutor_yarp::{Bottle, Carrier, Connection, Dialect, InputPort, NameServer, Value, YarpError};

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct YarpConfig {
    /// `HOST:PORT`; empty: what `yarp conf` wrote, else 127.0.0.1:10000.
    pub nameserver: String,
    /// The robot's name in its port names (`/icub/face/...`).
    pub robot: String,
    /// Our ports' prefix.
    pub prefix: String,
    /// `text`, `tcp` (YARP 3 floats) or `tcp4` (YARP 4 floats).
    pub carrier: String,
    /// Port names; `{robot}` and `{part}` are filled in. An empty name
    /// leaves that module out (a robot without a gaze controller).
    pub face: String,
    pub gaze: String,
    pub ctp: String,
    pub speech: String,
    /// The rpc port of the lab's motion player, which takes `play <name>`.
    pub motion: String,
    /// The address our ports listen on.
    pub ip: String,
    pub timeout_ms: u64,
}

impl Default for YarpConfig {
    fn default() -> Self {
        Self {
            nameserver: String::new(),
            robot: "icub".into(),
            prefix: "/tutor".into(),
            carrier: "text".into(),
            face: "/{robot}/face/emotions/in".into(),
            gaze: "/iKinGazeCtrl/rpc".into(),
            ctp: "/ctpservice/{part}/rpc".into(),
            speech: "/iSpeak".into(),
            motion: "/motionPlayer/rpc".into(),
            ip: "127.0.0.1".into(),
            timeout_ms: 1000,
        }
    }
}

impl YarpConfig {
    pub fn carrier(&self) -> Result<Carrier, RobotError> {
        Ok(match self.carrier.as_str() {
            "text" => Carrier::Text,
            "tcp" | "tcp3" => Carrier::Tcp(Dialect::Yarp3),
            "tcp4" => Carrier::Tcp(Dialect::Yarp4),
            c => {
                return Err(RobotError::Config(format!(
                    "YARP carrier {c:?}: use text, tcp (YARP 3) or tcp4 (YARP 4)"
                )))
            }
        })
    }

    pub fn nameserver(&self) -> NameServer {
        let mut ns = if self.nameserver.is_empty() {
            NameServer::from_yarp_conf()
        } else {
            NameServer::new(self.nameserver.clone())
        };
        ns.timeout = Duration::from_millis(self.timeout_ms);
        ns
    }

    fn fill(&self, pattern: &str, part: &str) -> String {
        pattern
            .replace("{robot}", &self.robot)
            .replace("{part}", part)
    }
}

pub struct YarpTransport {
    cfg: YarpConfig,
    carrier: Carrier,
    ns: NameServer,
    /// Our ports, by role (`face`, `gaze`, `ctp/left_arm`, `speech`).
    ours: BTreeMap<String, InputPort>,
    conns: BTreeMap<String, Connection>,
    /// Every robot port used so far, by peer: a peer is back when each of
    /// its ports is reachable.
    used: BTreeMap<String, std::collections::BTreeSet<String>>,
}

fn link(e: YarpError) -> RobotError {
    RobotError::Link(e.to_string())
}

impl YarpTransport {
    pub fn new(cfg: YarpConfig) -> Result<Self, RobotError> {
        let carrier = cfg.carrier()?;
        let ns = cfg.nameserver();
        Ok(Self {
            cfg,
            carrier,
            ns,
            ours: BTreeMap::new(),
            conns: BTreeMap::new(),
            used: Default::default(),
        })
    }

    pub fn describe(&self) -> String {
        format!(
            "/{} via the name server at {}",
            self.cfg.robot, self.ns.addr
        )
    }

    fn our_port(&mut self, role: &str) -> Result<String, RobotError> {
        let name = format!("{}/{}:o", self.cfg.prefix, role);
        if !self.ours.contains_key(role) {
            let p = InputPort::open(&self.ns, &name, &self.cfg.ip).map_err(link)?;
            self.ours.insert(role.to_string(), p);
        }
        Ok(name)
    }

    fn connection(&mut self, role: &str, target: &str) -> Result<&mut Connection, RobotError> {
        let peer = if role.starts_with("ctp/") {
            BODY
        } else {
            target
        };
        self.used
            .entry(peer.to_string())
            .or_default()
            .insert(target.to_string());
        if !self.conns.contains_key(target) {
            let from = self.our_port(role)?;
            let reg = self.ns.query(target).map_err(link)?;
            let c = Connection::open(
                reg.addr().map_err(link)?,
                target,
                &from,
                self.carrier,
                Duration::from_millis(self.cfg.timeout_ms),
            )
            .map_err(link)?;
            self.conns.insert(target.to_string(), c);
        }
        Ok(self.conns.get_mut(target).expect("just inserted"))
    }

    fn rpc(&mut self, role: &str, target: &str, cmd: Bottle) -> Result<Sent, RobotError> {
        let text = tutor_yarp::bottle::to_text(&cmd);
        let result = self.connection(role, target)?.rpc(&cmd);
        let reply = match result {
            Ok(r) => tutor_yarp::bottle::to_text(&r),
            Err(e) => {
                self.conns.remove(target);
                return Err(link(e));
            }
        };
        let sent = Sent {
            target: target.into(),
            command: text.clone(),
            reply: Some(reply.clone()),
        };
        if reply.contains("nack") || reply.contains("fail") {
            return Err(RobotError::Refused {
                target: target.into(),
                command: text,
                reply,
                sent: vec![sent],
            });
        }
        Ok(sent)
    }

    fn write(&mut self, role: &str, target: &str, msg: Bottle) -> Result<Sent, RobotError> {
        let text = tutor_yarp::bottle::to_text(&msg);
        if let Err(e) = self.connection(role, target)?.write(&msg) {
            self.conns.remove(target);
            return Err(link(e));
        }
        Ok(Sent {
            target: target.into(),
            command: text,
            reply: None,
        })
    }

    fn moves(&mut self, moves: &[PartMove]) -> Result<Vec<Sent>, RobotError> {
        let mut sent = Vec::new();
        for m in moves {
            let target = self.cfg.fill(&self.cfg.ctp, &m.part);
            let cmd = ctpq(m);
            match self.rpc(&format!("ctp/{}", m.part), &target, cmd) {
                Ok(s) => sent.push(s),
                Err(e) => return Err(e.after(sent)),
            }
        }
        Ok(sent)
    }
}

fn word(s: &str) -> Value {
    Value::String(s.into())
}

/// `play <name>`: play one named motion sequence. Pose files only hold
/// names that are one token (`pose::check_sequence_name`).
pub fn play(name: &str) -> Bottle {
    vec![word("play"), word(name)]
}

/// `ctpq time T off 0 pos (deg ...)`: queue a move of one part.
pub fn ctpq(m: &PartMove) -> Bottle {
    vec![
        word("ctpq"),
        word("time"),
        Value::Float(m.time_s),
        word("off"),
        Value::Int(0),
        word("pos"),
        Value::List(m.positions.iter().map(|&p| Value::Float(p)).collect()),
    ]
}

impl Transport for YarpTransport {
    fn connect(&mut self, peer: &str) -> Result<(), RobotError> {
        if peer == HUB {
            // Reach the name server, and put our ports back if it lost them.
            self.ns.list().map_err(link)?;
            for p in self.ours.values() {
                if !p.registered().map_err(link)? {
                    p.reregister(&self.cfg.ip).map_err(link)?;
                }
            }
            return Ok(());
        }
        // Connections that still work are kept (a name server restart does
        // not break them); the peer's other ports must be findable again.
        for t in self.used.get(peer).into_iter().flatten() {
            if !self.conns.contains_key(t) {
                self.ns.query(t).map_err(link)?;
            }
        }
        Ok(())
    }

    fn peer(&self, action: &Action) -> String {
        match action {
            Action::Expression { .. } => self.cfg.fill(&self.cfg.face, ""),
            Action::Look { .. } => self.cfg.gaze.clone(),
            // A pose shown by a sequence alone waits only on the player.
            Action::ShowPose { moves, .. } if moves.is_empty() => {
                self.cfg.fill(&self.cfg.motion, "")
            }
            Action::ShowPose { .. } | Action::Rest { .. } => BODY.into(),
            Action::Speak { .. } => self.cfg.speech.clone(),
            Action::Gesture { .. } => self.cfg.fill(&self.cfg.motion, ""),
        }
    }

    fn check(&mut self) -> Result<(), RobotError> {
        match self.ours.values().next() {
            Some(p) => match p.registered().map_err(link)? {
                true => Ok(()),
                false => Err(RobotError::Link(format!(
                    "the name server at {} no longer knows {}",
                    self.ns.addr,
                    p.name()
                ))),
            },
            None => self.ns.list().map(|_| ()).map_err(link),
        }
    }

    fn send(&mut self, action: &Action) -> Result<Vec<Sent>, RobotError> {
        // A module the robot does not run is configured away with an empty
        // port name: its actions are left out, the rest go on.
        let port = match action {
            Action::Expression { .. } => &self.cfg.face,
            Action::Look { .. } => &self.cfg.gaze,
            // Joints and a sequence go to two modules: each is left out
            // alone (below) when its port is configured away.
            Action::ShowPose { .. } => "",
            Action::Rest { .. } => &self.cfg.ctp,
            Action::Speak { .. } => &self.cfg.speech,
            Action::Gesture { .. } => &self.cfg.motion,
        };
        if port.is_empty() && !matches!(action, Action::ShowPose { .. }) {
            return Ok(vec![]);
        }
        match action {
            Action::Expression { expression } => {
                let target = self.cfg.fill(&self.cfg.face, "");
                let cmd = vec![word("set"), word("all"), word(expression.code())];
                Ok(vec![self.rpc("face", &target, cmd)?])
            }
            Action::Look { gaze } => {
                let target = self.cfg.gaze.clone();
                let cmd = vec![
                    word("look"),
                    word("ang"),
                    Value::List(vec![
                        word("abs"),
                        Value::Float(gaze.azimuth),
                        Value::Float(gaze.elevation),
                        Value::Float(gaze.vergence),
                    ]),
                ];
                Ok(vec![self.rpc("gaze", &target, cmd)?])
            }
            Action::ShowPose {
                moves, sequence, ..
            } => {
                let mut sent = if self.cfg.ctp.is_empty() {
                    vec![]
                } else {
                    self.moves(moves)?
                };
                if let Some(seq) = sequence.as_deref().filter(|_| !self.cfg.motion.is_empty()) {
                    let target = self.cfg.fill(&self.cfg.motion, "");
                    match self.rpc("motion", &target, play(seq)) {
                        Ok(s) => sent.push(s),
                        Err(e) => return Err(e.after(sent)),
                    }
                }
                Ok(sent)
            }
            Action::Rest { moves } => self.moves(moves),
            Action::Gesture { name } => {
                let target = self.cfg.fill(&self.cfg.motion, "");
                Ok(vec![self.rpc("motion", &target, play(name))?])
            }
            Action::Speak { text } => {
                let target = self.cfg.speech.clone();
                Ok(vec![self.write("speech", &target, vec![word(text)])?])
            }
        }
    }

    fn close(&mut self) {
        for (_, c) in std::mem::take(&mut self.conns) {
            c.close();
        }
        self.ours.clear();
    }
}
