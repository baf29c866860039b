//! The llama.cpp adapter (llama-cpp-2): loads a GGUF file, renders prompts with
//! the model's own chat template, reuses the KV cache for the unchanged prefix,
//! and samples every span under a GBNF grammar.

use llama_cpp_2::context::params::LlamaContextParams;
use llama_cpp_2::context::LlamaContext;
use llama_cpp_2::llama_backend::LlamaBackend;
use llama_cpp_2::llama_batch::LlamaBatch;
use llama_cpp_2::model::params::LlamaModelParams;
use llama_cpp_2::model::{LlamaChatMessage, LlamaChatTemplate, LlamaModel};
use llama_cpp_2::sampling::LlamaSampler;
use llama_cpp_2::token::logit_bias::LlamaLogitBias;
use llama_cpp_2::token::LlamaToken;
use std::io::Read;
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tutor_engine::llm::{
    Grammar, LanguageModel, LlmError, Message, ModelInfo, PromptStats, SampleOpts,
};

#[derive(Debug, Clone)]
pub struct LlamaConfig {
    pub threads: u32,
    pub context: u32,
    pub batch: u32,
    pub seed: u32,
}

impl Default for LlamaConfig {
    fn default() -> Self {
        Self {
            threads: 2,
            context: 4096,
            batch: 512,
            seed: 42,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("model file {0} does not exist; run `tutor models fetch` (or pass --model PATH)")]
    Missing(PathBuf),
    #[error("{path} is not a GGUF model file ({reason})")]
    NotGguf { path: PathBuf, reason: String },
    #[error("llama.cpp could not load {path}: {message}")]
    Load { path: PathBuf, message: String },
    #[error("{path} has no chat template; tutor needs an instruction-tuned (chat) model")]
    NoTemplate { path: PathBuf },
    #[error(
        "context of {asked} tokens for {path}: allowed {MIN_CONTEXT}..={trained} \
         (the model was trained on {trained}); pass a smaller --ctx"
    )]
    Context {
        path: PathBuf,
        asked: u32,
        trained: u32,
    },
}

/// Below this a session's system prompt and working memory do not fit.
pub const MIN_CONTEXT: u32 = 512;

/// llama.cpp's backend may be initialised once per process.
fn backend() -> &'static LlamaBackend {
    static BACKEND: OnceLock<LlamaBackend> = OnceLock::new();
    BACKEND.get_or_init(|| {
        let mut b = LlamaBackend::init().expect("llama backend initialises once");
        b.void_logs();
        b
    })
}

/// Refuse anything that is not a GGUF file before llama.cpp sees it.
pub fn check_gguf(path: &Path) -> Result<(), LoadError> {
    let mut f = std::fs::File::open(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::NotFound => LoadError::Missing(path.into()),
        _ => LoadError::NotGguf {
            path: path.into(),
            reason: e.to_string(),
        },
    })?;
    let mut magic = [0u8; 8];
    let n = f.read(&mut magic).map_err(|e| LoadError::NotGguf {
        path: path.into(),
        reason: e.to_string(),
    })?;
    if n < 8 || &magic[..4] != b"GGUF" {
        return Err(LoadError::NotGguf {
            path: path.into(),
            reason: "no GGUF magic at the start".into(),
        });
    }
    let version = u32::from_le_bytes([magic[4], magic[5], magic[6], magic[7]]);
    if !(2..=3).contains(&version) {
        return Err(LoadError::NotGguf {
            path: path.into(),
            reason: format!("unsupported GGUF version {version}"),
        });
    }
    Ok(())
}

pub struct LlamaLm {
    name: String,
    model: &'static LlamaModel,
    template: LlamaChatTemplate,
    ctx: LlamaContext<'static>,
    cfg: LlamaConfig,
    /// Tokens whose keys and values are in the cache, in order.
    cached: Vec<LlamaToken>,
    /// Tokens queued after `cached` and evaluated in one batch when the next
    /// span is sampled: a prompt, forced text and the previous span's closing
    /// token cost one decode call instead of one each.
    pending: Vec<LlamaToken>,
    rng_state: u32,
}

