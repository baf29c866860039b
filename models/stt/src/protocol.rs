//! The line protocol between the engine and `tutor-stt`: one JSON object per
//! line each way. Documented in README ("Speech to text"). The engine's side
//! is `tutor_engine::perception::stt_child`; a change here is a change there.

use serde::{Deserialize, Serialize};

/// What the engine asks (stdin).
#[derive(Debug, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Request {
    /// Transcribe a WAV file. `stream`: feed it through voice activity
    /// detection chunk by chunk as if it were live, with partial results
    /// and end-of-speech latency, instead of in one pass.
    Transcribe {
        id: u64,
        wav: String,
        #[serde(default)]
        lang: Option<String>,
        #[serde(default)]
        stream: bool,
    },
    /// Listen on a microphone until one utterance has ended.
    Listen {
        id: u64,
        #[serde(default)]
        device: Option<String>,
        #[serde(default)]
        lang: Option<String>,
        /// Give up after this many seconds with no speech.
        #[serde(default = "default_wait")]
        max_wait_s: f64,
    },
    /// The names of the input devices.
    Devices {
        id: u64,
    },
    Quit,
}

fn default_wait() -> f64 {
    30.0
}

#[derive(Debug, Serialize, Clone)]
pub struct Segment {
    pub start_s: f64,
    pub end_s: f64,
    pub text: String,
}

/// What the ear reports (stdout).
#[derive(Debug, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    Ready {
        model: String,
        multilingual: bool,
        vad: bool,
    },
    /// Capture has started: the user can speak.
    Listening {
        id: u64,
    },
    SpeechStart {
        id: u64,
        t: f64,
    },
    /// The microphone's loudness while listening (dBFS, RMS over ~100 ms),
    /// for a level meter.
    Level {
        id: u64,
        dbfs: f64,
    },
    Partial {
        id: u64,
        text: String,
    },
    /// The utterance has ended; transcription is under way.
    Thinking {
        id: u64,
        t: f64,
    },
    Final {
        id: u64,
        text: String,
        segments: Vec<Segment>,
        audio_s: f64,
        elapsed_s: f64,
        /// From the end of speech (VAD) to this transcript, where streamed.
        #[serde(skip_serializing_if = "Option::is_none")]
        end_to_final_s: Option<f64>,
    },
    Devices {
        id: u64,
        devices: Vec<String>,
    },
    Error {
        #[serde(skip_serializing_if = "Option::is_none")]
        id: Option<u64>,
        /// `no_device`, `bad_audio`, `bad_request`, `model`, `no_speech`.
        code: String,
        message: String,
    },
}
