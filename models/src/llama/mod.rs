//! The llama.cpp adapter (llama-cpp-2): loads a GGUF file, renders prompts with
//! the model's own chat template, reuses the KV cache for the unchanged prefix,
//! keeps evaluated system prompts on disk when asked (`cache`), and samples
//! every span under a GBNF grammar.

mod cache;

use llama_cpp_2::context::params::LlamaContextParams;
use llama_cpp_2::context::LlamaContext;
use llama_cpp_2::llama_backend::LlamaBackend;
use llama_cpp_2::llama_batch::LlamaBatch;
use llama_cpp_2::model::params::LlamaModelParams;
use llama_cpp_2::model::{LlamaChatMessage, LlamaChatTemplate, LlamaModel};
use llama_cpp_2::sampling::LlamaSampler;
use llama_cpp_2::token::data::LlamaTokenData;
use llama_cpp_2::token::data_array::LlamaTokenDataArray;
use llama_cpp_2::token::logit_bias::LlamaLogitBias;
use llama_cpp_2::token::LlamaToken;
use llama_cpp_2::LlamaStateSeqFlags;
use std::io::Read;
use std::num::NonZeroU32;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use tutor_engine::llm::{
    Grammar, LanguageModel, LlmError, Message, ModelInfo, PromptStats, SampleOpts,
};
use tutor_engine::voice::sentences::sentence_end;

#[derive(Debug, Clone)]
pub struct LlamaConfig {
    pub threads: u32,
    pub context: u32,
    pub batch: u32,
    pub seed: u32,
    /// What is done with system prompts of at least `cache::MIN_TOKENS`.
    pub prompt_cache: PromptCache,
    /// Pick each token as if unconstrained and match only it against the
    /// grammar, constraining the whole vocabulary only when it fails: the
    /// grammar's match over 151,936 tokens is a large part of a step on
    /// two cores, and a greedy pick is the same token either way (off: the
    /// grammar over every candidate at every step, the reference).
    pub grammar_pick_first: bool,
}

impl Default for LlamaConfig {
    fn default() -> Self {
        Self {
            threads: 2,
            context: 4096,
            batch: 512,
            seed: 42,
            prompt_cache: PromptCache::Off,
            grammar_pick_first: true,
        }
    }
}

