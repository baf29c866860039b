//! Who is in front of the robot, from a stream of faces. One frame's verdict
//! is not trusted (a blur, a turned head, a passer-by crossing the picture):
//! a person is *settled* only when most of the last few looks agree, so a
//! single bad frame never switches the identity, and someone who steps in
//! is reported once they stay.
//!
//! Pure bookkeeping, no models: the runner gives it each look (the largest
//! face's identity, or no face) and acts on what settles.

use super::faces::{distance, Identity};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Looks remembered, and how many of them must agree to settle on someone.
/// At the console's pace (a look every 0.2 s between poses) a person is
/// settled about 0.6 s after they appear; one odd look in five changes nothing.
pub const WINDOW: usize = 5;
pub const SETTLE: usize = 3;

/// Stream seconds between two looks for faces: during a pose the pose model
/// has the frames (a look costs ~50 ms on two cores, a pose frame ~25 ms),
/// between poses the faces have them. On a camera, never more often than
/// five times the last look's cost, so a slow machine keeps its frame rate
/// (a file's frames wait for the models: every due one is looked at).
pub const LOOK_EVERY_POSE_S: f64 = 0.5;
pub const LOOK_EVERY_S: f64 = 0.2;
pub const LOOK_COST_SHARE: f64 = 5.0;

/// Stream time of the next look after one at `t` that took `look_ms`:
/// `posing` whether a pose is in progress, `live` whether the frames come
/// from a camera (which does not wait for the models).
pub fn next_look(t: f64, posing: bool, live: bool, look_ms: f64) -> f64 {
    let mut every = if posing {
        LOOK_EVERY_POSE_S
    } else {
        LOOK_EVERY_S
    };
    if live {
        every = every.max(LOOK_COST_SHARE * look_ms / 1000.0);
    }
    // Less a hair, so frames exactly `every` apart are all looked at.
    t + every - 1e-6
}

/// Someone the stream shows: a person the face database knows, or the
/// n-th stranger of this session (1 for the first), told apart from the
/// others by their faces' distance.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Who {
    Known(String),
    Stranger(usize),
}

impl std::fmt::Display for Who {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Who::Known(n) => write!(f, "{n}"),
            Who::Stranger(n) => write!(f, "stranger {n}"),
        }
    }
}

/// Who settled, and how sure: the looks that agreed of those remembered,
/// and the median distance of the agreeing faces (to the database's
/// match, or to the stranger's first face).
#[derive(Debug, Clone, PartialEq)]
pub struct Settled {
    pub who: Option<Who>,
    pub votes: usize,
    pub of: usize,
    pub distance: Option<f32>,
}

#[derive(Debug, Clone)]
struct Look {
    who: Option<Who>,
    distance: Option<f32>,
}

pub struct FaceWatch {
    /// The face database's same-person distance, also used to tell
    /// strangers apart.
    pub threshold: f32,
    looks: VecDeque<Look>,
    /// The first face of each stranger, in order of arrival.
    strangers: Vec<Vec<f32>>,
    settled: Option<Who>,
    /// Whether anything has settled yet (nobody counts once someone was seen).
    ever: bool,
}

impl Default for FaceWatch {
    fn default() -> Self {
        FaceWatch::new(super::faces::DEFAULT_THRESHOLD)
    }
}

impl FaceWatch {
    /// `threshold`: the face database's same-person distance, also used to
    /// tell strangers apart.
    pub fn new(threshold: f32) -> Self {
        FaceWatch {
            threshold,
            looks: VecDeque::with_capacity(WINDOW),
            strangers: vec![],
            settled: None,
            ever: false,
        }
    }

