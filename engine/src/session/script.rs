//! Session scripts: JSON lines, one event per line, for headless runs, tests
//! and demonstrations. Blank lines and lines starting with `#` are skipped.
//!
//! ```text
//! {"meta": {"title": "new user", "lang": "en", "memories": "../fixtures/memories"}}
//! {"face": "Marco"}                      // a known face; null for an unknown one
//! {"say": "Hi, I'm Marco", "expect": "identify"}
//! {"frames": {"synth": {"seconds": 14, "errors": {"left_knee": 50}, "fix_after_s": 4}}}
//! {"frames": {"file": "frames.jsonl"}}   // one Frame object per line
//! {"hear": "hello.wav", "expect": "identify"}   // speech, through the ear
//! {"frames": {"images": "shots/", "fps": 2}}    // photos through the pose model
//! {"frames": {"video": "clip.mp4", "fps": 10}}  // a video, through the pose model
//! {"frames": {"camera": "/dev/video0", "seconds": 20}}
//! {"face": {"image": "me.jpg"}}          // a face to identify (and enrol)
//! {"face": {"video": "corridor.mp4"}}    // a stream watched for who is there
//! {"face": {"camera": "/dev/video0", "seconds": 5}}
//! {"wait": 5}
//! ```

use crate::agent::tools::Tool;
use crate::lang::Lang;
use crate::perception::VisualSource;
use crate::trainer::synth::{SynthSpec, MAX_SYNTH_FPS, MAX_SYNTH_SECONDS};
use crate::trainer::Frame;
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Default)]
pub struct ScriptMeta {
    pub title: Option<String>,
    pub lang: Option<Lang>,
    /// A folder of earlier memory datasets (`<user>/<session>/`) copied into the
    /// home before the run when the home lacks them: a returning user's past.
    pub memories: Option<PathBuf>,
    /// What the user states in an annotated dialogue, by summary field
    /// (`name` and the keys of [`crate::memory::dataset::summary::FACT_FIELDS`]).
    pub facts: Option<std::collections::BTreeMap<String, Vec<String>>>,
}

#[derive(Debug, Clone)]
pub enum FrameSource {
    Inline(Vec<Frame>),
    File(PathBuf),
    Synth(SynthSpec),
    /// Real pixels, through the pose model.
    Visual(VisualSource),
}

#[derive(Debug, Clone)]
pub enum Event {
    Say {
        text: String,
        expect: Option<Tool>,
    },
    Face {
        name: Option<String>,
    },
    /// A photo to find, identify and perhaps enrol a face from.
    FaceImage {
        path: PathBuf,
    },
    /// Frames watched for who is there (images, a video or a camera), with
    /// or without a pose in progress.
    FaceStream(VisualSource),
    /// A WAV file to transcribe into a user turn.
    Hear {
        wav: PathBuf,
        expect: Option<Tool>,
        stream: bool,
    },
    Frames(FrameSource),
    Wait {
        seconds: f64,
    },
}

#[derive(Debug, Clone)]
pub struct ScriptLine {
    pub line: usize,
    pub event: Event,
}

#[derive(Debug, Clone)]
pub struct Script {
    pub path: PathBuf,
    pub meta: ScriptMeta,
    pub events: Vec<ScriptLine>,
    /// Annotated intents of user turns, by script line (dialogue corpora).
    pub intents: std::collections::BTreeMap<usize, crate::agent::intent::Intent>,
}

#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    #[error("cannot read script {path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}:{line}: {field}: {message}")]
    Invalid {
        path: PathBuf,
        line: usize,
        field: String,
        message: String,
    },
}

