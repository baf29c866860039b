//! The RAG baseline: summaries cut into 500-character chunks with 50
//! characters of overlap, each with its user and session, found by BM25
//! (tantivy) and by dense similarity (the embedder), fused by reciprocal rank.
//!
//! `chunks.json` and the vectors file it names are the source of truth. A
//! commit writes the vectors under a new name first, then `chunks.json`
//! (atomically) naming it, then removes the old vectors: a kill at any point
//! leaves a `chunks.json` whose vectors are on disk (a kill between two
//! in-place writes left vectors for chunks that did not exist, and the index
//! refused to open). The tantivy index is derived from them and rebuilt when
//! it does not match.

pub mod chunk;
pub mod focus;

use crate::memory::embed::Embedder;
use crate::memory::graph::resolve::normalise;
use crate::memory::graph::sources::SessionDoc;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use tantivy::collector::TopDocs;
use tantivy::query::{BooleanQuery, Occur, Query, QueryParser, TermQuery};
use tantivy::schema::{Field, IndexRecordOption, Schema, Value, INDEXED, STORED, STRING, TEXT};
use tantivy::{doc, Index, IndexReader, TantivyDocument, Term};

pub const CHUNK_CHARS: usize = 500;
pub const OVERLAP_CHARS: usize = 50;
/// Reciprocal rank fusion constant (Cormack et al.).
const RRF_K: f64 = 60.0;

