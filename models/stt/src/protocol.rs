//! The line protocol between the engine and `tutor-stt`: one JSON object per
//! line each way (README, "Perception"). The types live in the serde-only
//! crate `tutor-stt-protocol`, shared with the engine's side
//! (`tutor_engine::perception::stt_child`), so both read and write the same
//! lines by construction.

pub use tutor_stt_protocol::{ErrorCode, Event, Request, Segment};
