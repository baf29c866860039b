//! A Piper (VITS) voice through ONNX Runtime. Phonemes come from the
//! `espeak-ng` program (`--ipa`; GPL-3, so called, not linked), then the
//! voice's phoneme-id map, then the model, one sentence at a time.

use crate::onnx::{load_session, model_err};
use ort::session::Session;
use ort::value::Tensor;
use std::collections::HashMap;
use std::path::Path;
use std::process::Command;
use tutor_engine::perception::PerceptionError;
use tutor_engine::voice::sentences;

pub struct Piper {
    session: Session,
    ids: HashMap<char, i64>,
    pub sample_rate: u32,
    voice: String,
    scales: [f32; 3],
}

impl Piper {
    /// `model` is the `.onnx`, `config` its `.onnx.json`. ONNX Runtime must
    /// be loaded first (`onnx::init_runtime`).
    pub fn load(model: &Path, config: &Path, threads: usize) -> Result<Self, PerceptionError> {
        let bad = |m: String| PerceptionError::bad(config.display(), m);
        let text = std::fs::read_to_string(config).map_err(|e| bad(e.to_string()))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| bad(e.to_string()))?;
        let mut ids = HashMap::new();
        for (k, v) in v["phoneme_id_map"]
            .as_object()
            .ok_or_else(|| bad("no phoneme_id_map".into()))?
        {
            let mut chars = k.chars();
            if let (Some(c), None, Some(id)) = (chars.next(), chars.next(), v[0].as_i64()) {
                ids.insert(c, id);
            }
        }
        for c in ['_', '^', '$'] {
            if !ids.contains_key(&c) {
                return Err(bad(format!("the phoneme map lacks {c:?}")));
            }
        }
        let inf = &v["inference"];
        Ok(Piper {
            session: load_session(model, threads)?,
            ids,
            sample_rate: v["audio"]["sample_rate"].as_u64().unwrap_or(22_050) as u32,
            voice: v["espeak"]["voice"].as_str().unwrap_or("en-us").to_string(),
            scales: [
                inf["noise_scale"].as_f64().unwrap_or(0.667) as f32,
                inf["length_scale"].as_f64().unwrap_or(1.0) as f32,
                inf["noise_w"].as_f64().unwrap_or(0.8) as f32,
            ],
        })
    }

    /// IPA for one sentence, its clause punctuation kept (espeak drops it,
    /// and the voice was trained with it).
    fn phonemes(&self, sentence: &str) -> Result<String, PerceptionError> {
        let mut out = String::new();
        let mut clause = String::new();
        let flush = |clause: &mut String,
                     punct: Option<char>,
                     out: &mut String|
         -> Result<(), PerceptionError> {
            if !clause.trim().is_empty() {
                let o = Command::new("espeak-ng")
                    .args(["-q", "--ipa", "-v", &self.voice])
                    .arg(clause.trim())
                    .output()
                    .map_err(|e| {
                        PerceptionError::Model(format!("espeak-ng: {e} (./setup.sh installs it)"))
                    })?;
                if !o.status.success() {
                    return Err(PerceptionError::Model(format!(
                        "espeak-ng: {}",
                        String::from_utf8_lossy(&o.stderr)
                    )));
                }
                let ipa = String::from_utf8_lossy(&o.stdout);
                if !out.is_empty() {
                    out.push(' ');
                }
                out.push_str(&ipa.split_whitespace().collect::<Vec<_>>().join(" "));
            }
            if let Some(p) = punct {
                out.push(p);
            }
            clause.clear();
            Ok(())
        };
        for c in sentence.chars() {
            if matches!(c, ',' | ';' | ':' | '.' | '!' | '?') {
                flush(&mut clause, Some(c), &mut out)?;
            } else {
                clause.push(c);
            }
        }
        flush(&mut clause, None, &mut out)?;
        Ok(out)
    }

    /// Piper's id sequence: `^`, each phoneme followed by the pad `_`, `$`.
    fn ids(&self, phonemes: &str) -> Vec<i64> {
        let pad = self.ids[&'_'];
        let mut v = vec![self.ids[&'^'], pad];
        for c in phonemes.chars() {
            if let Some(id) = self.ids.get(&c) {
                v.push(*id);
                v.push(pad);
            }
        }
        v.push(self.ids[&'$']);
        v
    }

    /// Audio (mono, `sample_rate`, about −1..1) for `text`, sentence by
    /// sentence (cut by the speaker's own splitter, `voice::sentences`).
    pub fn synthesize(&mut self, text: &str) -> Result<Vec<f32>, PerceptionError> {
        let mut audio = vec![];
        for sentence in sentences::split(text, sentences::MAX_CHARS) {
            let ids = self.ids(&self.phonemes(&sentence)?);
            let n = ids.len();
            let input = Tensor::from_array(([1usize, n], ids)).map_err(model_err)?;
            let lengths = Tensor::from_array(([1usize], vec![n as i64])).map_err(model_err)?;
            let scales = Tensor::from_array(([3usize], self.scales.to_vec())).map_err(model_err)?;
            let out = self
                .session
                .run(ort::inputs!["input" => input, "input_lengths" => lengths, "scales" => scales])
                .map_err(model_err)?;
            let (_, a) = out[0].try_extract_tensor::<f32>().map_err(model_err)?;
            audio.extend_from_slice(a);
            // A short breath between sentences.
            audio.extend(std::iter::repeat_n(0.0, self.sample_rate as usize / 5));
        }
        Ok(audio)
    }
}

impl tutor_engine::voice::Synthesizer for Piper {
    fn name(&self) -> String {
        format!("piper ({})", self.voice)
    }

    fn sample_rate(&self) -> u32 {
        self.sample_rate
    }

    fn synthesize(&mut self, sentence: &str) -> Result<Vec<f32>, tutor_engine::voice::VoiceError> {
        Piper::synthesize(self, sentence).map_err(|e| tutor_engine::voice::VoiceError::Synth {
            voice: "piper".into(),
            message: e.to_string(),
        })
    }
}