#[derive(Debug, thiserror::Error)]
pub enum RagError {
    #[error("RAG index {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("RAG index {path} is corrupt ({what}); delete the folder and run `tutor memory ingest` again")]
    Corrupt { path: PathBuf, what: String },
    #[error("RAG search index: {0}")]
    Tantivy(#[from] tantivy::TantivyError),
    #[error(transparent)]
    Embed(#[from] crate::memory::embed::EmbedError),
    #[error(
        "the RAG index was built with embedder {built} ({dim} dimensions) but {given} was given"
    )]
    Embedder {
        built: String,
        dim: usize,
        given: String,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chunk {
    pub id: u64,
    pub user: String,
    pub session: String,
    pub digest: String,
    pub text: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, Default)]
struct Meta {
    embedder: String,
    dim: usize,
    next_id: u64,
    chunks: Vec<Chunk>,
    /// The vectors' file in the index folder; absent in an index written
    /// before vectors were versioned (then `vectors.f32`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    vectors_file: Option<String>,
}

/// The vectors file of an index written before they were versioned.
const LEGACY_VECTORS: &str = "vectors.f32";

impl Meta {
    fn vectors_file(&self) -> &str {
        self.vectors_file.as_deref().unwrap_or(LEGACY_VECTORS)
    }
}

/// What a read-only look at an index folder found.
pub struct Inspected {
    pub chunks: usize,
    /// The vectors file `chunks.json` names (others are leftovers of a
    /// commit that was killed).
    pub vectors_file: String,
    /// Whether the text index (derived from the chunks) is there.
    pub text_index: bool,
}

/// What a read-only look at an index folder finds: its chunks, or why it
/// cannot be read. Nothing is created, rebuilt or locked.
pub fn inspect(dir: &Path) -> Result<Inspected, RagError> {
    let meta = read_meta(dir)?.ok_or_else(|| RagError::Corrupt {
        path: dir.into(),
        what: "no chunks.json".into(),
    })?;
    Ok(Inspected {
        chunks: meta.0.chunks.len(),
        vectors_file: meta.0.vectors_file().to_string(),
        text_index: dir.join("tantivy").join("meta.json").is_file(),
    })
}

/// `chunks.json` and its vectors, checked against each other; `None` when
/// there is no `chunks.json`.
fn read_meta(dir: &Path) -> Result<Option<(Meta, Vec<f32>)>, RagError> {
    let meta_path = dir.join("chunks.json");
    let corrupt = |what: String| RagError::Corrupt {
        path: dir.into(),
        what,
    };
    let bytes = match std::fs::read(&meta_path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => {
            return Err(RagError::Io {
                path: meta_path,
                source,
            })
        }
    };
    let meta: Meta =
        serde_json::from_slice(&bytes).map_err(|e| corrupt(format!("chunks.json: {e}")))?;
    let name = meta.vectors_file();
    if name.contains('/') || name.contains("..") {
        return Err(corrupt(format!("chunks.json names vectors file {name:?}")));
    }
    let vec_path = dir.join(name);
    let raw = std::fs::read(&vec_path).map_err(|source| RagError::Io {
        path: vec_path.clone(),
        source,
    })?;
    if raw.len() != meta.chunks.len() * meta.dim * 4 {
        return Err(corrupt(format!(
            "{name} has {} bytes for {} chunks",
            raw.len(),
            meta.chunks.len()
        )));
    }
    let v = raw
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    Ok(Some((meta, v)))
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Hit {
    pub chunk: Chunk,
    pub score: f64,
    pub bm25_rank: Option<usize>,
    pub dense_rank: Option<usize>,
}

struct Fields {
    id: Field,
    user: Field,
    text: Field,
}

pub struct RagIndex {
    dir: Option<PathBuf>,
    meta: Meta,
    vectors: Vec<f32>,
    index: Index,
    reader: IndexReader,
    fields: Fields,
}

fn schema() -> (Schema, Fields) {
    let mut b = Schema::builder();
    let id = b.add_u64_field("id", INDEXED | STORED);
    let user = b.add_text_field("user", STRING);
    let text = b.add_text_field("text", TEXT);
    (b.build(), Fields { id, user, text })
}

/// A session is one person's: a lab's folders are often `s1`, `s2`, … for
/// everyone, so the folder name alone would make four people's sessions one
/// and each ingest would replace the last one's chunks.
fn same_session(c: &Chunk, doc: &SessionDoc) -> bool {
    use crate::memory::graph::resolve::normalise;
    c.session == doc.session && normalise(&c.user) == normalise(&doc.user)
}

impl RagIndex {
    pub fn in_memory(embedder: &dyn Embedder) -> Result<Self, RagError> {
        let (s, fields) = schema();
        let index = Index::create_in_ram(s);
        let reader = index.reader()?;
        Ok(RagIndex {
            dir: None,
            meta: Meta {
                embedder: embedder.name(),
                dim: embedder.dim(),
                ..Default::default()
            },
            vectors: Vec::new(),
            index,
            reader,
            fields,
        })
    }

    /// Open the index in `dir`, creating it if absent. With an embedder, the
    /// index must have been built by the same one; without, it can be read and
    /// pruned but not extended or searched.
    pub fn open(dir: &Path, embedder: Option<&dyn Embedder>) -> Result<Self, RagError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| RagError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let (meta, vectors) = match read_meta(dir)? {
            Some(mv) => mv,
            None => (
                Meta {
                    embedder: embedder.map(|e| e.name()).unwrap_or_default(),
                    dim: embedder.map(|e| e.dim()).unwrap_or(0),
                    ..Default::default()
                },
                Vec::new(),
            ),
        };
        if let Some(e) = embedder {
            if meta.embedder != e.name() || meta.dim != e.dim() {
                return Err(RagError::Embedder {
                    built: meta.embedder,
                    dim: meta.dim,
                    given: e.name(),
                });
            }
        }
        let tdir = dir.join("tantivy");
        std::fs::create_dir_all(&tdir).map_err(io(&tdir))?;
        let (s, fields) = schema();
        let index = match Index::open_in_dir(&tdir) {
            Ok(i) => i,
            Err(_) => {
                let _ = std::fs::remove_dir_all(&tdir);
                std::fs::create_dir_all(&tdir).map_err(io(&tdir))?;
                Index::create_in_dir(&tdir, s)?
            }
        };
        let reader = index.reader()?;
        let mut me = RagIndex {
            dir: Some(dir.into()),
            meta,
            vectors,
            index,
            reader,
            fields,
        };
        if me.reader.searcher().num_docs() as usize != me.meta.chunks.len() {
            me.rebuild_text_index()?;
        }
        Ok(me)
    }

    pub fn chunks(&self) -> &[Chunk] {
        &self.meta.chunks
    }

    fn rebuild_text_index(&mut self) -> Result<(), RagError> {
        let mut w: tantivy::IndexWriter = self.index.writer(15_000_000)?;
        w.delete_all_documents()?;
        for c in &self.meta.chunks {
            w.add_document(self.document(c))?;
        }
        w.commit()?;
        self.reader.reload()?;
        Ok(())
    }

    fn document(&self, c: &Chunk) -> TantivyDocument {
        doc!(
            self.fields.id => c.id,
            self.fields.user => normalise(&c.user),
            self.fields.text => format!("{}\n{}", c.user, c.text),
        )
    }

    /// Whether this exact session is already indexed.
    pub fn has(&self, doc: &SessionDoc) -> bool {
        self.meta
            .chunks
            .iter()
            .any(|c| same_session(c, doc) && c.digest == doc.digest)
    }

    /// Add a session's summary (replacing an earlier version of the session).
    pub fn add(
        &mut self,
        doc: &SessionDoc,
        embedder: &mut dyn Embedder,
    ) -> Result<usize, RagError> {
        if self.has(doc) {
            return Ok(0);
        }
        if self.meta.embedder != embedder.name() || self.meta.dim != embedder.dim() {
            return Err(RagError::Embedder {
                built: self.meta.embedder.clone(),
                dim: self.meta.dim,
                given: embedder.name(),
            });
        }
        let texts = chunk::split(&doc.summary, CHUNK_CHARS, OVERLAP_CHARS);
        let inputs: Vec<String> = texts.iter().map(|t| format!("{}: {t}", doc.user)).collect();
        let vecs = embedder.embed(&inputs)?;
        let mut meta = self.meta.clone();
        let mut vectors = self.vectors.clone();
        // An older version of the same session goes.
        let keep: Vec<bool> = meta.chunks.iter().map(|c| !same_session(c, doc)).collect();
        let (dim, mut i) = (meta.dim, 0);
        vectors.retain(|_| {
            let k = keep[i / dim];
            i += 1;
            k
        });
        meta.chunks.retain(|c| !same_session(c, doc));
        for (t, v) in texts.into_iter().zip(vecs) {
            meta.chunks.push(Chunk {
                id: meta.next_id,
                user: doc.user.clone(),
                session: doc.session.clone(),
                digest: doc.digest.clone(),
                text: t,
            });
            meta.next_id += 1;
            vectors.extend(v);
        }
        let n = meta.chunks.len() - keep.iter().filter(|k| **k).count();
        self.commit(meta, vectors)?;
        Ok(n)
    }

    /// Remove every chunk of `user`. Returns how many went.
    pub fn remove_user(&mut self, user: &str) -> Result<usize, RagError> {
        let key = normalise(user);
        self.remove_where(|c| normalise(&c.user) == key)
    }

    /// Remove the chunks of one session of `user`. Returns how many went.
    pub fn remove_session(&mut self, user: &str, session: &str) -> Result<usize, RagError> {
        let key = normalise(user);
        self.remove_where(|c| normalise(&c.user) == key && c.session == session)
    }

    fn remove_where(&mut self, gone: impl Fn(&Chunk) -> bool) -> Result<usize, RagError> {
        let keep: Vec<bool> = self.meta.chunks.iter().map(|c| !gone(c)).collect();
        let n_gone = keep.iter().filter(|k| !**k).count();
        if n_gone == 0 {
            return Ok(0);
        }
        let mut meta = self.meta.clone();
        let dim = meta.dim;
        let mut i = 0;
        let mut vectors = self.vectors.clone();
        vectors.retain(|_| {
            let k = keep[i / dim];
            i += 1;
            k
        });
        meta.chunks.retain(|c| !gone(c));
        self.commit(meta, vectors)?;
        Ok(n_gone)
    }

    fn commit(&mut self, mut meta: Meta, vectors: Vec<f32>) -> Result<(), RagError> {
        if let Some(dir) = &self.dir {
            let bytes: Vec<u8> = vectors.iter().flat_map(|f| f.to_le_bytes()).collect();
            let werr = |e: crate::util::WriteError| RagError::Io {
                path: e.path,
                source: e.cause,
            };
            let old = self.meta.vectors_file().to_string();
            let name = format!("vectors-{}.f32", meta.next_id);
            let name = if name == old {
                format!("vectors-{}b.f32", meta.next_id)
            } else {
                name
            };
            crate::util::write_atomic(&dir.join(&name), &bytes).map_err(werr)?;
            meta.vectors_file = Some(name.clone());
            let json = serde_json::to_vec(&meta).expect("serialises");
            if let Err(e) = crate::util::write_atomic(&dir.join("chunks.json"), &json) {
                let _ = std::fs::remove_file(dir.join(&name));
                return Err(werr(e));
            }
            // Only now is the old file no one's.
            if old != name {
                let _ = std::fs::remove_file(dir.join(&old));
            }
        }
        self.meta = meta;
        self.vectors = vectors;
        self.rebuild_text_index()
    }

    /// Build from many chunks at once (benchmarks): no per-session commits.
    pub fn bulk_load(&mut self, chunks: Vec<Chunk>, vectors: Vec<f32>) -> Result<(), RagError> {
        let mut meta = self.meta.clone();
        meta.next_id = chunks.iter().map(|c| c.id + 1).max().unwrap_or(0);
        meta.chunks = chunks;
        self.commit(meta, vectors)
    }

    /// The `k` best chunks for `query`, optionally only `user`'s.
    pub fn search(
        &self,
        query: &str,
        query_vec: &[f32],
        user: Option<&str>,
        k: usize,
    ) -> Result<Vec<Hit>, RagError> {
        let pool = (k * 4).max(20);
        let searcher = self.reader.searcher();
        let parser = QueryParser::for_index(&self.index, vec![self.fields.text]);
        let (text_q, _) = parser.parse_query_lenient(query);
        let q: Box<dyn Query> = match user {
            Some(u) => Box::new(BooleanQuery::new(vec![
                (Occur::Should, text_q),
                (
                    Occur::Must,
                    Box::new(TermQuery::new(
                        Term::from_field_text(self.fields.user, &normalise(u)),
                        IndexRecordOption::Basic,
                    )),
                ),
            ])),
            None => text_q,
        };
        let mut bm25: Vec<u64> = Vec::new();
        for (_, addr) in searcher.search(&q, &TopDocs::with_limit(pool).order_by_score())? {
            let d: TantivyDocument = searcher.doc(addr)?;
            if let Some(id) = d.get_first(self.fields.id).and_then(|v| v.as_u64()) {
                bm25.push(id);
            }
        }
        let ukey = user.map(normalise);
        let dim = self.meta.dim;
        let mut dense: Vec<(f32, usize)> = self
            .meta
            .chunks
            .iter()
            .enumerate()
            .filter(|(_, c)| ukey.as_ref().is_none_or(|u| normalise(&c.user) == *u))
            .map(|(i, _)| {
                let v = &self.vectors[i * dim..(i + 1) * dim];
                (v.iter().zip(query_vec).map(|(a, b)| a * b).sum::<f32>(), i)
            })
            .collect();
        let top = pool.min(dense.len());
        if top > 0 {
            dense.select_nth_unstable_by(top - 1, |a, b| b.0.total_cmp(&a.0));
            dense.truncate(top);
            dense.sort_by(|a, b| b.0.total_cmp(&a.0));
        }
        let pos: std::collections::HashMap<u64, usize> = self
            .meta
            .chunks
            .iter()
            .enumerate()
            .map(|(i, c)| (c.id, i))
            .collect();
        let mut fused: std::collections::HashMap<usize, Hit> = std::collections::HashMap::new();
        for (rank, id) in bm25.iter().enumerate() {
            if let Some(&i) = pos.get(id) {
                let h = fused.entry(i).or_insert_with(|| Hit {
                    chunk: self.meta.chunks[i].clone(),
                    score: 0.0,
                    bm25_rank: None,
                    dense_rank: None,
                });
                h.score += 1.0 / (RRF_K + rank as f64 + 1.0);
                h.bm25_rank = Some(rank + 1);
            }
        }
        for (rank, (_, i)) in dense.iter().enumerate() {
            let h = fused.entry(*i).or_insert_with(|| Hit {
                chunk: self.meta.chunks[*i].clone(),
                score: 0.0,
                bm25_rank: None,
                dense_rank: None,
            });
            h.score += 1.0 / (RRF_K + rank as f64 + 1.0);
            h.dense_rank = Some(rank + 1);
        }
        let mut hits: Vec<Hit> = fused.into_values().collect();
        hits.sort_by(|a, b| {
            b.score
                .total_cmp(&a.score)
                .then(a.chunk.id.cmp(&b.chunk.id))
        });
        hits.truncate(k);
        Ok(hits)
    }
}
