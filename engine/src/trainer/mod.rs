//! The trainer: pose files, segment angles and per-joint scoring.

pub mod angles;
pub mod coach;
pub mod pose;
pub mod synth;

pub use angles::{Joint, Keypoint};
pub use coach::{Coach, CoachEvent, Frame, FrameScore, PoseOutcome, TrainerConfig};
pub use pose::{Bilingual, PoseError, PoseLibrary, PoseSpec};
