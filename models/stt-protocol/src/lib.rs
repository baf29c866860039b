//! The line protocol between the engine and `tutor-stt`: one JSON object per
//! line each way, documented in README ("Perception"). Both sides use these
//! types: the ear (`tutor-stt`) reads [`Request`]s on stdin and writes
//! [`Event`]s on stdout; the engine (`tutor_engine::perception::stt_child`)
//! writes the requests and reads the events. serde only, so the engine can
//! depend on it without linking a model.
//!
//! ```text
//! -> {"op":"transcribe","id":1,"wav":"/abs/x.wav","lang":"en","stream":false}
//! <- {"event":"final","id":1,"text":"Hello.","segments":[...],"audio_s":2.9,"elapsed_s":3.1}
//! ```

pub mod wav;

use serde::{Deserialize, Serialize};

/// What the engine asks (the ear's stdin).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Request {
    /// Transcribe a WAV file (an absolute path: the child resolves paths
    /// against its own directory). `stream`: feed it through voice activity
    /// detection chunk by chunk as if it were live, with partial results and
    /// end-of-speech latency, instead of in one pass.
    Transcribe {
        id: u64,
        wav: String,
        #[serde(default)]
        lang: Option<String>,
        #[serde(default)]
        stream: bool,
        /// The tutor's own voice as it was played into this recording:
        /// taken out before anything is heard (echo cancellation).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        echo: Option<Echo>,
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
    /// The tutor's voice, as it goes to the loudspeaker now (16 kHz, as
    /// 16-bit samples): the ear takes its echo out of what the microphone
    /// hears from this moment on. Sent while listening too; no answer.
    Played {
        samples: Vec<i16>,
    },
    /// The voice was cut short now (the user talked over it): what was
    /// sent of it and not yet played never reaches the loudspeaker.
    Silenced,
    Quit,
}

/// What the loudspeaker played: a WAV file (an absolute path), whose first
/// sample left the loudspeaker `at_s` seconds into the recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Echo {
    pub wav: String,
    #[serde(default)]
    pub at_s: f64,
}

fn default_wait() -> f64 {
    30.0
}

impl Request {
    /// The request's id (`Quit` has none).
    pub fn id(&self) -> Option<u64> {
        match self {
            Request::Transcribe { id, .. }
            | Request::Listen { id, .. }
            | Request::Devices { id } => Some(*id),
            Request::Played { .. } | Request::Silenced | Request::Quit => None,
        }
    }
}

/// One piece of a transcript, in seconds from the start of the audio.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub start_s: f64,
    pub end_s: f64,
    pub text: String,
}

/// Why a request failed (the `code` of an `error` event).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// No microphone (or not the one asked for).
    NoDevice,
    /// The microphone failed while listening.
    Device,
    /// Nothing was said within `max_wait_s`.
    NoSpeech,
    /// The WAV file could not be read.
    BadAudio,
    /// The request could not be parsed or cannot be served by this ear.
    BadRequest,
    /// The model failed (or could not be loaded).
    Model,
    /// A code this version does not know (a newer ear).
    #[serde(other)]
    Unknown,
}

/// What the ear reports (its stdout).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Event {
    /// The first line: the model is loaded.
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
        #[serde(default, skip_serializing_if = "Option::is_none")]
        end_to_final_s: Option<f64>,
        /// Of that, the final transcription pass (the rest is the silence
        /// the endpointer waits for, and any lag behind the audio).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        final_s: Option<f64>,
    },
    Devices {
        id: u64,
        devices: Vec<String>,
    },
    Error {
        /// The failed request's id; none when the request could not be read.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        id: Option<u64>,
        code: ErrorCode,
        message: String,
    },
}