impl LlamaLm {
    pub fn load(path: &Path, cfg: LlamaConfig) -> Result<Self, LoadError> {
        check_gguf(path)?;
        let params = LlamaModelParams::default();
        let model =
            LlamaModel::load_from_file(backend(), path, &params).map_err(|e| LoadError::Load {
                path: path.into(),
                message: e.to_string(),
            })?;
        // The context borrows the model for its whole life; one model per process
        // lives until exit, so leaking it is the honest lifetime.
        // Checked before the context is made: llama.cpp allocates the whole
        // KV cache for whatever is asked, so 2e9 tokens would take every byte.
        let trained = model.n_ctx_train();
        if cfg.context < MIN_CONTEXT || (trained > 0 && cfg.context > trained) {
            return Err(LoadError::Context {
                path: path.into(),
                asked: cfg.context,
                trained,
            });
        }
        let model: &'static LlamaModel = Box::leak(Box::new(model));
        let template = model
            .chat_template(None)
            .map_err(|_| LoadError::NoTemplate { path: path.into() })?;
        let ctx_params = LlamaContextParams::default()
            .with_n_ctx(NonZeroU32::new(cfg.context))
            .with_n_batch(cfg.batch)
            .with_n_ubatch(cfg.batch)
            .with_n_threads(cfg.threads as i32)
            .with_n_threads_batch(cfg.threads as i32);
        let ctx = model
            .new_context(backend(), ctx_params)
            .map_err(|e| LoadError::Load {
                path: path.into(),
                message: e.to_string(),
            })?;
        let name = model.meta_val_str("general.name").unwrap_or_else(|_| {
            path.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        Ok(Self {
            name,
            model,
            template,
            ctx,
            rng_state: cfg.seed,
            cfg,
            cached: Vec::new(),
            pending: Vec::new(),
        })
    }

    fn tokenize(&self, text: &str, special: bool) -> Vec<LlamaToken> {
        self.model
            .vocab()
            .tokenize(text.as_bytes(), special, special)
    }

    /// Evaluate `tokens` after what is cached, keeping logits for the last one.
    fn eval(&mut self, tokens: &[LlamaToken]) -> Result<(), LlmError> {
        if tokens.is_empty() {
            return Ok(());
        }
        let total = self.cached.len() + tokens.len();
        if total > self.cfg.context as usize {
            return Err(LlmError::ContextFull {
                tokens: total,
                context: self.cfg.context as usize,
            });
        }
        let n_batch = self.cfg.batch as usize;
        for (ci, chunk) in tokens.chunks(n_batch).enumerate() {
            let mut batch = LlamaBatch::new(chunk.len(), 1);
            let last_chunk = (ci + 1) * n_batch >= tokens.len();
            for (i, t) in chunk.iter().enumerate() {
                let pos = (self.cached.len() + i) as i32;
                batch
                    .add(*t, pos, &[0], last_chunk && i + 1 == chunk.len())
                    .map_err(|e| LlmError::Backend(e.to_string()))?;
            }
            self.ctx
                .decode(&mut batch)
                .map_err(|e| LlmError::Backend(format!("decode: {e}")))?;
            self.cached.extend_from_slice(chunk);
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), LlmError> {
        let pending = std::mem::take(&mut self.pending);
        self.eval(&pending)
    }

    fn piece(&self, t: LlamaToken) -> Vec<u8> {
        self.model.vocab().token_to_piece(t, false, None)
    }
}

impl LanguageModel for LlamaLm {
    fn info(&self) -> ModelInfo {
        ModelInfo {
            name: self.name.clone(),
            threads: self.cfg.threads,
            context: self.cfg.context,
        }
    }

    fn start(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError> {
        let chat: Vec<LlamaChatMessage> = messages
            .iter()
            .map(|m| LlamaChatMessage::new(m.role.as_str().to_string(), m.content.clone()))
            .collect::<Result<_, _>>()
            .map_err(|e| LlmError::Backend(format!("message: {e}")))?;
        let text = self
            .model
            .apply_chat_template(&self.template, &chat, true)
            .map_err(|e| LlmError::Backend(format!("chat template: {e}")))?;
        let tokens = self.tokenize(&text, true);
        let mut keep = self
            .cached
            .iter()
            .zip(&tokens)
            .take_while(|(a, b)| a == b)
            .count();
        // Logits are needed for the last prompt token, so it is always evaluated.
        keep = keep.min(tokens.len().saturating_sub(1));
        self.ctx
            .clear_kv_cache_seq(Some(0), Some(keep as u32), None)
            .map_err(|e| LlmError::Backend(e.to_string()))?;
        self.cached.truncate(keep);
        let evaluated = tokens.len() - keep;
        self.pending = tokens[keep..].to_vec();
        Ok(PromptStats {
            total: tokens.len(),
            evaluated,
        })
    }

    fn push(&mut self, text: &str) -> Result<(), LlmError> {
        let tokens = self.tokenize(text, false);
        self.pending.extend(tokens);
        Ok(())
    }

    fn prefill(&mut self, messages: &[Message]) -> Result<PromptStats, LlmError> {
        let stats = self.start(messages)?;
        self.flush()?;
        Ok(stats)
    }

    fn sample(
        &mut self,
        grammar: &Grammar,
        opts: &SampleOpts,
        sink: &mut dyn FnMut(&str),
    ) -> Result<String, LlmError> {
        let (max_tokens, temperature) = (opts.max_tokens, opts.temperature);
        self.flush()?;
        let g = LlamaSampler::grammar(self.model, &grammar.gbnf, "root")
            .map_err(|e| LlmError::Grammar(format!("{e}: {}", grammar.gbnf)))?;
        self.rng_state = self
            .rng_state
            .wrapping_mul(1_664_525)
            .wrapping_add(1_013_904_223);
        let mut chain = vec![g];
        if !opts.prefer.is_empty() {
            let biases: Vec<LlamaLogitBias> = opts
                .prefer
                .iter()
                .filter_map(|(text, b)| {
                    self.tokenize(text, false)
                        .first()
                        .map(|t| LlamaLogitBias::new(*t, *b))
                })
                .collect();
            chain.push(LlamaSampler::logit_bias(self.model.n_vocab(), &biases));
        }
        if let Some(avoid) = &opts.avoid {
            // The penalty sampler only knows tokens it has accepted; feed it the
            // text to avoid before it joins the chain (the grammar must not see them).
            let mut pen = LlamaSampler::penalties(self.model.n_vocab(), 64, 1.3, 0.0, 0.2);
            pen.accept_many(self.tokenize(avoid, false));
            chain.push(pen);
        }
        let mut sampler = if temperature <= 0.0 {
            chain.push(LlamaSampler::greedy());
            LlamaSampler::chain_simple(chain)
        } else {
            chain.extend([
                LlamaSampler::top_k(40),
                LlamaSampler::top_p(0.9, 1),
                LlamaSampler::temp(temperature),
                LlamaSampler::dist(self.rng_state),
            ]);
            LlamaSampler::chain_simple(chain)
        };
        let mut bytes: Vec<u8> = Vec::new();
        let mut streamed = 0usize;
        let mut complete = false;
        for _ in 0..max_tokens {
            let t = sampler.sample(&self.ctx, -1);
            if self.model.vocab().is_eog(t) {
                complete = true;
                break;
            }
            bytes.extend_from_slice(&self.piece(t));
            // Stream whole UTF-8 characters only.
            let valid = match std::str::from_utf8(&bytes[streamed..]) {
                Ok(s) => s.len(),
                Err(e) => e.valid_up_to(),
            };
            if valid > 0 {
                let s = std::str::from_utf8(&bytes[streamed..streamed + valid]).expect("checked");
                let visible = s.strip_suffix(grammar.end.as_str()).unwrap_or(s);
                sink(visible);
                streamed += valid;
            }
            // The engine's grammars never contain their closing literal inside
            // the span, so seeing it means the span is complete: no need to spend
            // a sampling step on the end-of-generation token.
            if bytes.ends_with(grammar.end.as_bytes()) {
                self.pending.push(t);
                complete = true;
                break;
            }
            self.eval(&[t])?;
        }
        let mut out = String::from_utf8_lossy(&bytes).into_owned();
        if !complete && !out.ends_with(&grammar.end) {
            if out.is_empty() {
                return Err(LlmError::Exhausted { max_tokens });
            }
            self.push(&grammar.end)?;
            out.push_str(&grammar.end);
        }
        Ok(out)
    }
}
