//! The trainer: pose files, segment angles and per-joint scoring.

pub mod angles;
pub mod coach;
pub mod import;
pub mod pose;
pub mod synth;

pub use angles::{Joint, Keypoint};
pub use coach::{
    check_tolerance, parse_tolerance_deg, Coach, CoachEvent, Frame, FrameScore, PoseOutcome,
    TrainerConfig, TrainerConfigError, MAX_TOLERANCE_DEG,
};
pub use pose::{Bilingual, PoseError, PoseLibrary, PoseSpec};
