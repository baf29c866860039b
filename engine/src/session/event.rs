//! The session's events as one typed enum, so the runner, its observers and
//! the session log agree on every event's shape at compile time instead of
//! by string keys.
//!
//! The wire format is the one `tutor session` always printed, byte for byte:
//! one JSON object a line, tagged by `event`, with its keys sorted. serde
//! writes a struct's fields in declaration order, so an event is printed
//! through a [`Value`] (whose map sorts its keys): use [`SessionEvent::to_json`]
//! or `Display`, never `serde_json::to_string` on the event itself.

use crate::agent::tools::{Tool, ToolCall};
use crate::lang::Lang;
use crate::memory::graph::ingest::Outcome;
use crate::perception::faces::Match;
use crate::perception::watch::Who;
use crate::perception::{FaceQuality, Segment};
use crate::robot::{LinkState, RobotReport};
use crate::trainer::Joint;
use crate::voice::SpeechEvent;
use serde::{Deserialize, Deserializer, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt;

/// Typed, so a change to an event's shape breaks the build of every reader
/// (console, benches, study, tests) instead of a string lookup at run time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum SessionEvent {
    SessionStart {
        session_id: String,
        script: String,
        title: Option<String>,
        model: String,
        threads: u32,
        lang: Lang,
    },
    /// Only sent when the session has a robot or a voice.
    Body {
        robot: Option<RobotInfo>,
        voice: Option<String>,
        robot_speaks: bool,
    },
    Warm {
        prompt_tokens: usize,
        ms: f64,
    },
    /// A script line or a console command that could not apply; operator
    /// commands have no script line, so `line` is absent for them.
    Ignored {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        line: Option<usize>,
        reason: String,
    },
    /// Who is in front of the robot: named by the script, or seen in a photo.
    Face {
        line: usize,
        #[serde(flatten)]
        seen: FaceSeen,
    },
    /// The tutor is about to answer; with `stage`, the ear is still
    /// transcribing what it heard.
    Thinking {
        line: usize,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        stage: Option<ThinkingStage>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        t: Option<f64>,
    },
    Turn {
        turn: usize,
        line: usize,
        user: String,
        stage: Tool,
        tool: ToolCall,
        /// What the user wanted, as code read it (stages decided by code).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        intent: Option<crate::agent::intent::Intent>,
        expected: Option<Tool>,
        #[serde(rename = "match")]
        matched: Option<bool>,
        oracle: Option<Vec<Tool>>,
        oracle_match: Option<bool>,
        utterance: String,
        refusals: Vec<String>,
        legal: Vec<Tool>,
        latency_ms: f64,
        first_sentence_ms: Option<f64>,
        prompt_tokens: usize,
        clock: f64,
        prompt_tokens_evaluated: usize,
        /// The working memory after the turn. Left open: its type belongs to
        /// the agent, which only serialises it, and the console shows it as
        /// it comes.
        working_memory: Value,
    },
    /// What memory gave the greeting and the plan; `None` for someone never met.
    Recalled {
        name: String,
        recollection: Option<Recollected>,
    },
    Summary {
        attempt: u32,
        path: String,
    },
    SummaryError {
        attempt: u32,
        error: String,
    },
    /// The after-session reader (`--second-reader on`): how many clauses the
    /// word lists left, and the facts the model placed (field, clause). An
    /// error leaves the lists' facts as they were.
    Reread {
        candidates: usize,
        filed: Vec<(String, String)>,
        ms: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        error: Option<String>,
    },
    Ingest {
        outcomes: Vec<Outcome>,
        unreadable: Vec<String>,
        chunks_added: usize,
        ms: f64,
    },
    IngestError {
        error: String,
        /// The graph server was away: the session waits in the home's queue
        /// (`graph/pending-ingest.txt`) and the next ingest adds it, so
        /// nothing is lost and the session does not count as failed.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        queued: bool,
    },
    Force {
        tool: Tool,
    },
    ForceRefused {
        tool: Tool,
        reason: String,
    },
    PoseSkipped {
        pose: String,
        clock: f64,
    },
    PoseRepeat {
        pose: String,
        clock: f64,
    },
    /// The console's own moves (pause, resume, end, approve mode); open,
    /// since any driver may log what its operator did.
    Operator {
        action: String,
        clock: f64,
    },
    Mark {
        clock: f64,
        unix_s: f64,
        note: String,
        stage: Option<Tool>,
        pose: Option<String>,
    },
    PoseStart {
        pose: String,
        level: u8,
        utterance: String,
    },
    Frame {
        t: f64,
        pose: String,
        /// Degrees per joint, every joint present; `None` where not seen.
        errors: BTreeMap<Joint, Option<f64>>,
        worst_joint: Option<Joint>,
        within: bool,
        held_s: f64,
        elapsed_s: f64,
    },
    Correction {
        pose: String,
        joint: Joint,
        error_deg: f64,
        utterance: String,
    },
    CantSee {
        pose: String,
        utterance: String,
    },
    PoseEnd {
        pose: String,
        success: bool,
        time_to_success_s: Option<f64>,
        held_s: f64,
        utterance: String,
    },
    Vision {
        line: usize,
        model: String,
        frames: usize,
        trainee_missing: usize,
        most_people: usize,
        fps: f64,
        model_ms_per_frame: f64,
        /// Frames also looked at for faces (rate-limited, so the pose keeps
        /// its frame rate), and those looks' latency (detect, align, embed,
        /// identify): median and p95, ms. Absent in older records.
        #[serde(default)]
        face_looks: usize,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        face_ms_median: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        face_ms_p95: Option<f64>,
    },
    /// A stream watched for faces only (a script's `face` video or camera).
    FaceStream {
        line: usize,
        source: String,
        frames: usize,
        looks: usize,
        fps: f64,
        face_ms_median: Option<f64>,
        face_ms_p95: Option<f64>,
        /// Who was settled when the stream ended (`None`: nobody).
        seen: Option<String>,
    },
    /// Who the face stream shows, each time that settles on someone else:
    /// most of the last looks agree ([`crate::perception::watch`]).
    Seen {
        /// Stream time, seconds on the session clock.
        t: f64,
        /// `None`: nobody is in front of the robot any more.
        who: Option<Who>,
        votes: usize,
        of: usize,
        /// Median distance of the agreeing faces (to the database's match,
        /// or to the stranger's first face).
        distance: Option<f32>,
        /// The look that settled it: detect, align, embed, identify.
        ms: f64,
    },
    /// Someone other than the session's user settled in front of the robot.
    /// Reported only: they are not greeted, and their face is not enrolled
    /// under the user's name.
    FaceChanged {
        t: f64,
        /// The session's user: the first face settled, or the name they gave.
        from: String,
        to: Who,
    },
    VisionError {
        error: String,
    },
    Listening {
        line: usize,
    },
    SpeechStart {
        line: usize,
        t: f64,
    },
    Partial {
        line: usize,
        text: String,
    },
    /// No script line: the microphone's level comes many times a second.
    MicLevel {
        dbfs: f64,
    },
    SttRestarted {
        line: usize,
        reason: String,
    },
    NotHeard {
        line: usize,
        audio_s: f64,
    },
    Heard {
        line: usize,
        text: String,
        segments: Vec<Segment>,
        audio_s: f64,
        elapsed_s: f64,
        end_to_final_s: Option<f64>,
        /// Of that, the final transcription pass (absent in older records).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        final_s: Option<f64>,
    },
    HearError {
        line: usize,
        error: String,
    },
    /// `name` is absent when the user never gave one.
    FaceNotEnrolled {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        name: Option<String>,
        reason: String,
        candidates: usize,
    },
    FaceEnrolled {
        name: String,
        embeddings: usize,
        candidates: usize,
    },
    /// An action done (`report: done`) or the robot's state replayed after
    /// the link came back (`report: restored`).
    Robot {
        #[serde(flatten)]
        report: RobotReport,
        clock: f64,
    },
    /// Always a `RobotReport::Refused`.
    RobotRefused {
        #[serde(flatten)]
        report: RobotReport,
        clock: f64,
    },
    /// Always a `RobotReport::Skipped`.
    RobotSkipped {
        #[serde(flatten)]
        report: RobotReport,
        clock: f64,
    },
    /// Always a `RobotReport::Link`.
    RobotLink {
        #[serde(flatten)]
        report: RobotReport,
        clock: f64,
    },
    Speech {
        #[serde(flatten)]
        speech: SpeechEvent,
    },
}

