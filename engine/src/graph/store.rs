//! The graph's datastore: indradb's in-memory datastore, persisted to one file
//! under `$TUTOR_HOME/graph/` that is written through a temporary file in the
//! same folder and a rename (indradb's own msgpack sync renames from the
//! system temporary folder, which fails across file systems), with a checksum
//! so that a corrupt store is detected when it is opened.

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
            db: MemoryDatastore::new_db(),
            graph: Graph::default(),
        }
    }

    /// Open the store at `path`, or an empty one if the file does not exist.
    pub fn open(path: &Path) -> Result<Self, StoreError> {
        let mut s = GraphStore {
            path: Some(path.to_path_buf()),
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

    /// Discard what is in memory and read the file again.
    fn reload(&mut self) -> Result<(), StoreError> {
        self.db = MemoryDatastore::new_db();
        if let Some(path) = self.path.clone() {
            match std::fs::read(&path) {
                Ok(bytes) => self.load_bytes(&path, &bytes)?,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(source) => return Err(StoreError::Io { path, source }),
            }
        }
        self.rebuild()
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
        let header = std::str::from_utf8(&bytes[..nl]).map_err(|_| corrupt("header is not text"))?;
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
        for n in v["vertices"].as_array().ok_or_else(|| corrupt("no vertices"))? {
            let id = id_of(&n["id"])?;
            let t = ident(n["t"].as_str().ok_or_else(|| corrupt("vertex without type"))?)?;
            items.push(BulkInsertItem::Vertex(Vertex::with_id(id, t)));
            for (k, val) in n["props"].as_object().into_iter().flatten() {
                items.push(BulkInsertItem::VertexProperty(id, ident(k)?, Json::new(val.clone())));
            }
        }
        for e in v["edges"].as_array().ok_or_else(|| corrupt("no edges"))? {
            let edge = Edge::new(
                id_of(&e["out"])?,
                ident(e["t"].as_str().ok_or_else(|| corrupt("edge without type"))?)?,
                id_of(&e["in"])?,
            );
            for (k, val) in e["props"].as_object().into_iter().flatten() {
                items.push(BulkInsertItem::EdgeProperty(edge.clone(), ident(k)?, Json::new(val.clone())));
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
        let q = AllVertexQuery.properties().map_err(|e| StoreError::Indradb(e.to_string()))?;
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
        nodes.sort_by(|a, b| a.id.cmp(&b.id));
        let mut edges = Vec::new();
        let mut seen_edges = std::collections::HashSet::new();
        let q = AllEdgeQuery.properties().map_err(|e| StoreError::Indradb(e.to_string()))?;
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

    /// Apply `cs` as one unit: if any write fails, or the file cannot be
    /// written, the store is reloaded from disk and nothing of `cs` remains.
    pub fn apply(&mut self, cs: &ChangeSet) -> Result<(), StoreError> {
        if cs.is_empty() {
            return Ok(());
        }
        let result = self.write(cs).and_then(|_| self.save());
        match result {
            Ok(()) => self.rebuild(),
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
                    .set_properties(SpecificVertexQuery::single(id), ident(k)?, &Json::new(v.clone()))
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
                    .set_properties(SpecificEdgeQuery::single(edge.clone()), ident(k)?, &Json::new(v.clone()))
                    .map_err(db_err)?;
            }
        }
        for (from, t, to) in &cs.delete_edges {
            let edge = Edge::new(to_uuid(*from), ident(t)?, to_uuid(*to));
            self.db.delete(SpecificEdgeQuery::single(edge)).map_err(db_err)?;
        }
        if !cs.delete_nodes.is_empty() {
            let ids = cs.delete_nodes.iter().map(|i| to_uuid(*i)).collect();
            self.db.delete(SpecificVertexQuery::new(ids)).map_err(db_err)?;
        }
        Ok(())
    }

    fn save(&self) -> Result<(), StoreError> {
        let Some(path) = &self.path else {
            return Ok(());
        };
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
        crate::dataset::write_atomic(path, &bytes).map_err(|e| StoreError::Io {
            path: e.path,
            source: e.source,
        })
    }
}

pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// A stable node id from its label and key, so the same concept from any
/// session is the same vertex.
pub fn node_id(label: &str, key: &str) -> [u8; 16] {
    let d = Sha256::digest(format!("{label}\u{0}{key}").as_bytes());
    let mut id = [0u8; 16];
    id.copy_from_slice(&d[..16]);
    id
}
