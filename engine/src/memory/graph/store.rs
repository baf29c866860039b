//! The graph's datastore: indradb's in-memory datastore, persisted under
//! `$TUTOR_HOME/graph/` as a snapshot (`graph.kg`, written through a temporary
//! file in the same folder and a rename: indradb's own msgpack sync renames
//! from the system temporary folder, which fails across file systems) and a
//! journal of change sets appended after it (`graph.journal`), so that one
//! session costs one short fsynced append rather than a rewrite of the whole
//! graph. Every snapshot and journal record carries a SHA-256: a corrupt store
//! is detected when it is opened, and a record torn by a crash is a change set
//! that never happened. The journal is folded into the snapshot once it
//! outgrows it.

use super::model::{Graph, Node, Props, StoredEdge};
use indradb::{
    AllEdgeQuery, AllVertexQuery, BulkInsertItem, Database, Edge, Identifier, Json,
    MemoryDatastore, QueryExt, QueryOutputValue, SpecificEdgeQuery, SpecificVertexQuery, Vertex,
};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

const MAGIC: &str = "tutor-graph v1";

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("graph store {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("graph store {path} is corrupt ({what}); move it aside and rebuild it with `tutor memory ingest <memories folder>`")]
    Corrupt { path: PathBuf, what: String },
    #[error("graph datastore (indradb): {0}")]
    Indradb(String),
    #[error("graph server {location} cannot be reached ({what}); start it (README: \"A lab's shared memory\") or run with --graph embedded; a session's memory stays on disk and `tutor memory ingest` adds it later")]
    Unreachable { location: String, what: String },
    #[error("graph server {location}: {what}")]
    Server { location: String, what: String },
    #[error("graph name {0:?} is not a valid identifier (letters, digits, _ and - only)")]
    BadIdentifier(String),
}

fn ident(s: &str) -> Result<Identifier, StoreError> {
    Identifier::new(s).map_err(|_| StoreError::BadIdentifier(s.to_string()))
}

fn db_err(e: indradb::Error) -> StoreError {
    StoreError::Indradb(e.to_string())
}

/// Node and edge writes of one ingest or one forget, applied as one unit.
#[derive(Debug, Clone, Default)]
pub struct ChangeSet {
    /// Created if missing; the given properties overwrite the stored ones.
    pub nodes: Vec<Node>,
    pub edges: Vec<StoredEdge>,
    pub delete_nodes: Vec<[u8; 16]>,
    pub delete_edges: Vec<([u8; 16], String, [u8; 16])>,
}

impl ChangeSet {
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
            && self.edges.is_empty()
            && self.delete_nodes.is_empty()
            && self.delete_edges.is_empty()
    }
}

pub struct GraphStore {
    path: Option<PathBuf>,
    /// Bytes of valid journal records after the snapshot.
    journal_len: u64,
    /// Bytes after them that a crash tore: ignored when read, kept aside in
    /// a file of their own before the next write (a reader never changes the
    /// store, and nothing is dropped without a copy).
    torn: u64,
    snapshot_len: u64,
    db: Database<MemoryDatastore>,
    graph: Graph,
}

fn to_uuid(id: [u8; 16]) -> uuid::Uuid {
    uuid::Uuid::from_bytes(id)
}

impl GraphStore {
    /// A store that lives only in memory (tests, benchmarks).
    pub fn in_memory() -> Self {
        GraphStore {
            path: None,
            journal_len: 0,
            torn: 0,
            snapshot_len: 0,
            db: MemoryDatastore::new_db(),
            graph: Graph::default(),
        }
    }