/// The robot a session drives, as the `body` event announces it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotInfo {
    pub kind: String,
    pub at: String,
    pub link: LinkState,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThinkingStage {
    Transcribing,
}

/// The `recalled` event's recollection (memory's own type stays serde-free).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Recollected {
    pub user: String,
    pub sessions: usize,
    pub facts: String,
    pub level: Option<u8>,
}

impl From<&crate::memory::recall::Recollection> for Recollected {
    fn from(r: &crate::memory::recall::Recollection) -> Self {
        Recollected {
            user: r.user.clone(),
            sessions: r.sessions,
            facts: r.facts.clone(),
            level: r.level,
        }
    }
}

/// The four shapes a `face` event has. They share the tag and have no field
/// of their own that says which is which, so they go through [`FaceWire`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(into = "FaceWire", try_from = "FaceWire")]
pub enum FaceSeen {
    /// A script's `face` line: a name (or nobody), and what memory had.
    Named {
        name: Option<String>,
        known: bool,
        recalled: Option<String>,
    },
    /// A photo with no face in it.
    NotFound { image: String, ms: f64 },
    /// A photo of someone in the face database.
    Known {
        image: String,
        name: String,
        distance: f32,
        known: bool,
        recalled: Option<String>,
        ms: f64,
    },
    /// A photo of someone the database does not know: kept for enrolment.
    Stranger {
        image: String,
        nearest: Option<Match>,
        quality: FaceQuality,
        enrol_gate: Option<String>,
        ms: f64,
    },
}

