//! The virtual study: synthetic users (bios), a user simulator that talks to
//! the tutor, questions with computed ground truth, the exact scorers, Ragas
//! faithfulness with a local judge, and the report.

pub mod bio;
pub mod dialogues;
pub mod faithfulness;
pub mod generate;
pub mod harness;
pub mod oracle;
pub mod paper;
pub mod population;
pub mod questions;
pub mod replay;
pub mod report;
pub mod rng;
pub mod score;
pub mod simulator;
pub mod study;
pub mod truth;