impl Script {
    pub fn load(path: &Path) -> Result<Self, ScriptError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScriptError::Read {
            path: path.into(),
            source,
        })?;
        Self::parse(path, &text)
    }

    pub fn parse(path: &Path, text: &str) -> Result<Self, ScriptError> {
        let base = path.parent().unwrap_or(Path::new("."));
        let mut meta = ScriptMeta::default();
        let mut events = Vec::new();
        let mut intents = std::collections::BTreeMap::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let s = raw.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            let err = |field: &str, message: String| ScriptError::Invalid {
                path: path.into(),
                line,
                field: field.into(),
                message,
            };
            let v: Value =
                serde_json::from_str(s).map_err(|e| err("line", format!("not JSON: {e}")))?;
            let obj = v
                .as_object()
                .ok_or_else(|| err("line", "expected a JSON object".into()))?;
            let kind = ["meta", "say", "hear", "face", "frames", "wait"]
                .into_iter()
                .find(|k| obj.contains_key(*k))
                .ok_or_else(|| {
                    err(
                        "line",
                        "expected one of meta, say, hear, face, frames, wait".into(),
                    )
                })?;
            let allowed: &[&str] = match kind {
                "say" => &["say", "expect", "intent"],
                "hear" => &["hear", "expect", "stream"],
                _ => &[kind],
            };
            if let Some(extra) = obj.keys().find(|k| !allowed.contains(&k.as_str())) {
                return Err(err(extra, format!("unexpected field beside {kind:?}")));
            }
            let val = &obj[kind];
            let event = match kind {
                "meta" => {
                    let m = val
                        .as_object()
                        .ok_or_else(|| err("meta", "expected an object".into()))?;
                    for (k, v) in m {
                        match k.as_str() {
                            "title" => meta.title = v.as_str().map(String::from),
                            "lang" => {
                                let l = v
                                    .as_str()
                                    .ok_or_else(|| err("meta.lang", "expected a string".into()))?;
                                meta.lang = Some(l.parse().map_err(|e| err("meta.lang", e))?);
                            }
                            "facts" => {
                                let m = v.as_object().ok_or_else(|| {
                                    err("meta.facts", "expected an object of fields".into())
                                })?;
                                let mut facts = std::collections::BTreeMap::new();
                                for (field, val) in m {
                                    let allowed = field == "name"
                                        || crate::memory::dataset::summary::FACT_FIELDS
                                            .contains(&field.as_str());
                                    if !allowed {
                                        return Err(err(
                                            &format!("meta.facts.{field}"),
                                            format!(
                                                "unknown field; allowed: name, {}",
                                                crate::memory::dataset::summary::FACT_FIELDS
                                                    .join(", ")
                                            ),
                                        ));
                                    }
                                    let items = match val {
                                        Value::String(s) => vec![s.clone()],
                                        Value::Array(a) => a
                                            .iter()
                                            .map(|x| x.as_str().map(String::from))
                                            .collect::<Option<Vec<_>>>()
                                            .ok_or_else(|| {
                                                err(
                                                    &format!("meta.facts.{field}"),
                                                    "expected a list of strings".into(),
                                                )
                                            })?,
                                        _ => {
                                            return Err(err(
                                                &format!("meta.facts.{field}"),
                                                "expected a string or a list of strings".into(),
                                            ))
                                        }
                                    };
                                    facts.insert(field.clone(), items);
                                }
                                meta.facts = Some(facts);
                            }
                            "memories" => {
                                let p = v.as_str().ok_or_else(|| {
                                    err("meta.memories", "expected a path".into())
                                })?;
                                meta.memories = Some(base.join(p));
                            }
                            other => {
                                return Err(err(&format!("meta.{other}"), "unknown field".into()))
                            }
                        }
                    }
                    continue;
                }
                "say" => {
                    let text = val
                        .as_str()
                        .ok_or_else(|| err("say", "expected a string".into()))?;
                    if text.trim().is_empty() {
                        return Err(err("say", "empty utterance".into()));
                    }
                    let expect = parse_expect(obj).map_err(|m| err("expect", m))?;
                    if let Some(v) = obj.get("intent") {
                        let name = v.as_str().unwrap_or_default();
                        let intent =
                            crate::agent::intent::Intent::from_name(name).ok_or_else(|| {
                                err(
                                    "intent",
                                    format!(
                                        "{v} is not an intent; allowed: {}",
                                        crate::agent::intent::Intent::ALL
                                            .map(|i| i.name())
                                            .join(", ")
                                    ),
                                )
                            })?;
                        intents.insert(line, intent);
                    }
                    Event::Say {
                        text: text.to_string(),
                        expect,
                    }
                }
                "hear" => {
                    let wav = val
                        .as_str()
                        .filter(|s| !s.trim().is_empty())
                        .ok_or_else(|| err("hear", "expected the path of a WAV file".into()))?;
                    let stream = match obj.get("stream") {
                        None => false,
                        Some(Value::Bool(b)) => *b,
                        Some(_) => return Err(err("stream", "expected true or false".into())),
                    };
                    Event::Hear {
                        wav: base.join(wav),
                        expect: parse_expect(obj).map_err(|m| err("expect", m))?,
                        stream,
                    }
                }
                "face" => {
                    match val {
                        Value::Null => Event::Face { name: None },
                        Value::String(s) => Event::Face {
                            name: Some(s.clone()),
                        },
                        Value::Object(o) if o.contains_key("image") => {
                            match (o.get("image").and_then(|v| v.as_str()), o.len()) {
                                (Some(p), 1) => Event::FaceImage { path: base.join(p) },
                                _ => return Err(err("face", "expected {\"image\": PATH}".into())),
                            }
                        }
                        // The same sources as frames for the pose, by the same rules.
                        Value::Object(_) => match parse_frames(val, base) {
                            Ok(FrameSource::Visual(src)) => Event::FaceStream(src),
                            Ok(_) => {
                                return Err(err(
                                    "face",
                                    "expected {\"image\": PATH}, or images, video or camera".into(),
                                ))
                            }
                            Err((f, m)) => {
                                return Err(err(
                                    &f.replacen("frames", "face", 1),
                                    m.replace(
                                        "synth, file, inline, images, video or camera",
                                        "image, images, video or camera",
                                    ),
                                ))
                            }
                        },
                        _ => return Err(err(
                            "face",
                            "expected a name, null, {\"image\": PATH} or a video, images or camera"
                                .into(),
                        )),
                    }
                }
                "wait" => {
                    let s = val
                        .as_f64()
                        .filter(|s| (0.0..=MAX_SYNTH_SECONDS).contains(s));
                    Event::Wait {
                        seconds: s.ok_or_else(|| {
                            err(
                                "wait",
                                format!("expected seconds in [0, {MAX_SYNTH_SECONDS}]"),
                            )
                        })?,
                    }
                }
                _ => Event::Frames(parse_frames(val, base).map_err(|(f, m)| err(&f, m))?),
            };
            events.push(ScriptLine { line, event });
        }
        Ok(Script {
            path: path.into(),
            meta,
            events,
            intents,
        })
    }

    /// Annotated user turns.
    pub fn annotated(&self) -> usize {
        self.events
            .iter()
            .filter(|l| {
                matches!(
                    l.event,
                    Event::Say {
                        expect: Some(_),
                        ..
                    } | Event::Hear {
                        expect: Some(_),
                        ..
                    }
                )
            })
            .count()
    }
}