    /// Open the store at `path`, or an empty one if the file does not exist.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let mut s = GraphStore {
            path: Some(path.to_path_buf()),
            journal_len: 0,
            torn: 0,
            snapshot_len: 0,
            db: MemoryDatastore::new_db(),
            graph: Graph::default(),
        };
        s.reload()?;
        Ok(s)
    }

    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref()
    }

    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// Persist from now on to `path` (a store built in memory, e.g. by a
    /// benchmark): writes the snapshot there.
    pub fn save_to(&mut self, path: &Path) -> Result<(), StoreError> {
        self.path = Some(path.to_path_buf());
        self.snapshot()
    }

    fn journal_path(&self) -> Option<PathBuf> {
        self.path.as_ref().map(|p| p.with_extension("journal"))
    }

    /// Discard what is in memory and read the files again.
    fn reload(&mut self) -> Result<(), StoreError> {
        self.db = MemoryDatastore::new_db();
        self.journal_len = 0;
        self.torn = 0;
        self.snapshot_len = 0;
        if let Some(path) = self.path.clone() {
            match std::fs::read(&path) {
                Ok(bytes) => {
                    self.snapshot_len = bytes.len() as u64;
                    self.load_bytes(&path, &bytes)?
                }
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(source) => return Err(StoreError::Io { path, source }),
            }
            self.replay()?;
        }
        self.rebuild()
    }

    fn replay(&mut self) -> Result<(), StoreError> {
        let Some(jp) = self.journal_path() else {
            return Ok(());
        };
        let bytes = match std::fs::read(&jp) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(source) => return Err(StoreError::Io { path: jp, source }),
        };
        let corrupt = |what: String| StoreError::Corrupt {
            path: jp.clone(),
            what,
        };
        let mut pos = 0usize;
        let mut n = 0;
        while pos < bytes.len() {
            n += 1;
            let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') else {
                break; // a record torn by a crash: it never happened
            };
            let line = &bytes[pos..pos + nl];
            let last = pos + nl + 1 >= bytes.len();
            let ok = line.len() > 65
                && line[64] == b' '
                && hex(&Sha256::digest(&line[65..])).as_bytes() == &line[..64];
            if !ok {
                if last {
                    break;
                }
                return Err(corrupt(format!("record {n} has a bad checksum")));
            }
            let v: Value = serde_json::from_slice(&line[65..])
                .map_err(|e| corrupt(format!("record {n}: {e}")))?;
            let cs = changes_from_json(&v)
                .ok_or_else(|| corrupt(format!("record {n} is not a change set")))?;
            self.write(&cs)?;
            pos += nl + 1;
        }
        self.journal_len = pos as u64;
        self.torn = bytes.len() as u64 - pos as u64;
        if self.torn > 0 {
            tracing::warn!(
                journal = %jp.display(),
                bytes = self.torn,
                "the graph journal ends in a record torn by a crash: ignored; the next write keeps a copy of it beside the journal and drops it"
            );
        }
        Ok(())
    }

    /// Bytes of a torn journal tail found when the store was opened.
    pub fn torn_bytes(&self) -> u64 {
        self.torn
    }

    /// `tutor memory check --repair`: set a torn tail aside now rather than
    /// before the next write.
    pub fn set_torn_aside_now(&mut self) -> Result<(), StoreError> {
        match self.journal_path() {
            Some(jp) => self.set_torn_aside(&jp),
            None => Ok(()),
        }
    }

    /// Before a write: copy a torn tail to `graph.journal.torn-<unix s>` and
    /// cut it off, so the next record starts on a clean line.
    fn set_torn_aside(&mut self, jp: &Path) -> Result<(), StoreError> {
        if self.torn == 0 {
            return Ok(());
        }
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| StoreError::Io { path, source }
        };
        let bytes = std::fs::read(jp).map_err(io(jp))?;
        let tail = bytes.get(self.journal_len as usize..).unwrap_or_default();
        let secs = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        let aside = jp.with_extension(format!("journal.torn-{secs}"));
        crate::util::write_atomic(&aside, tail).map_err(|e| StoreError::Io {
            path: e.path,
            source: e.cause,
        })?;
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(jp)
            .map_err(io(jp))?;
        f.set_len(self.journal_len).map_err(io(jp))?;
        tracing::warn!(kept = %aside.display(), "the torn journal tail was set aside");
        self.torn = 0;
        Ok(())
    }

    fn load_bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<(), StoreError> {
        let corrupt = |what: &str| StoreError::Corrupt {
            path: path.into(),
            what: what.into(),
        };
        let nl = bytes
            .iter()
            .position(|&b| b == b'\n')
            .ok_or_else(|| corrupt("no header line"))?;
        let header =
            std::str::from_utf8(&bytes[..nl]).map_err(|_| corrupt("header is not text"))?;
        let body = &bytes[nl + 1..];
        let want = header
            .strip_prefix(MAGIC)
            .and_then(|r| r.trim().strip_prefix("sha256="))
            .ok_or_else(|| corrupt("not a tutor graph file"))?;
        if hex(&Sha256::digest(body)) != want {
            return Err(corrupt("checksum mismatch"));
        }
        let v: Value = serde_json::from_slice(body).map_err(|e| corrupt(&e.to_string()))?;
        let mut items = Vec::new();
        let id_of = |v: &Value| -> Result<uuid::Uuid, StoreError> {
            v.as_str()
                .and_then(|s| uuid::Uuid::parse_str(s).ok())
                .ok_or_else(|| corrupt("bad id"))
        };
        for n in v["vertices"]
            .as_array()
            .ok_or_else(|| corrupt("no vertices"))?
        {
            let id = id_of(&n["id"])?;
            let t = ident(
                n["t"]
                    .as_str()
                    .ok_or_else(|| corrupt("vertex without type"))?,
            )?;
            items.push(BulkInsertItem::Vertex(Vertex::with_id(id, t)));
            for (k, val) in n["props"].as_object().into_iter().flatten() {
                items.push(BulkInsertItem::VertexProperty(
                    id,
                    ident(k)?,
                    Json::new(val.clone()),
                ));
            }
        }
        for e in v["edges"].as_array().ok_or_else(|| corrupt("no edges"))? {
            let edge = Edge::new(
                id_of(&e["out"])?,
                ident(
                    e["t"]
                        .as_str()
                        .ok_or_else(|| corrupt("edge without type"))?,
                )?,
                id_of(&e["in"])?,
            );
            for (k, val) in e["props"].as_object().into_iter().flatten() {
                items.push(BulkInsertItem::EdgeProperty(
                    edge.clone(),
                    ident(k)?,
                    Json::new(val.clone()),
                ));
            }
            items.push(BulkInsertItem::Edge(edge));
        }
        // Edges before their properties: bulk insert applies in order.
        items.sort_by_key(|i| match i {
            BulkInsertItem::Vertex(_) => 0,
            BulkInsertItem::VertexProperty(..) => 1,
            BulkInsertItem::Edge(_) => 2,
            BulkInsertItem::EdgeProperty(..) => 3,
        });
        self.db.bulk_insert(items).map_err(db_err)
    }

    /// Rebuild the query view from indradb.
    fn rebuild(&mut self) -> Result<(), StoreError> {
        let (nodes, edges) = self.dump()?;
        self.graph = Graph::build(nodes, edges);
        Ok(())
    }

    fn dump(&self) -> Result<(Vec<Node>, Vec<StoredEdge>), StoreError> {
        let mut nodes = Vec::new();
        let q = AllVertexQuery
            .properties()
            .map_err(|e| StoreError::Indradb(e.to_string()))?;
        let mut seen = std::collections::HashSet::new();
        for out in self.db.get(q).map_err(db_err)? {
            if let QueryOutputValue::VertexProperties(vps) = out {
                for vp in vps {
                    seen.insert(vp.vertex.id);
                    let props: Props = vp
                        .props
                        .into_iter()
                        .filter(|p| !p.value.0.is_null())
                        .map(|p| (p.name.to_string(), (*p.value.0).clone()))
                        .collect();
                    nodes.push(Node {
                        id: *vp.vertex.id.as_bytes(),
                        label: vp.vertex.t.to_string(),
                        props,
                    });
                }
            }
        }
        // Vertices without properties do not come back from a property query.
        for out in self.db.get(AllVertexQuery).map_err(db_err)? {
            if let QueryOutputValue::Vertices(vs) = out {
                for v in vs.into_iter().filter(|v| !seen.contains(&v.id)) {
                    nodes.push(Node {
                        id: *v.id.as_bytes(),
                        label: v.t.to_string(),
                        props: Props::new(),
                    });
                }
            }
        }
        nodes.sort_by_key(|n| n.id);
        let mut edges = Vec::new();
        let mut seen_edges = std::collections::HashSet::new();
        let q = AllEdgeQuery
            .properties()
            .map_err(|e| StoreError::Indradb(e.to_string()))?;
        for out in self.db.get(q).map_err(db_err)? {
            if let QueryOutputValue::EdgeProperties(eps) = out {
                for ep in eps {
                    seen_edges.insert(ep.edge.clone());
                    edges.push(StoredEdge {
                        from: *ep.edge.outbound_id.as_bytes(),
                        to: *ep.edge.inbound_id.as_bytes(),
                        rel_type: ep.edge.t.to_string(),
                        props: ep
                            .props
                            .into_iter()
                            .filter(|p| !p.value.0.is_null())
                            .map(|p| (p.name.to_string(), (*p.value.0).clone()))
                            .collect(),
                    });
                }
            }
        }
        for out in self.db.get(AllEdgeQuery).map_err(db_err)? {
            if let QueryOutputValue::Edges(es) = out {
                for e in es.into_iter().filter(|e| !seen_edges.contains(e)) {
                    edges.push(StoredEdge {
                        from: *e.outbound_id.as_bytes(),
                        to: *e.inbound_id.as_bytes(),
                        rel_type: e.t.to_string(),
                        props: Props::new(),
                    });
                }
            }
        }
        edges.sort_by(|a, b| (a.from, &a.rel_type, a.to).cmp(&(b.from, &b.rel_type, b.to)));
        Ok((nodes, edges))
    }

    /// Everything in the store as one change set that writes it (one edge
    /// per relation, attempts as their list): to copy a store elsewhere.
    pub fn as_change_set(&self) -> Result<ChangeSet, StoreError> {
        let (nodes, edges) = self.dump()?;
        Ok(ChangeSet {
            nodes,
            edges,
            ..Default::default()
        })
    }

    /// Apply `cs` as one unit: if any write fails, or the file cannot be
    /// written, the store is reloaded from disk and nothing of `cs` remains.
    pub fn apply(&mut self, cs: &ChangeSet) -> Result<(), StoreError> {
        if cs.is_empty() {
            return Ok(());
        }
        let result = self.write(cs).and_then(|_| self.persist(cs));
        match result {
            Ok(()) => {
                let in_place = cs.delete_nodes.is_empty()
                    && cs.delete_edges.is_empty()
                    && self.graph.apply(&cs.nodes, &cs.edges);
                if in_place {
                    Ok(())
                } else {
                    tracing::debug!(
                        "graph view rebuilt after a change set it could not apply in place"
                    );
                    self.rebuild()
                }
            }
            Err(e) => {
                if self.path.is_some() {
                    self.reload()?;
                }
                Err(e)
            }
        }
    }

    fn write(&self, cs: &ChangeSet) -> Result<(), StoreError> {
        for n in &cs.nodes {
            let id = to_uuid(n.id);
            self.db
                .create_vertex(&Vertex::with_id(id, ident(&n.label)?))
                .map_err(db_err)?;
            for (k, v) in &n.props {
                self.db
                    .set_properties(
                        SpecificVertexQuery::single(id),
                        ident(k)?,
                        &Json::new(v.clone()),
                    )
                    .map_err(db_err)?;
            }
        }
        for e in &cs.edges {
            let edge = Edge::new(to_uuid(e.from), ident(&e.rel_type)?, to_uuid(e.to));
            if !self.db.create_edge(&edge).map_err(db_err)? {
                let exists = !matches!(
                    self.db.get(SpecificEdgeQuery::single(edge.clone())).map_err(db_err)?.first(),
                    Some(QueryOutputValue::Edges(v)) if v.is_empty()
                );
                if !exists {
                    return Err(StoreError::Indradb(format!(
                        "edge {} between missing nodes",
                        e.rel_type
                    )));
                }
            }
            for (k, v) in &e.props {
                self.db
                    .set_properties(
                        SpecificEdgeQuery::single(edge.clone()),
                        ident(k)?,
                        &Json::new(v.clone()),
                    )
                    .map_err(db_err)?;
            }
        }
        for (from, t, to) in &cs.delete_edges {
            let edge = Edge::new(to_uuid(*from), ident(t)?, to_uuid(*to));
            self.db
                .delete(SpecificEdgeQuery::single(edge))
                .map_err(db_err)?;
        }
        if !cs.delete_nodes.is_empty() {
            let ids = cs.delete_nodes.iter().map(|i| to_uuid(*i)).collect();
            self.db
                .delete(SpecificVertexQuery::new(ids))
                .map_err(db_err)?;
        }
        Ok(())
    }

    /// Append `cs` to the journal, or write a snapshot when there is none
    /// yet or the journal has outgrown it.
    fn persist(&mut self, cs: &ChangeSet) -> Result<(), StoreError> {
        let (Some(path), Some(jp)) = (self.path.clone(), self.journal_path()) else {
            return Ok(());
        };
        self.set_torn_aside(&jp)?;
        if !path.exists() || self.journal_len > self.snapshot_len.max(1 << 20) {
            return self.snapshot();
        }
        use std::io::Write;
        let body = serde_json::to_vec(&changes_to_json(cs)).expect("JSON values serialise");
        let mut rec = hex(&Sha256::digest(&body)).into_bytes();
        rec.push(b' ');
        rec.extend_from_slice(&body);
        rec.push(b'\n');
        let io = |source| StoreError::Io {
            path: jp.clone(),
            source,
        };
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jp)
            .map_err(io)?;
        f.write_all(&rec).map_err(io)?;
        f.sync_data().map_err(io)?;
        self.journal_len += rec.len() as u64;
        Ok(())
    }

    /// Write the whole graph as the snapshot and empty the journal. A crash
    /// in between replays records the snapshot already holds, which changes
    /// nothing: every record sets values, none adds to them.
    fn snapshot(&mut self) -> Result<(), StoreError> {
        let Some(path) = self.path.clone() else {
            return Ok(());
        };
        self.save(&path)?;
        self.snapshot_len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        if let Some(jp) = self.journal_path() {
            match std::fs::remove_file(&jp) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(source) => return Err(StoreError::Io { path: jp, source }),
            }
        }
        self.journal_len = 0;
        Ok(())
    }

    fn save(&self, path: &Path) -> Result<(), StoreError> {
        let (nodes, edges) = self.dump()?;
        let body = json!({
            "vertices": nodes.iter().map(|n| json!({"id": to_uuid(n.id).to_string(), "t": n.label, "props": n.props})).collect::<Vec<_>>(),
            "edges": edges.iter().map(|e| json!({"out": to_uuid(e.from).to_string(), "t": e.rel_type, "in": to_uuid(e.to).to_string(), "props": e.props})).collect::<Vec<_>>(),
        });
        let body = serde_json::to_vec(&body).expect("JSON values serialise");
        let mut bytes = format!("{MAGIC} sha256={}\n", hex(&Sha256::digest(&body))).into_bytes();
        bytes.extend_from_slice(&body);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| StoreError::Io {
                path: dir.into(),
                source,
            })?;
        }
        crate::util::write_atomic(path, &bytes).map_err(|e| StoreError::Io {
            path: e.path,
            source: e.cause,
        })
    }
}

