//! Every FAKE in one place, and the seams' contract suites.
//!
//! The fakes stand in for models and devices in tests and behind explicit
//! flags (`--fake-llm`, `--fake-stt`, `--fake-embedder`); each says FAKE in its
//! name and never replaces a real adapter silently. They are compiled
//! normally (not `cfg(test)`) because the app and the end-to-end tests use
//! them too.
//!
//! | seam | fake | real adapters |
//! |---|---|---|
//! | [`LanguageModel`](crate::llm::LanguageModel) | [`FakeLlm`] (scripted replies) | llama.cpp (`tutor-models`) |
//! | [`Embedder`](crate::memory::embed::Embedder) | [`FakeEmbedder`] (hashed words) | MiniLM |
//! | [`SpeechToText`](crate::perception::SpeechToText) | [`FakeSpeech`] | the `tutor-stt` child |
//! | [`PoseEstimator`](crate::perception::PoseEstimator), [`FaceEncoder`](crate::perception::FaceEncoder), [`FrameReader`](crate::perception::FrameReader) | [`FakePose`], [`FakeFaces`], [`FakeFrames`] | MoveNet, BlazeFace + dlib, ffmpeg |
//! | [`Synthesizer`](crate::voice::Synthesizer), [`AudioSink`](crate::voice::AudioSink) | [`FakeVoice`], [`FakeSink`] | Piper, espeak-ng; WAV file, sound card |
//! | [`Transport`](crate::robot::supervisor::Transport) | [`FakeTransport`] (peers switched off and on) | YARP, serial |
//! | [`RobotDriver`](crate::robot::RobotDriver) | `Supervised` over [`FakeTransport`] | `Supervised` over YARP or serial, the simulator |
//! | [`MemoryRecall`](crate::memory::recall::MemoryRecall) | [`FakeRecall`] | summaries on disk, the knowledge graph |
//!
//! [`Scratch`] is a test's temporary folder (a `tempfile::TempDir`).
//! [`falkor::FalkorServer`] is no fake: a real FalkorDB on a free loopback
//! port, for the graph contract suite that runs on both backends.
//!
//! [`contract`] states what each seam promises; the same suite runs on the
//! fake (`engine/tests/contracts.rs`) and on the real adapter
//! (`tests/tests/contracts.rs`).

pub mod contract;
pub mod embed;
pub mod falkor;
pub mod llm;
pub mod perception;
pub mod recall;
pub mod robot;
pub mod scratch;
pub mod voice;

pub use embed::FakeEmbedder;
pub use llm::{FakeLlm, ScriptExhausted};
pub use perception::{FakeFaces, FakeFrames, FakePose, FakeSpeech};
pub use recall::FakeRecall;
pub use robot::FakeTransport;
pub use scratch::Scratch;
pub use voice::{FakeSink, FakeVoice, Heard};