impl Event {
    /// The id of the request the event answers (`Ready` and unreadable
    /// requests' errors have none).
    pub fn id(&self) -> Option<u64> {
        match self {
            Event::Ready { .. } => None,
            Event::Error { id, .. } => *id,
            Event::Listening { id }
            | Event::SpeechStart { id, .. }
            | Event::Level { id, .. }
            | Event::Partial { id, .. }
            | Event::Thinking { id, .. }
            | Event::Final { id, .. }
            | Event::Devices { id, .. } => Some(*id),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line<T: Serialize>(v: &T) -> String {
        serde_json::to_string(v).unwrap()
    }

    #[test]
    fn requests_are_the_documented_lines() {
        let t = Request::Transcribe {
            id: 1,
            wav: "/abs/x.wav".into(),
            lang: Some("en".into()),
            stream: false,
            echo: None,
        };
        assert_eq!(
            line(&t),
            r#"{"op":"transcribe","id":1,"wav":"/abs/x.wav","lang":"en","stream":false}"#
        );
        let e = Request::Transcribe {
            id: 4,
            wav: "/abs/mix.wav".into(),
            lang: None,
            stream: true,
            echo: Some(Echo {
                wav: "/abs/voice.wav".into(),
                at_s: 0.5,
            }),
        };
        assert_eq!(
            line(&e),
            r#"{"op":"transcribe","id":4,"wav":"/abs/mix.wav","lang":null,"stream":true,"echo":{"wav":"/abs/voice.wav","at_s":0.5}}"#
        );
        assert_eq!(serde_json::from_str::<Request>(&line(&e)).unwrap(), e);
        let l = Request::Listen {
            id: 2,
            device: None,
            lang: None,
            max_wait_s: 30.0,
        };
        assert_eq!(
            line(&l),
            r#"{"op":"listen","id":2,"device":null,"lang":null,"max_wait_s":30.0}"#
        );
        assert_eq!(
            line(&Request::Devices { id: 3 }),
            r#"{"op":"devices","id":3}"#
        );
        assert_eq!(line(&Request::Quit), r#"{"op":"quit"}"#);
        for r in [t, l, Request::Devices { id: 3 }, Request::Quit] {
            assert_eq!(serde_json::from_str::<Request>(&line(&r)).unwrap(), r);
        }
    }

    #[test]
    fn optional_request_fields_have_their_defaults() {
        let r: Request = serde_json::from_str(r#"{"op":"listen","id":2}"#).unwrap();
        assert_eq!(
            r,
            Request::Listen {
                id: 2,
                device: None,
                lang: None,
                max_wait_s: 30.0
            }
        );
        let r: Request =
            serde_json::from_str(r#"{"op":"transcribe","id":1,"wav":"a.wav"}"#).unwrap();
        assert_eq!(
            r,
            Request::Transcribe {
                id: 1,
                wav: "a.wav".into(),
                lang: None,
                stream: false,
                echo: None
            }
        );
    }

    #[test]
    fn events_are_the_documented_lines_and_read_back() {
        let cases = [
            (
                Event::Ready {
                    model: "ggml-tiny.en".into(),
                    multilingual: false,
                    vad: true,
                },
                r#"{"event":"ready","model":"ggml-tiny.en","multilingual":false,"vad":true}"#,
            ),
            (
                Event::Listening { id: 2 },
                r#"{"event":"listening","id":2}"#,
            ),
            (
                Event::SpeechStart { id: 2, t: 0.42 },
                r#"{"event":"speech_start","id":2,"t":0.42}"#,
            ),
            (
                Event::Level { id: 2, dbfs: -30.5 },
                r#"{"event":"level","id":2,"dbfs":-30.5}"#,
            ),
            (
                Event::Partial {
                    id: 2,
                    text: "hello my".into(),
                },
                r#"{"event":"partial","id":2,"text":"hello my"}"#,
            ),
            (
                Event::Thinking { id: 2, t: 2.9 },
                r#"{"event":"thinking","id":2,"t":2.9}"#,
            ),
            (
                Event::Final {
                    id: 2,
                    text: "Hello.".into(),
                    segments: vec![Segment {
                        start_s: 0.4,
                        end_s: 2.2,
                        text: "Hello.".into(),
                    }],
                    audio_s: 2.9,
                    elapsed_s: 3.1,
                    end_to_final_s: Some(1.4),
                    final_s: None,
                },
                r#"{"event":"final","id":2,"text":"Hello.","segments":[{"start_s":0.4,"end_s":2.2,"text":"Hello."}],"audio_s":2.9,"elapsed_s":3.1,"end_to_final_s":1.4}"#,
            ),
            (
                Event::Final {
                    id: 1,
                    text: String::new(),
                    segments: vec![],
                    audio_s: 2.0,
                    elapsed_s: 0.5,
                    end_to_final_s: None,
                    final_s: None,
                },
                r#"{"event":"final","id":1,"text":"","segments":[],"audio_s":2.0,"elapsed_s":0.5}"#,
            ),
            (
                Event::Devices {
                    id: 3,
                    devices: vec!["default".into()],
                },
                r#"{"event":"devices","id":3,"devices":["default"]}"#,
            ),
            (
                Event::Error {
                    id: Some(2),
                    code: ErrorCode::NoSpeech,
                    message: "no speech in 30 s".into(),
                },
                r#"{"event":"error","id":2,"code":"no_speech","message":"no speech in 30 s"}"#,
            ),
            (
                Event::Error {
                    id: None,
                    code: ErrorCode::BadRequest,
                    message: "x".into(),
                },
                r#"{"event":"error","code":"bad_request","message":"x"}"#,
            ),
        ];
        for (ev, want) in cases {
            assert_eq!(line(&ev), want);
            assert_eq!(serde_json::from_str::<Event>(want).unwrap(), ev);
        }
    }

    #[test]
    fn an_unknown_error_code_still_reads() {
        let e: Event =
            serde_json::from_str(r#"{"event":"error","id":4,"code":"gremlins","message":"m"}"#)
                .unwrap();
        assert_eq!(
            e,
            Event::Error {
                id: Some(4),
                code: ErrorCode::Unknown,
                message: "m".into()
            }
        );
    }
}