/// Every key a `face` event may have. The outer `Option` is whether the key
/// is there at all; the inner one, for keys that may be null.
#[derive(Serialize, Deserialize)]
struct FaceWire {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    image: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    found: Option<bool>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "present"
    )]
    name: Option<Option<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    distance: Option<f32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    known: Option<bool>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "present"
    )]
    recalled: Option<Option<String>>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "present"
    )]
    nearest: Option<Option<Match>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    quality: Option<FaceQuality>,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "present"
    )]
    enrol_gate: Option<Option<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ms: Option<f64>,
}

/// A key that is there, null or not (serde reads a null as an absent key).
fn present<'de, D, T>(d: D) -> Result<Option<Option<T>>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    Option::<T>::deserialize(d).map(Some)
}

impl From<FaceSeen> for FaceWire {
    fn from(f: FaceSeen) -> Self {
        let none = FaceWire {
            image: None,
            found: None,
            name: None,
            distance: None,
            known: None,
            recalled: None,
            nearest: None,
            quality: None,
            enrol_gate: None,
            ms: None,
        };
        match f {
            FaceSeen::Named {
                name,
                known,
                recalled,
            } => FaceWire {
                name: Some(name),
                known: Some(known),
                recalled: Some(recalled),
                ..none
            },
            FaceSeen::NotFound { image, ms } => FaceWire {
                image: Some(image),
                found: Some(false),
                ms: Some(ms),
                ..none
            },
            FaceSeen::Known {
                image,
                name,
                distance,
                known,
                recalled,
                ms,
            } => FaceWire {
                image: Some(image),
                found: Some(true),
                name: Some(Some(name)),
                distance: Some(distance),
                known: Some(known),
                recalled: Some(recalled),
                ms: Some(ms),
                ..none
            },
            FaceSeen::Stranger {
                image,
                nearest,
                quality,
                enrol_gate,
                ms,
            } => FaceWire {
                image: Some(image),
                found: Some(true),
                name: Some(None),
                known: Some(false),
                nearest: Some(nearest),
                quality: Some(quality),
                enrol_gate: Some(enrol_gate),
                ms: Some(ms),
                ..none
            },
        }
    }
}