fn parse_expect(obj: &serde_json::Map<String, Value>) -> Result<Option<Tool>, String> {
    match obj.get("expect") {
        None | Some(Value::Null) => Ok(None),
        Some(Value::String(s)) => Tool::from_name(s)
            .map(Some)
            .ok_or_else(|| format!("unknown stage {s:?}; stages: {}", stage_list())),
        Some(_) => Err("expected a stage name".into()),
    }
}

fn parse_frames(val: &Value, base: &Path) -> Result<FrameSource, (String, String)> {
    let o = val
        .as_object()
        .ok_or(("frames".to_string(), "expected an object".to_string()))?;
    // The same limits as synthetic clips: a camera asked for 1e12 s or a
    // video at 1e9 fps would hold the session for ever or ask the pose model
    // for frames it cannot deliver.
    let num = |k: &str, default: Option<f64>| -> Result<Option<f64>, (String, String)> {
        let max = if k == "fps" {
            MAX_SYNTH_FPS
        } else {
            MAX_SYNTH_SECONDS
        };
        match o.get(k) {
            None => Ok(default),
            Some(v) => v
                .as_f64()
                .filter(|x| *x > 0.0 && *x <= max)
                .map(Some)
                .ok_or((
                    format!("frames.{k}"),
                    format!("expected a number in (0, {max}]"),
                )),
        }
    };
    let path = |k: &str| -> Result<Option<PathBuf>, (String, String)> {
        match o.get(k) {
            None => Ok(None),
            Some(v) => v
                .as_str()
                .map(|p| Some(base.join(p)))
                .ok_or((format!("frames.{k}"), "expected a path".to_string())),
        }
    };
    if let Some(p) = path("images")? {
        let fps = num("fps", Some(1.0))?.unwrap_or(1.0);
        return Ok(FrameSource::Visual(VisualSource::Images { path: p, fps }));
    }
    if let Some(p) = path("video")? {
        return Ok(FrameSource::Visual(VisualSource::Video {
            path: p,
            fps: num("fps", None)?,
        }));
    }
    if let Some(v) = o.get("camera") {
        let device = v.as_str().ok_or((
            "frames.camera".to_string(),
            "expected a device such as /dev/video0".to_string(),
        ))?;
        return Ok(FrameSource::Visual(VisualSource::Camera {
            device: device.into(),
            seconds: num("seconds", Some(10.0))?.unwrap_or(10.0),
            fps: num("fps", Some(15.0))?.unwrap_or(15.0),
        }));
    }
    if let Some(v) = o.get("synth") {
        let spec: SynthSpec = serde_json::from_value(v.clone())
            .map_err(|e| ("frames.synth".to_string(), e.to_string()))?;
        // At load, so the script's line is named and no frame is made.
        spec.check()
            .map_err(|e| (format!("frames.synth.{}", e.field), e.to_string()))?;
        return Ok(FrameSource::Synth(spec));
    }
    if let Some(v) = o.get("file") {
        let p = v
            .as_str()
            .ok_or(("frames.file".to_string(), "expected a path".to_string()))?;
        return Ok(FrameSource::File(base.join(p)));
    }
    if let Some(v) = o.get("inline") {
        let frames: Vec<Frame> = serde_json::from_value(v.clone())
            .map_err(|e| ("frames.inline".to_string(), e.to_string()))?;
        return Ok(FrameSource::Inline(frames));
    }
    Err((
        "frames".into(),
        "expected synth, file, inline, images, video or camera".into(),
    ))
}

