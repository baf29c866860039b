//! Scoring one pose over a stream of frames: smoothing, tolerance, hold and
//! time limit, and which joint gets the spoken correction.

use super::angles::{angle_deg, angular_difference, segment_direction, Joint, Keypoint};
use super::pose::PoseSpec;
use crate::lang::Lang;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainerConfig {
    pub tolerance_deg: f64,
    pub hold_s: f64,
    pub time_limit_s: f64,
    /// Below this confidence a keypoint is not visible.
    pub min_score: f64,
    /// Weight of the newest frame in the exponential smoothing (1 = none).
    pub smoothing: f64,
    /// Seconds between two spoken corrections.
    pub correction_every_s: f64,
}

/// Largest joint tolerance, in degrees. A joint's error is an angular
/// difference in [0, 180]: at 90° a limb at right angles to its target
/// already passes, so a larger tolerance trains nothing (1000 passes every
/// frame). The paper's tolerance is 30°; poses override it up to this.
pub const MAX_TOLERANCE_DEG: f64 = 90.0;

/// A trainer setting outside what scoring can use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TrainerConfigError {
    #[error("{field} = {value} is refused: a tolerance is a finite number of degrees in (0, {MAX_TOLERANCE_DEG}]")]
    Tolerance { field: String, value: f64 },
    #[error("{field} = {text:?} is not a number of degrees; a tolerance is a finite number in (0, {MAX_TOLERANCE_DEG}]")]
    NotANumber { field: String, text: String },
}

/// `value` as a joint tolerance in degrees: finite, above 0 (at 0 no frame
/// could pass) and at most [`MAX_TOLERANCE_DEG`]. `field` names it in the
/// error (`--tolerance`, `tolerance_deg`).
pub fn check_tolerance(field: &str, value: f64) -> Result<f64, TrainerConfigError> {
    if value.is_finite() && value > 0.0 && value <= MAX_TOLERANCE_DEG {
        Ok(value)
    } else {
        Err(TrainerConfigError::Tolerance {
            field: field.to_string(),
            value,
        })
    }
}

/// Parses and checks a tolerance given as text, for a command-line flag
/// (clap's `value_parser = parse_tolerance_deg`).
pub fn parse_tolerance_deg(text: &str) -> Result<f64, TrainerConfigError> {
    let value = text
        .trim()
        .parse::<f64>()
        .map_err(|_| TrainerConfigError::NotANumber {
            field: "--tolerance".into(),
            text: text.to_string(),
        })?;
    check_tolerance("--tolerance", value)
}

impl TrainerConfig {
    /// Refuses a configuration scoring cannot use (for now its tolerance:
    /// NaN passes no frame, 1000 passes every one). A session checks its
    /// configuration when it starts; callers that build one from flags
    /// check it here first to name the flag.
    pub fn check(&self) -> Result<(), TrainerConfigError> {
        check_tolerance("tolerance_deg", self.tolerance_deg)?;
        Ok(())
    }
}

impl Default for TrainerConfig {
    fn default() -> Self {
        Self {
            tolerance_deg: 30.0,
            hold_s: 10.0,
            time_limit_s: 60.0,
            min_score: 0.3,
            smoothing: 0.5,
            correction_every_s: 5.0,
        }
    }
}

/// One frame of keypoints at a time in seconds.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Frame {
    pub t: f64,
    pub keypoints: [Keypoint; 17],
}

#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CoachEvent {
    Correction {
        joint: Joint,
        error_deg: f64,
        text: String,
    },
    CantSee {
        text: String,
    },
    Done {
        time_to_success_s: f64,
        held_s: f64,
    },
    Failed {
        worst_joint: Option<Joint>,
        held_s: f64,
    },
}

/// What one frame scored: per-joint error (None: not visible) and the verdict.
#[derive(Debug, Clone, Serialize)]
pub struct FrameScore {
    pub t: f64,
    pub errors: [Option<f64>; 9],
    pub within: bool,
    pub worst: Option<Joint>,
    pub done: bool,
    pub events: Vec<CoachEvent>,
    /// How long the pose has been held so far, and since the attempt began:
    /// the console's hold timer and time limit.
    pub held_s: f64,
    pub elapsed_s: f64,
}

/// The trainer for one pose attempt.
pub struct Coach {
    pose: PoseSpec,
    cfg: TrainerConfig,
    lang: Lang,
    start_t: Option<f64>,
    smoothed: [Option<Vector2<f64>>; 9],
    hold_since: Option<f64>,
    best_hold: f64,
    last_spoken: Option<f64>,
    finished: bool,
    sums: [f64; 9],
    counts: [u32; 9],
}

/// Per-pose figures for `Meta_Performance.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct PoseOutcome {
    pub pose: String,
    pub success: bool,
    pub mean_errors: [Option<f64>; 9],
    pub time_to_success_s: Option<f64>,
    pub held_s: f64,
    pub frames: u32,
}