impl TryFrom<FaceWire> for FaceSeen {
    type Error = String;

    fn try_from(w: FaceWire) -> Result<Self, String> {
        let need = |what: &str| format!("a face event from a photo needs `{what}`");
        let Some(image) = w.image else {
            return Ok(FaceSeen::Named {
                name: w.name.flatten(),
                known: w.known.ok_or("a face event needs `known`")?,
                recalled: w.recalled.flatten(),
            });
        };
        let ms = w.ms.ok_or_else(|| need("ms"))?;
        match (w.found, w.name.flatten()) {
            (Some(false), _) => Ok(FaceSeen::NotFound { image, ms }),
            (Some(true), Some(name)) => Ok(FaceSeen::Known {
                image,
                name,
                distance: w.distance.ok_or_else(|| need("distance"))?,
                known: w.known.ok_or_else(|| need("known"))?,
                recalled: w.recalled.flatten(),
                ms,
            }),
            (Some(true), None) => Ok(FaceSeen::Stranger {
                image,
                nearest: w.nearest.flatten(),
                quality: w.quality.ok_or_else(|| need("quality"))?,
                enrol_gate: w.enrol_gate.flatten(),
                ms,
            }),
            (None, _) => Err(need("found")),
        }
    }
}

impl SessionEvent {
    /// The event as the JSON object every printer and the session log
    /// write (keys sorted).
    pub fn to_json(&self) -> Value {
        serde_json::to_value(self).expect("a session event always serialises")
    }

    /// A robot's report as the event it is reported as.
    pub fn robot(report: RobotReport, clock: f64) -> Self {
        match report {
            RobotReport::Done { .. } | RobotReport::Restored { .. } => {
                SessionEvent::Robot { report, clock }
            }
            RobotReport::Refused { .. } => SessionEvent::RobotRefused { report, clock },
            RobotReport::Skipped { .. } => SessionEvent::RobotSkipped { report, clock },
            RobotReport::Link { .. } => SessionEvent::RobotLink { report, clock },
        }
    }

    /// The session clock the event carries, for the events that carry one.
    pub fn clock(&self) -> Option<f64> {
        match self {
            SessionEvent::Turn { clock, .. }
            | SessionEvent::PoseSkipped { clock, .. }
            | SessionEvent::PoseRepeat { clock, .. }
            | SessionEvent::Operator { clock, .. }
            | SessionEvent::Mark { clock, .. }
            | SessionEvent::Robot { clock, .. }
            | SessionEvent::RobotRefused { clock, .. }
            | SessionEvent::RobotSkipped { clock, .. }
            | SessionEvent::RobotLink { clock, .. } => Some(*clock),
            _ => None,
        }
    }

    /// What the tutor says with this event, for the events that speak.
    pub fn utterance(&self) -> Option<&str> {
        match self {
            SessionEvent::Turn { utterance, .. }
            | SessionEvent::PoseStart { utterance, .. }
            | SessionEvent::Correction { utterance, .. }
            | SessionEvent::CantSee { utterance, .. }
            | SessionEvent::PoseEnd { utterance, .. } => Some(utterance),
            _ => None,
        }
    }
}

/// One JSON line, exactly as `tutor session` prints it.
impl fmt::Display for SessionEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.to_json())
    }
}