/// Frames from a JSON-lines file of `Frame` objects, with line-numbered errors.
pub fn load_frames_file(path: &Path) -> Result<Vec<Frame>, ScriptError> {
    let text = std::fs::read_to_string(path).map_err(|source| ScriptError::Read {
        path: path.into(),
        source,
    })?;
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        let f: Frame = serde_json::from_str(l).map_err(|e| ScriptError::Invalid {
            path: path.into(),
            line: i + 1,
            field: "frame".into(),
            message: e.to_string(),
        })?;
        out.push(f);
    }
    Ok(out)
}

fn stage_list() -> String {
    Tool::ALL
        .iter()
        .map(|t| t.name())
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Script, ScriptError> {
        Script::parse(Path::new("s.jsonl"), s)
    }

    #[test]
    fn parses_every_event_kind() {
        let s = parse(
            "# comment\n{\"meta\":{\"lang\":\"it\"}}\n{\"face\":null}\n{\"say\":\"ciao\",\"expect\":\"identify\"}\n{\"wait\":2}\n{\"frames\":{\"synth\":{\"seconds\":3}}}\n",
        )
        .unwrap();
        assert_eq!(s.meta.lang, Some(Lang::It));
        assert_eq!(s.events.len(), 4);
        assert_eq!(s.annotated(), 1);
        assert_eq!(s.events[1].line, 4);
    }

    #[test]
    fn parses_perception_events_relative_to_the_script() {
        let s = Script::parse(
            Path::new("dir/s.jsonl"),
            "{\"hear\":\"a.wav\",\"expect\":\"chat\",\"stream\":true}\n{\"face\":{\"image\":\"f.jpg\"}}\n{\"frames\":{\"images\":\"shots\",\"fps\":2}}\n{\"frames\":{\"video\":\"v.mp4\"}}\n",
        )
        .unwrap();
        assert!(
            matches!(&s.events[0].event, Event::Hear { wav, expect: Some(Tool::Chat), stream: true } if wav == Path::new("dir/a.wav"))
        );
        assert!(
            matches!(&s.events[1].event, Event::FaceImage { path } if path == Path::new("dir/f.jpg"))
        );
        assert!(
            matches!(&s.events[2].event, Event::Frames(FrameSource::Visual(VisualSource::Images { fps, .. })) if *fps == 2.0)
        );
        assert!(matches!(
            &s.events[3].event,
            Event::Frames(FrameSource::Visual(VisualSource::Video { fps: None, .. }))
        ));
        assert_eq!(s.annotated(), 1);
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = parse("{\"say\":\"hi\"}\n{\"say\":\"x\",\"expect\":\"shwo_pose\"}").unwrap_err();
        let m = e.to_string();
        assert!(
            m.starts_with("s.jsonl:2: expect: unknown stage \"shwo_pose\""),
            "{m}"
        );
        let e = parse("{\"wait\":-1}").unwrap_err().to_string();
        assert!(e.contains(":1: wait:"), "{e}");
        let e = parse("{\"frames\":{\"synth\":{\"secs\":3}}}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("frames.synth") && e.contains("secs"), "{e}");
        let e = parse("{\"frames\":{\"synth\":{\"seconds\":1e12}}}")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(":1: frames.synth.seconds: ") && e.contains("(0, 86400]"),
            "{e}"
        );
        let e = parse("{\"hear\":\"\"}").unwrap_err().to_string();
        assert!(e.contains(":1: hear:"), "{e}");
        for line in [
            "{\"frames\":{\"camera\":\"/dev/video0\",\"seconds\":1e12}}",
            "{\"frames\":{\"camera\":\"/dev/video0\",\"fps\":1e9}}",
            "{\"frames\":{\"images\":\"shots\",\"fps\":121}}",
            "{\"wait\":1e300}",
        ] {
            let e = parse(line).unwrap_err().to_string();
            assert!(
                e.contains(":1: ") && (e.contains("(0, ") || e.contains("[0, ")),
                "{line}: {e}"
            );
        }
        let e = parse("{\"frames\":{\"video\":\"v.mp4\",\"fps\":0}}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("frames.fps"), "{e}");
        let e = parse("not json").unwrap_err().to_string();
        assert!(e.contains(":1: line: not JSON"), "{e}");
    }

    #[test]
    fn a_face_stream_takes_the_sources_of_frames() {
        let s = parse("{\"face\":{\"video\":\"corridor.mp4\",\"fps\":5}}\n{\"face\":{\"camera\":\"/dev/video0\",\"seconds\":3}}").unwrap();
        assert!(matches!(
            &s.events[0].event,
            Event::FaceStream(VisualSource::Video { fps: Some(f), .. }) if *f == 5.0
        ));
        assert!(matches!(
            &s.events[1].event,
            Event::FaceStream(VisualSource::Camera { seconds, .. }) if *seconds == 3.0
        ));
        let e = parse("{\"face\":{\"video\":\"v.mp4\",\"fps\":1e9}}")
            .unwrap_err()
            .to_string();
        assert!(e.contains(":1: face.fps: ") && e.contains("(0, "), "{e}");
        let e = parse("{\"face\":{\"synth\":{\"seconds\":3}}}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("images, video or camera"), "{e}");
        let e = parse("{\"face\":{\"clip\":\"v.mp4\"}}")
            .unwrap_err()
            .to_string();
        assert!(e.contains("image, images, video or camera"), "{e}");
    }
}