/// Long system prompts kept evaluated between processes (`tutor ask`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub enum PromptCache {
    /// A prompt is evaluated as it comes, in batches across the system and
    /// the user messages.
    #[default]
    Off,
    /// A long system prompt is evaluated as a batch of its own, exactly as
    /// with a cache, and kept nowhere: the reference a cache is measured
    /// against gets the same numbers, so the same answers.
    Apart,
    /// As `Apart`, and the evaluated prompt is kept in this directory and
    /// loaded from it by the next process.
    Dir(PathBuf),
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
    /// The model file's identity, for the prompt cache's keys.
    identity: String,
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
            identity: cache::model_identity(path),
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

    /// The tokens of the system message alone, when they open `tokens` and
    /// are long enough to be worth a file.
    fn system_prefix(
        &self,
        chat: &[LlamaChatMessage],
        messages: &[Message],
        tokens: &[LlamaToken],
    ) -> Option<Vec<LlamaToken>> {
        if messages.first()?.role != tutor_engine::llm::Role::System {
            return None;
        }
        let text = self
            .model
            .apply_chat_template(&self.template, &chat[..1], false)
            .ok()?;
        let sys = self.tokenize(&text, true);
        (sys.len() >= cache::MIN_TOKENS && sys.len() < tokens.len() && tokens.starts_with(&sys))
            .then_some(sys)
    }

    /// Evaluate the system prompt `sys` as a batch of its own after the
    /// `keep` tokens of it already cached.
    fn eval_apart(&mut self, sys: &[LlamaToken], keep: usize) -> Result<usize, LlmError> {
        self.ctx
            .clear_kv_cache_seq(Some(0), Some(keep as u32), None)
            .map_err(|e| LlmError::Backend(e.to_string()))?;
        self.cached.truncate(keep);
        self.eval(&sys[keep..])?;
        Ok(sys.len())
    }

    /// Put `sys` in the KV cache from the prompt cache, or evaluate it (and
    /// save it there the second time it is seen); `keep` tokens of it are in the KV cache already. Returns
    /// how many tokens are cached now and whether they came from the file. A
    /// file that does not load is a miss, and is replaced.
    fn restore_or_save(
        &mut self,
        dir: &Path,
        sys: &[LlamaToken],
        keep: usize,
    ) -> Result<(usize, bool), LlmError> {
        let ids: Vec<i32> = sys.iter().map(|t| t.0).collect();
        let path = cache::path_for(dir, &self.identity, &ids);
        let mut keep = keep;
        let seen = cache::seen_for(&path);
        // A state file that did not load was seen before as surely as a mark.
        let seen_before = path.is_file() || seen.is_file();
        if let Some((loaded, payload)) = cache::read_state(&path) {
            self.ctx
                .clear_kv_cache_seq(Some(0), None, None)
                .map_err(|e| LlmError::Backend(e.to_string()))?;
            self.cached.clear();
            keep = 0;
            // SAFETY: the bytes are whole (their checksum agrees) and were
            // written by `save_state` from llama.cpp's own serialisation for
            // this model file and this build; llama.cpp checks their shape
            // again and refuses (returns false) what does not fit.
            let set = loaded == ids
                && unsafe {
                    self.ctx
                        .state_seq_set_data_ext(&payload, 0, LlamaStateSeqFlags::empty())
                };
            if set {
                self.cached = sys.to_vec();
                cache::touch(&path);
                tracing::debug!(path = %path.display(), tokens = sys.len(), "system prompt loaded");
                return Ok((sys.len(), true));
            }
            tracing::warn!(path = %path.display(), "a cached prompt did not load; evaluating it again");
            self.ctx
                .clear_kv_cache_seq(Some(0), None, None)
                .map_err(|e| LlmError::Backend(e.to_string()))?;
        }
        self.eval_apart(sys, keep)?;
        let saved = if seen_before {
            save_state(&self.ctx, dir, &path, &ids).map(|()| {
                let _ = std::fs::remove_file(&seen);
            })
        } else {
            mark_seen(dir, &seen)
        };
        if let Err(e) = saved {
            tracing::warn!(path = %path.display(), "the system prompt was not cached: {e}");
        }
        Ok((sys.len(), false))
    }
}

/// Note that a prompt was evaluated once, so that the next time it is saved.
fn mark_seen(dir: &Path, seen: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(seen)
        .map(|_| cache::evict(dir, cache::MAX_FILES))
        .or_else(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => Ok(()),
            _ => Err(format!("{}: {e}", seen.display())),
        })
}

/// Write the state of sequence 0 for `tokens` to `path` (`cache::write_state`).
fn save_state(
    ctx: &LlamaContext<'_>,
    dir: &Path,
    path: &Path,
    tokens: &[i32],
) -> Result<(), String> {
    let flags = LlamaStateSeqFlags::empty();
    let size = ctx.state_seq_get_size_ext(0, flags);
    let mut payload = vec![0u8; size];
    // SAFETY: `payload` has the size llama.cpp just said the state needs.
    let n = unsafe { ctx.state_seq_get_data_ext(payload.as_mut_ptr(), 0, flags) };
    if n != size {
        return Err(format!("llama.cpp wrote {n} bytes of a {size}-byte state"));
    }
    cache::write_state(dir, path, tokens, &payload)?;
    cache::evict(dir, cache::MAX_FILES);
    Ok(())
}

/// The samplers of one span: the grammar apart from the rest (logit bias,
/// penalties, then greedy or top-k/top-p/temperature), so that a pick can be
/// checked against the grammar alone.
struct Pick {
    grammar: LlamaSampler,
    rest: LlamaSampler,
    check_first: bool,
    eos: LlamaToken,
}

impl Pick {
    fn next(&mut self, ctx: &LlamaContext<'_>) -> LlamaToken {
        let all = ctx.token_data_array_ith(-1);
        let mut t = None;
        if self.check_first {
            let mut free = all.clone();
            self.rest.apply(&mut free);
            if let Some(c) = free.selected_token() {
                let mut one =
                    LlamaTokenDataArray::new(vec![LlamaTokenData::new(c, 0.0, 0.0)], false);
                self.grammar.apply(&mut one);
                if one.data[0].logit().is_finite() {
                    t = Some(c);
                }
            }
        }
        let t = t.unwrap_or_else(|| {
            let mut all = all;
            self.grammar.apply(&mut all);
            self.rest.apply(&mut all);
            // Greedy and dist always select; a grammar with no legal token
            // left has none, and end-of-generation closes the span.
            all.selected_token().unwrap_or(self.eos)
        });
        self.grammar.accept(t);
        self.rest.accept(t);
        t
    }
}