/// Serialise through a [`Value`], so nested events and structs in a report
/// keep the sorted keys they had as `json!` objects.
pub(crate) fn sorted<T: Serialize, S: serde::Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    serde_json::to_value(v)
        .map_err(serde::ser::Error::custom)?
        .serialize(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every line of the console's recorded session reads as a typed event
    /// and writes back as the same bytes.
    #[test]
    fn the_recorded_console_session_round_trips() {
        round_trip(include_str!("../../../data/fixtures/tui/events.jsonl"));
    }

    /// The same for the sessions recorded with `tutor session` in
    /// `data/fixtures/events/`, whatever the tutor said in them. Re-record
    /// with `tutor session --script data/scripts/new_user.jsonl --robot sim
    /// | head -n -1 > data/fixtures/events/new_user.real.jsonl` (the last
    /// line is the report, not an event).
    #[test]
    fn recorded_sessions_round_trip() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/fixtures/events");
        let mut n = 0;
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.extension().is_some_and(|x| x == "jsonl") {
                round_trip(&std::fs::read_to_string(&path).unwrap());
                n += 1;
            }
        }
        assert!(n > 0, "no recorded session in {}", dir.display());
    }

    fn round_trip(text: &str) {
        let mut n = 0;
        for (i, line) in text.lines().enumerate() {
            let ev: SessionEvent = serde_json::from_str(line)
                .unwrap_or_else(|e| panic!("line {}: {e}: {line}", i + 1));
            assert_eq!(ev.to_string(), line, "line {}", i + 1);
            n += 1;
        }
        assert!(n > 10, "{n} lines");
    }

    #[test]
    fn every_face_shape_round_trips() {
        let quality = FaceQuality {
            size_px: 20.0,
            sharpness: 200.0,
            frontal: 0.9,
        };
        for seen in [
            FaceSeen::Named {
                name: None,
                known: false,
                recalled: None,
            },
            FaceSeen::Named {
                name: Some("Ada".into()),
                known: true,
                recalled: Some("Ada likes swimming.".into()),
            },
            FaceSeen::NotFound {
                image: "me.jpg".into(),
                ms: 3.5,
            },
            FaceSeen::Known {
                image: "me.jpg".into(),
                name: "Ada".into(),
                distance: 0.35,
                known: true,
                recalled: None,
                ms: 3.5,
            },
            FaceSeen::Stranger {
                image: "me.jpg".into(),
                nearest: Some(Match {
                    name: "Bo".into(),
                    distance: 0.9,
                }),
                quality,
                enrol_gate: Some("too small".into()),
                ms: 3.5,
            },
            FaceSeen::Stranger {
                image: "me.jpg".into(),
                nearest: None,
                quality,
                enrol_gate: None,
                ms: 3.5,
            },
        ] {
            let ev = SessionEvent::Face { line: 2, seen };
            let line = ev.to_string();
            let back: SessionEvent = serde_json::from_str(&line).unwrap();
            assert_eq!(back, ev, "{line}");
            assert_eq!(back.to_string(), line);
        }
    }

    /// The keys each face shape had as a `json!` object, nulls included.
    #[test]
    fn face_shapes_keep_their_keys() {
        let ev = SessionEvent::Face {
            line: 1,
            seen: FaceSeen::Named {
                name: None,
                known: false,
                recalled: None,
            },
        };
        assert_eq!(
            ev.to_string(),
            r#"{"event":"face","known":false,"line":1,"name":null,"recalled":null}"#
        );
        let ev = SessionEvent::Face {
            line: 1,
            seen: FaceSeen::NotFound {
                image: "a.jpg".into(),
                ms: 2.0,
            },
        };
        assert_eq!(
            ev.to_string(),
            r#"{"event":"face","found":false,"image":"a.jpg","line":1,"ms":2.0}"#
        );
        let ev = SessionEvent::Face {
            line: 1,
            seen: FaceSeen::Stranger {
                image: "a.jpg".into(),
                nearest: None,
                quality: FaceQuality {
                    size_px: 20.0,
                    sharpness: 1.0,
                    frontal: 1.0,
                },
                enrol_gate: None,
                ms: 2.0,
            },
        };
        assert_eq!(
            ev.to_string(),
            concat!(
                r#"{"enrol_gate":null,"event":"face","found":true,"image":"a.jpg","known":false,"line":1,"#,
                r#""ms":2.0,"name":null,"nearest":null,"quality":{"frontal":1.0,"sharpness":1.0,"size_px":20.0}}"#
            )
        );
    }
}