impl Coach {
    pub fn new(pose: PoseSpec, mut cfg: TrainerConfig, lang: Lang) -> Self {
        if let Some(t) = pose.tolerance_deg {
            cfg.tolerance_deg = t;
        }
        Self {
            pose,
            cfg,
            lang,
            start_t: None,
            smoothed: [None; 9],
            hold_since: None,
            best_hold: 0.0,
            last_spoken: None,
            finished: false,
            sums: [0.0; 9],
            counts: [0; 9],
        }
    }

    pub fn pose(&self) -> &PoseSpec {
        &self.pose
    }

    pub fn is_finished(&self) -> bool {
        self.finished
    }

    pub fn observe(&mut self, frame: &Frame) -> FrameScore {
        let start = *self.start_t.get_or_insert(frame.t);
        let elapsed = frame.t - start;
        let mut errors = [None; 9];
        for j in Joint::ALL {
            let i = j.index();
            // A joint the pose has no target for is not scored: no error,
            // so it is never the worst joint nor holds the pose back.
            let Some(target) = self.pose.target(j) else {
                continue;
            };
            match segment_direction(&frame.keypoints, j, self.cfg.min_score) {
                Some(d) => {
                    let a = self.cfg.smoothing;
                    let s = match self.smoothed[i] {
                        Some(prev) => (prev * (1.0 - a) + d * a).try_normalize(1e-9).unwrap_or(d),
                        None => d,
                    };
                    self.smoothed[i] = Some(s);
                    let e = angular_difference(angle_deg(&s), target);
                    errors[i] = Some(e);
                    self.sums[i] += e;
                    self.counts[i] += 1;
                }
                None => self.smoothed[i] = None,
            }
        }
        let mut events = Vec::new();
        let key_hidden = self.pose.key().iter().any(|j| errors[j.index()].is_none());
        let worst = Joint::ALL
            .into_iter()
            .filter_map(|j| errors[j.index()].map(|e| (j, e)))
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let within = !key_hidden
            && errors
                .iter()
                .all(|e| e.is_none_or(|e| e <= self.cfg.tolerance_deg))
            && errors.iter().any(|e| e.is_some());
        if self.finished {
            return FrameScore {
                t: frame.t,
                errors,
                within,
                worst: worst.map(|w| w.0),
                done: true,
                events,
                held_s: 0.0,
                elapsed_s: elapsed,
            };
        }
        if within {
            let since = *self.hold_since.get_or_insert(frame.t);
            let held = frame.t - since;
            self.best_hold = self.best_hold.max(held);
            if held >= self.cfg.hold_s {
                self.finished = true;
                events.push(CoachEvent::Done {
                    time_to_success_s: elapsed,
                    held_s: held,
                });
            }
        } else {
            self.hold_since = None;
            let due = self
                .last_spoken
                .is_none_or(|t| frame.t - t >= self.cfg.correction_every_s);
            if due {
                self.last_spoken = Some(frame.t);
                if key_hidden {
                    let text = match self.lang {
                        Lang::En => "I can't see you fully, please step back into view.",
                        Lang::It => "Non ti vedo per intero, spostati nell'inquadratura.",
                    };
                    events.push(CoachEvent::CantSee { text: text.into() });
                } else if let Some((j, e)) = worst {
                    let text = self.pose.corrections[j.name()].get(self.lang).to_string();
                    events.push(CoachEvent::Correction {
                        joint: j,
                        error_deg: e,
                        text,
                    });
                }
            }
        }
        if !self.finished && elapsed >= self.cfg.time_limit_s {
            self.finished = true;
            events.push(CoachEvent::Failed {
                worst_joint: worst.map(|w| w.0),
                held_s: self.best_hold,
            });
        }
        let done = self.finished && events.iter().any(|e| matches!(e, CoachEvent::Done { .. }));
        FrameScore {
            t: frame.t,
            errors,
            within,
            worst: worst.map(|w| w.0),
            done,
            events,
            held_s: self.hold_since.map(|s| frame.t - s).unwrap_or(0.0),
            elapsed_s: elapsed,
        }
    }

    /// The attempt's figures; an attempt that ran out of frames is a failure.
    pub fn outcome(&self, success: bool, time_to_success_s: Option<f64>) -> PoseOutcome {
        let mut mean = [None; 9];
        for (m, (sum, n)) in mean.iter_mut().zip(self.sums.iter().zip(self.counts)) {
            if n > 0 {
                *m = Some(sum / n as f64);
            }
        }
        PoseOutcome {
            pose: self.pose.name.clone(),
            success,
            mean_errors: mean,
            time_to_success_s,
            held_s: self.best_hold,
            frames: self.counts.iter().copied().max().unwrap_or(0),
        }
    }
}