impl LlamaLm {
    /// Switch how spans are matched against their grammar (a bench measures
    /// both on one loaded model).
    pub fn set_grammar_pick_first(&mut self, on: bool) {
        self.cfg.grammar_pick_first = on;
    }

    /// With `one_sentence`, once the text sampled so far holds a whole
    /// sentence: stream the rest of it, drop what the last token added after
    /// it (that token was never evaluated), and close the span.
    fn end_at_sentence(
        &mut self,
        bytes: &mut Vec<u8>,
        piece_start: usize,
        streamed: usize,
        grammar: &Grammar,
        sink: &mut dyn FnMut(&str),
    ) -> Result<Option<String>, LlmError> {
        let valid = match std::str::from_utf8(bytes) {
            Ok(s) => s,
            Err(e) => std::str::from_utf8(&bytes[..e.valid_up_to()]).expect("checked"),
        };
        let Some(cut) = sentence_end(valid) else {
            return Ok(None);
        };
        // The mark was the previous token's last byte at the earliest.
        let cut = cut.max(piece_start);
        if cut > streamed {
            if let Ok(s) = std::str::from_utf8(&bytes[streamed..cut]) {
                sink(s);
            }
        }
        // The last token's bytes up to the mark are not in the cache yet.
        let head = std::str::from_utf8(&bytes[piece_start..cut]).unwrap_or("");
        self.push(&format!("{head}{}", grammar.end))?;
        bytes.truncate(cut);
        bytes.extend_from_slice(grammar.end.as_bytes());
        Ok(Some(String::from_utf8_lossy(bytes).into_owned()))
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
        let (mut loaded, mut evaluated_now) = (0, 0);
        let cache = self.cfg.prompt_cache.clone();
        if cache != PromptCache::Off {
            if let Some(sys) = self.system_prefix(&chat, messages, &tokens) {
                if keep < sys.len() {
                    let before = keep;
                    let from_file;
                    (keep, from_file) = match &cache {
                        PromptCache::Dir(dir) => self.restore_or_save(dir, &sys, keep)?,
                        _ => (self.eval_apart(&sys, keep)?, false),
                    };
                    if from_file {
                        loaded = keep;
                    } else {
                        evaluated_now = keep - before;
                    }
                }
            }
        }
        // Logits are needed for the last prompt token, so it is always evaluated.
        keep = keep.min(tokens.len().saturating_sub(1));
        self.ctx
            .clear_kv_cache_seq(Some(0), Some(keep as u32), None)
            .map_err(|e| LlmError::Backend(e.to_string()))?;
        self.cached.truncate(keep);
        let evaluated = tokens.len() - keep + evaluated_now;
        self.pending = tokens[keep..].to_vec();
        if loaded > 0 {
            tracing::debug!(loaded, evaluated, "prompt started from the prompt cache");
        }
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
        let mut chain = Vec::new();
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
        if temperature <= 0.0 {
            chain.push(LlamaSampler::greedy());
        } else {
            chain.extend([
                LlamaSampler::top_k(40),
                LlamaSampler::top_p(0.9, 1),
                LlamaSampler::temp(temperature),
                LlamaSampler::dist(self.rng_state),
            ]);
        }
        let mut pick = Pick {
            grammar: g,
            rest: LlamaSampler::chain_simple(chain),
            check_first: self.cfg.grammar_pick_first,
            eos: self.model.vocab().eos(),
        };
        let mut bytes: Vec<u8> = Vec::new();
        let mut streamed = 0usize;
        let mut complete = false;
        for _ in 0..max_tokens {
            let t = pick.next(&self.ctx);
            if self.model.vocab().is_eog(t) {
                complete = true;
                break;
            }
            let piece_start = bytes.len();
            bytes.extend_from_slice(&self.piece(t));
            if opts.one_sentence {
                if let Some(out) =
                    self.end_at_sentence(&mut bytes, piece_start, streamed, grammar, sink)?
                {
                    return Ok(out);
                }
            }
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
