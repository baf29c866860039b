//! Sentence embeddings with all-MiniLM-L6-v2 on candle (CPU): BERT, mean
//! pooling over the attention mask, L2 normalisation, as sentence-transformers
//! does for this model.

use candle_core::{DType, Device, Tensor};
use candle_nn::VarBuilder;
use candle_transformers::models::bert::{BertModel, Config};
use std::path::{Path, PathBuf};
use tokenizers::{PaddingParams, Tokenizer, TruncationParams};
use tutor_engine::memory::embed::{normalise, EmbedError, Embedder};

pub const WEIGHTS: &str = "all-minilm-l6-v2.safetensors";
pub const TOKENIZER: &str = "all-minilm-l6-v2.tokenizer.json";
pub const CONFIG: &str = "all-minilm-l6-v2.config.json";
/// Tokens per text; the model was trained on 256 (longer input is cut).
const MAX_TOKENS: usize = 256;

#[derive(Debug, thiserror::Error)]
pub enum MiniLmError {
    #[error("embedding model file {0} is missing; run `tutor models fetch`")]
    Missing(PathBuf),
    #[error("embedding model {path}: {message}")]
    Load { path: PathBuf, message: String },
}

pub struct MiniLm {
    model: BertModel,
    tokenizer: Tokenizer,
    dim: usize,
}

impl MiniLm {
    /// Load the three files from the models folder.
    pub fn load(models: &Path) -> Result<Self, MiniLmError> {
        let paths = [WEIGHTS, TOKENIZER, CONFIG].map(|f| models.join(f));
        for p in &paths {
            if !p.is_file() {
                return Err(MiniLmError::Missing(p.clone()));
            }
        }
        let [weights, tok, cfg] = paths;
        let load_err = |path: &Path, e: &dyn std::fmt::Display| MiniLmError::Load {
            path: path.into(),
            message: e.to_string(),
        };
        let config: Config =
            serde_json::from_str(&std::fs::read_to_string(&cfg).map_err(|e| load_err(&cfg, &e))?)
                .map_err(|e| load_err(&cfg, &e))?;
        let mut tokenizer = Tokenizer::from_file(&tok).map_err(|e| load_err(&tok, &e))?;
        tokenizer.with_padding(Some(PaddingParams::default()));
        tokenizer
            .with_truncation(Some(TruncationParams {
                max_length: MAX_TOKENS,
                ..Default::default()
            }))
            .map_err(|e| load_err(&tok, &e))?;
        // SAFETY: the file is memory-mapped read-only and not modified while
        // mapped (models are written once, atomically, by the fetcher).
        let vb =
            unsafe { VarBuilder::from_mmaped_safetensors(&[&weights], DType::F32, &Device::Cpu) }
                .map_err(|e| load_err(&weights, &e))?;
        let model = BertModel::load(vb, &config).map_err(|e| load_err(&weights, &e))?;
        Ok(MiniLm {
            model,
            tokenizer,
            dim: config.hidden_size,
        })
    }

    fn run(&self, texts: &[String]) -> Result<Vec<Vec<f32>>, String> {
        let enc = self
            .tokenizer
            .encode_batch(texts.to_vec(), true)
            .map_err(|e| e.to_string())?;
        let n = enc.len();
        let len = enc.iter().map(|e| e.get_ids().len()).max().unwrap_or(0);
        let mut ids = Vec::with_capacity(n * len);
        let mut mask = Vec::with_capacity(n * len);
        for e in &enc {
            ids.extend(e.get_ids().iter().map(|&i| i as i64));
            mask.extend(e.get_attention_mask().iter().map(|&m| m as i64));
        }
        let dev = &Device::Cpu;
        let ids = Tensor::from_vec(ids, (n, len), dev).map_err(|e| e.to_string())?;
        let mask = Tensor::from_vec(mask, (n, len), dev).map_err(|e| e.to_string())?;
        let types = ids.zeros_like().map_err(|e| e.to_string())?;
        let out = self
            .model
            .forward(&ids, &types, Some(&mask))
            .map_err(|e| e.to_string())?;
        // Mean over real tokens only.
        let m = mask
            .to_dtype(DType::F32)
            .and_then(|m| m.unsqueeze(2))
            .map_err(|e| e.to_string())?;
        let summed = out
            .broadcast_mul(&m)
            .and_then(|x| x.sum(1))
            .map_err(|e| e.to_string())?;
        let counts = m.sum(1).map_err(|e| e.to_string())?;
        let mean = summed.broadcast_div(&counts).map_err(|e| e.to_string())?;
        let mut rows: Vec<Vec<f32>> = mean.to_vec2().map_err(|e| e.to_string())?;
        rows.iter_mut().for_each(|r| normalise(r));
        Ok(rows)
    }
}

impl Embedder for MiniLm {
    fn name(&self) -> String {
        "all-minilm-l6-v2".into()
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn embed(&mut self, texts: &[String]) -> Result<Vec<Vec<f32>>, EmbedError> {
        let mut out = Vec::with_capacity(texts.len());
        // Small batches: padding to the longest text wastes less.
        for batch in texts.chunks(8) {
            out.extend(self.run(batch).map_err(EmbedError::Backend)?);
        }
        Ok(out)
    }
}