fn changes_to_json(cs: &ChangeSet) -> Value {
    json!({
        "nodes": cs.nodes.iter().map(|n| json!({"id": hex(&n.id), "t": n.label, "props": n.props})).collect::<Vec<_>>(),
        "edges": cs.edges.iter().map(|e| json!({"out": hex(&e.from), "t": e.rel_type, "in": hex(&e.to), "props": e.props})).collect::<Vec<_>>(),
        "delete_nodes": cs.delete_nodes.iter().map(|i| hex(i)).collect::<Vec<_>>(),
        "delete_edges": cs.delete_edges.iter().map(|(a, t, b)| json!([hex(a), t, hex(b)])).collect::<Vec<_>>(),
    })
}

fn id16(v: &Value) -> Option<[u8; 16]> {
    let s = v.as_str()?;
    if s.len() != 32 {
        return None;
    }
    let mut id = [0u8; 16];
    for (i, b) in id.iter_mut().enumerate() {
        *b = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).ok()?;
    }
    Some(id)
}

fn changes_from_json(v: &Value) -> Option<ChangeSet> {
    let mut cs = ChangeSet::default();
    for n in v["nodes"].as_array()? {
        cs.nodes.push(Node {
            id: id16(&n["id"])?,
            label: n["t"].as_str()?.to_string(),
            props: n["props"].as_object()?.clone(),
        });
    }
    for e in v["edges"].as_array()? {
        cs.edges.push(StoredEdge {
            from: id16(&e["out"])?,
            to: id16(&e["in"])?,
            rel_type: e["t"].as_str()?.to_string(),
            props: e["props"].as_object()?.clone(),
        });
    }
    for d in v["delete_nodes"].as_array()? {
        cs.delete_nodes.push(id16(d)?);
    }
    for d in v["delete_edges"].as_array()? {
        let d = d.as_array()?;
        cs.delete_edges.push((
            id16(d.first()?)?,
            d.get(1)?.as_str()?.to_string(),
            id16(d.get(2)?)?,
        ));
    }
    Some(cs)
}

pub use crate::util::hex;

/// A stable node id from its label and key, so the same concept from any
/// session is the same vertex.
pub fn node_id(label: &str, key: &str) -> [u8; 16] {
    let d = Sha256::digest(format!("{label}\u{0}{key}").as_bytes());
    let mut id = [0u8; 16];
    id.copy_from_slice(&d[..16]);
    id
}