    /// Who a face is, by its identity in the database and, for a face the
    /// database does not know, the strangers seen so far (a new one is
    /// remembered). Gives the label and its distance.
    pub fn label(&mut self, identity: &Identity, embedding: &[f32]) -> (Who, f32) {
        if let Identity::Known(m) = identity {
            return (Who::Known(m.name.clone()), m.distance);
        }
        let nearest = self
            .strangers
            .iter()
            .enumerate()
            .map(|(i, s)| (i, distance(s, embedding)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        match nearest {
            Some((i, d)) if d < self.threshold => (Who::Stranger(i + 1), d),
            _ => {
                self.strangers.push(embedding.to_vec());
                (Who::Stranger(self.strangers.len()), 0.0)
            }
        }
    }

    /// One look: who the largest face was (`None`: no face in the frame).
    /// Gives what settled when that changed, else `None`.
    pub fn look(&mut self, who: Option<(Who, f32)>) -> Option<Settled> {
        if self.looks.len() == WINDOW {
            self.looks.pop_front();
        }
        let (who, distance) = match who {
            Some((w, d)) => (Some(w), Some(d)),
            None => (None, None),
        };
        self.looks.push_back(Look { who, distance });
        let (leader, votes) = self.leader()?;
        if votes < SETTLE || (leader == self.settled && self.ever) {
            return None;
        }
        if leader.is_none() && !self.ever {
            // Nobody, before anybody: nothing to say.
            return None;
        }
        self.settled = leader.clone();
        self.ever = true;
        let mut ds: Vec<f32> = self
            .looks
            .iter()
            .filter(|l| l.who == leader)
            .filter_map(|l| l.distance)
            .collect();
        ds.sort_by(f32::total_cmp);
        Some(Settled {
            who: leader,
            votes,
            of: self.looks.len(),
            distance: ds.get(ds.len() / 2).copied(),
        })
    }

    /// Settle at once on a deliberate look (a photo shown to the robot):
    /// the window is filled with it.
    pub fn settle_now(&mut self, who: Who, distance: f32) -> Settled {
        self.looks.clear();
        for _ in 0..WINDOW {
            self.looks.push_back(Look {
                who: Some(who.clone()),
                distance: Some(distance),
            });
        }
        self.settled = Some(who.clone());
        self.ever = true;
        Settled {
            who: Some(who),
            votes: WINDOW,
            of: WINDOW,
            distance: Some(distance),
        }
    }

    /// Who is settled now (`None`: nobody, or nobody yet).
    pub fn settled(&self) -> Option<&Who> {
        self.settled.as_ref()
    }

    /// The label most looks agree on, and how many; ties go to the most
    /// recent look's label, so a settled person is not dropped by a tie.
    fn leader(&self) -> Option<(Option<Who>, usize)> {
        let mut best: Option<(Option<Who>, usize)> = None;
        for l in self.looks.iter().rev() {
            let n = self.looks.iter().filter(|o| o.who == l.who).count();
            if best.as_ref().is_none_or(|b| n > b.1) {
                best = Some((l.who.clone(), n));
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::faces::Match;

    fn known(name: &str, d: f32) -> Option<(Who, f32)> {
        Some((Who::Known(name.into()), d))
    }

    #[test]
    fn a_person_settles_after_three_agreeing_looks_and_one_odd_look_changes_nothing() {
        let mut w = FaceWatch::new(0.6);
        assert_eq!(w.look(None), None);
        assert_eq!(w.look(known("Ada", 0.3)), None);
        assert_eq!(w.look(known("Ada", 0.4)), None);
        let s = w.look(known("Ada", 0.35)).expect("settled");
        assert_eq!(s.who, Some(Who::Known("Ada".into())));
        assert_eq!((s.votes, s.of), (3, 4));
        assert_eq!(s.distance, Some(0.35));
        // One frame of someone else, then a frame with no face: still Ada.
        assert_eq!(w.look(known("Bob", 0.5)), None);
        assert_eq!(w.look(None), None);
        assert_eq!(w.settled(), Some(&Who::Known("Ada".into())));
        assert_eq!(w.look(known("Ada", 0.3)), None);
        // Bob stays: with his earlier look, two more settle him.
        assert_eq!(w.look(known("Bob", 0.5)), None);
        let s = w.look(known("Bob", 0.45)).expect("Bob settled");
        assert_eq!(s.who, Some(Who::Known("Bob".into())));
        // Everyone leaves: nobody settles.
        for _ in 0..2 {
            assert_eq!(w.look(None), None);
        }
        assert_eq!(w.look(None).expect("left").who, None);
        assert_eq!(w.settled(), None);
    }

    #[test]
    fn strangers_are_told_apart_by_their_faces() {
        let mut w = FaceWatch::new(0.6);
        let unknown = Identity::Unknown { nearest: None };
        let a = vec![0.1_f32; 128];
        let mut a2 = a.clone();
        a2[0] += 0.2;
        let b = vec![-0.1_f32; 128];
        assert_eq!(w.label(&unknown, &a), (Who::Stranger(1), 0.0));
        assert_eq!(w.label(&unknown, &a2).0, Who::Stranger(1));
        assert_eq!(w.label(&unknown, &b), (Who::Stranger(2), 0.0));
        let m = Identity::Known(Match {
            name: "Ada".into(),
            distance: 0.2,
        });
        assert_eq!(w.label(&m, &b), (Who::Known("Ada".into()), 0.2));
    }

    #[test]
    fn a_photo_settles_at_once_and_outvotes_a_frame() {
        let mut w = FaceWatch::new(0.6);
        let s = w.settle_now(Who::Stranger(1), 0.0);
        assert_eq!((s.votes, s.of), (WINDOW, WINDOW));
        assert_eq!(w.look(Some((Who::Stranger(2), 0.0))), None);
        assert_eq!(w.settled(), Some(&Who::Stranger(1)));
    }
}
