//! The graph on a FalkorDB server: one memory for every robot of a lab.
//!
//! The server holds the graph natively (labels, relationship types and
//! properties as the schema names them; one relationship per pose attempt;
//! a map property, which FalkorDB cannot store, as its JSON text), so a
//! lab's own tools can query it. It holds two graphs: `NAME`, everything
//! ever learnt, and `NAME:now`, without the facts a later session ended, so
//! that a question runs natively on the server and sees what the embedded
//! executor sees (ended facts only when the question asks for history).
//! Both are written from the same change set in one MULTI/EXEC, so no other
//! robot's command runs between the two; each statement is atomic on the
//! server, so another robot never reads half of one.
//!
//! Planning (ingest, forget) and identity recall read a mirror of the graph
//! loaded when the store is opened, as the embedded store reads its file;
//! a node's name and key are set only when the server creates the node, so
//! two robots that both see a sport for the first time write one node.

use super::backend::GraphBackend;
use super::cypher::{self, CypherError, QueryOpts, QueryResult};
use super::model::{Graph, Node, Props, StoredEdge};
use super::schema::{PropType, Schema};
use super::store::{ChangeSet, GraphStore, StoreError};
use falkordb::{
    FalkorClientBuilder, FalkorConnectionInfo, FalkorSyncClient, FalkorValue, SyncGraph,
};
use serde_json::{json, Value};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt::Write as _;
use std::sync::Mutex;

mod around;
mod rewrite;
mod write;

/// Labels and types are written into queries as identifiers; anything else
/// is refused before a query is built.
fn check_ident(s: &str) -> Result<(), StoreError> {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        Ok(())
    } else {
        Err(StoreError::BadIdentifier(s.to_string()))
    }
}

fn quote_ident(s: &str) -> String {
    format!("`{}`", s.replace('`', "``"))
}

/// A JSON value as a Cypher literal. Strings are single-quoted with the
/// escapes FalkorDB reads back exactly; everything else is written raw
/// (FalkorDB keeps `\u` sequences as typed).
fn literal(v: &Value, out: &mut String) {
    match v {
        Value::Null => out.push_str("null"),
        Value::Bool(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Number(n) => match (n.as_i64(), n.as_f64()) {
            (Some(i), _) => {
                let _ = write!(out, "{i}");
            }
            (None, Some(f)) if f.is_finite() => {
                let _ = write!(out, "{f:?}");
            }
            _ => out.push_str("null"),
        },
        Value::String(s) => {
            out.push('\'');
            for c in s.chars() {
                match c {
                    '\\' => out.push_str("\\\\"),
                    '\'' => out.push_str("\\'"),
                    '\n' => out.push_str("\\n"),
                    '\r' => out.push_str("\\r"),
                    '\t' => out.push_str("\\t"),
                    c => out.push(c),
                }
            }
            out.push('\'');
        }
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                literal(x, out);
            }
            out.push(']');
        }
        Value::Object(m) => {
            out.push('{');
            for (i, (k, x)) in m.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&quote_ident(k));
                out.push(':');
                literal(x, out);
            }
            out.push('}');
        }
    }
}

fn lit(v: &Value) -> String {
    let mut s = String::new();
    literal(v, &mut s);
    s
}

/// Properties as FalkorDB stores them: a map, or a list holding one, as
/// its JSON text.
fn storable(p: &Props) -> Value {
    Value::Object(
        p.iter()
            .map(|(k, v)| {
                let nested = match v {
                    Value::Object(_) => true,
                    Value::Array(a) => a.iter().any(|x| x.is_object() || x.is_array()),
                    _ => false,
                };
                let v = if nested {
                    json!(v.to_string())
                } else {
                    v.clone()
                };
                (k.clone(), v)
            })
            .collect(),
    )
}

fn hex_id(id: &[u8; 16]) -> Value {
    json!(crate::util::hex(id))
}

fn id_from_hex(s: &str) -> Option<[u8; 16]> {
    if s.len() != 32 {
        return None;
    }
    let mut id = [0u8; 16];
    for (i, b) in id.iter_mut().enumerate() {
        *b = u8::from_str_radix(s.get(2 * i..2 * i + 2)?, 16).ok()?;
    }
    Some(id)
}

/// A value read from the server as JSON.
fn to_json(v: &FalkorValue) -> Value {
    match v {
        FalkorValue::None => Value::Null,
        FalkorValue::Bool(b) => json!(b),
        FalkorValue::I64(i) => json!(i),
        FalkorValue::F64(f) if f.is_finite() => json!(f),
        FalkorValue::F64(_) => Value::Null,
        FalkorValue::String(s) => json!(s),
        FalkorValue::Array(a) => Value::Array(a.iter().map(to_json).collect()),
        FalkorValue::Map(m) => Value::Object(
            m.iter()
                .map(|(k, v)| (k.clone(), to_json(v)))
                .collect::<BTreeMap<_, _>>()
                .into_iter()
                .collect(),
        ),
        FalkorValue::Node(n) => Value::Object(
            n.properties
                .iter()
                .map(|(k, v)| (k.clone(), to_json(v)))
                .collect(),
        ),
        FalkorValue::Edge(e) => Value::Object(
            e.properties
                .iter()
                .map(|(k, v)| (k.clone(), to_json(v)))
                .collect(),
        ),
        other => json!(format!("{other:?}")),
    }
}

fn forgotten_field(person: &str) -> String {
    use sha2::{Digest, Sha256};
    let key = crate::memory::graph::resolve::normalise(person);
    crate::util::hex(&Sha256::digest(
        format!("tutor-forgotten\u{0}{key}").as_bytes(),
    ))
}

/// A server error as the store's error: the connection's, named as such.
fn server_err(location: &str, e: impl std::fmt::Display) -> StoreError {
    let what = e.to_string();
    let lower = what.to_lowercase();
    if [
        "connection",
        "refused",
        "broken pipe",
        "timed out",
        "reset by peer",
        "no route",
    ]
    .iter()
    .any(|w| lower.contains(w))
    {
        StoreError::Unreachable {
            location: location.to_string(),
            what,
        }
    } else {
        StoreError::Server {
            location: location.to_string(),
            what,
        }
    }
}

/// A read's column names, rows, and whether more rows were cut off.
type Rows = (Vec<String>, Vec<Vec<FalkorValue>>, bool);

pub struct FalkorStore {
    location: String,
    name: String,
    client: FalkorSyncClient,
    /// FalkorDB's client has no MULTI/EXEC; its Redis client does.
    writer: Mutex<redis::Connection>,
    reader: Mutex<SyncGraph>,
    reader_now: Mutex<SyncGraph>,
    /// Labels whose `id` index this process has made sure of.
    indexed: BTreeSet<String>,
    mirror: GraphStore,
}

impl FalkorStore {
    pub fn connect(host: &str, port: u16, name: &str) -> Result<Self, StoreError> {
        let mut s = Self::connect_lazy(host, port, name)?;
        s.refresh()?;
        Ok(s)
    }

    /// Connected, with nothing read yet: [`FalkorStore::around`] reads one
    /// person's part of the graph, which is all a recall needs.
    pub fn connect_lazy(host: &str, port: u16, name: &str) -> Result<Self, StoreError> {
        check_ident(name)?;
        let location = format!("falkordb://{host}:{port}/{name}");
        let info: FalkorConnectionInfo = format!("falkor://{host}:{port}")
            .as_str()
            .try_into()
            .map_err(|e| server_err(&location, e))?;
        let client = FalkorClientBuilder::new()
            .with_connection_info(info)
            .build()
            .map_err(|e| server_err(&location, e))?;
        let writer = redis::Client::open(format!("redis://{host}:{port}/"))
            .and_then(|c| c.get_connection())
            .map_err(|e| server_err(&location, e))?;
        let reader = client.select_graph(name);
        let reader_now = client.select_graph(format!("{name}:now"));
        // The writer answers PING now: a server that is away is named here,
        // not at the first read.
        let mut writer = writer;
        redis::cmd("PING")
            .query::<String>(&mut writer)
            .map_err(|e| server_err(&location, e))?;
        // A graph nobody has written yet does not exist on the server, and a
        // question to it would have no rows at all (not even a count of 0):
        // the first process to connect makes both, empty, by indexing Person.
        for g in [name.to_string(), format!("{name}:now")] {
            let exists: i64 = redis::cmd("EXISTS")
                .arg(&g)
                .query(&mut writer)
                .map_err(|e| server_err(&location, e))?;
            if exists == 0 {
                let r: redis::RedisResult<redis::Value> = redis::cmd("GRAPH.QUERY")
                    .arg(&g)
                    .arg("CREATE INDEX FOR (n:Person) ON (n.id)")
                    .query(&mut writer);
                match r {
                    Err(e) if !e.to_string().contains("already indexed") => {
                        return Err(server_err(&location, e))
                    }
                    _ => {}
                }
            }
        }
        Ok(FalkorStore {
            location,
            name: name.to_string(),
            client,
            writer: Mutex::new(writer),
            reader: Mutex::new(reader),
            reader_now: Mutex::new(reader_now),
            indexed: BTreeSet::new(),
            mirror: GraphStore::in_memory(),
        })
    }

    /// A Redis hash beside the graphs: who was forgotten when. Its fields
    /// are hashes of the names, so the record of a forgetting does not
    /// keep the name.
    fn forgotten_key(&self) -> String {
        format!("{}:forgotten", self.name)
    }

    fn now_name(&self) -> String {
        format!("{}:now", self.name)
    }

    /// Rows of a read-only query on the full graph or the current one; an
    /// empty graph (no key yet on the server) has no rows.
    fn rows(
        &self,
        now: bool,
        q: &str,
        timeout_ms: Option<i64>,
        limit: usize,
    ) -> Result<Rows, String> {
        let g = if now { &self.reader_now } else { &self.reader };
        let mut g = g.lock().unwrap_or_else(|e| e.into_inner());
        let b = g.ro_query(q);
        let b = match timeout_ms {
            Some(t) => b.with_timeout(t),
            None => b,
        };
        let res = match b.execute() {
            Ok(r) => r,
            Err(e) if e.to_string().contains("empty key") => {
                return Ok((Vec::new(), Vec::new(), false))
            }
            Err(e) => return Err(e.to_string()),
        };
        let header: Vec<String> = res.header.iter().cloned().collect();
        let mut rows = Vec::new();
        let mut more = false;
        for row in res.data {
            let row = row.map_err(|e| e.to_string())?;
            if rows.len() == limit {
                more = true;
                break;
            }
            rows.push(row.into_values());
        }
        Ok((header, rows, more))
    }

    /// The whole graph as a change set that rebuilds it.
    fn read_all(&self) -> Result<ChangeSet, StoreError> {
        let err = |e: String| server_err(&self.location, e);
        let schema = Schema::embedded();
        let mut cs = ChangeSet::default();
        let (_, nodes, _) = self
            .rows(
                false,
                "MATCH (n) RETURN labels(n)[0], properties(n)",
                None,
                usize::MAX,
            )
            .map_err(err)?;
        for r in nodes {
            let label = r.first().and_then(FalkorValue::as_string).cloned();
            let Value::Object(mut props) = r.get(1).map(to_json).unwrap_or(Value::Null) else {
                continue;
            };
            let id = props
                .remove("id")
                .and_then(|v| v.as_str().and_then(id_from_hex));
            props.remove("_loose");
            if let (Some(label), Some(id)) = (label, id) {
                cs.nodes.push(Node { id, label, props });
            }
        }
        let (_, edges, _) = self
            .rows(
                false,
                "MATCH (a)-[r]->(b) RETURN a.id, type(r), b.id, properties(r)",
                None,
                usize::MAX,
            )
            .map_err(err)?;
        // Attempts come back one relationship each; the model keeps them as
        // one edge with a list, in the order they were written.
        let mut grouped: HashMap<([u8; 16], String, [u8; 16]), usize> = HashMap::new();
        for r in edges {
            let s = |i: usize| r.get(i).and_then(FalkorValue::as_string).cloned();
            let (Some(a), Some(t), Some(b)) = (s(0), s(1), s(2)) else {
                continue;
            };
            let (Some(from), Some(to)) = (id_from_hex(&a), id_from_hex(&b)) else {
                continue;
            };
            let Value::Object(mut props) = r.get(3).map(to_json).unwrap_or(Value::Null) else {
                continue;
            };
            for (k, v) in props.iter_mut() {
                if schema.relation_property(&t, k) == Some(PropType::Map) {
                    if let Some(parsed) = v.as_str().and_then(|s| serde_json::from_str(s).ok()) {
                        *v = parsed;
                    }
                }
            }
            let per_session = schema.relation(&t).is_some_and(|d| d.per_session);
            if per_session {
                for k in ["first_seen", "last_seen", "valid"] {
                    props.remove(k);
                }
                let key = (from, t.clone(), to);
                let i = *grouped.entry(key).or_insert_with(|| {
                    cs.edges.push(StoredEdge {
                        from,
                        to,
                        rel_type: t.clone(),
                        props: Props::from_iter([("attempts".to_string(), json!([]))]),
                    });
                    cs.edges.len() - 1
                });
                if let Some(Value::Array(a)) = cs.edges[i].props.get_mut("attempts") {
                    a.push(Value::Object(props));
                }
            } else {
                cs.edges.push(StoredEdge {
                    from,
                    to,
                    rel_type: t,
                    props,
                });
            }
        }
        for &i in grouped.values() {
            if let Some(Value::Array(a)) = cs.edges[i].props.get_mut("attempts") {
                a.sort_by_key(|x| x.get("_seq").and_then(Value::as_i64).unwrap_or(0));
                for x in a.iter_mut() {
                    if let Some(o) = x.as_object_mut() {
                        o.remove("_seq");
                    }
                }
            }
        }
        Ok(cs)
    }

    /// Names of nodes by the server's internal ids, for relationships in
    /// a query's answer.
    fn names(&self, now: bool, ids: &BTreeSet<i64>) -> HashMap<i64, String> {
        if ids.is_empty() {
            return HashMap::new();
        }
        let list = ids.iter().map(i64::to_string).collect::<Vec<_>>().join(",");
        let q = format!("MATCH (n) WHERE id(n) IN [{list}] RETURN id(n), n.name");
        match self.rows(now, &q, None, usize::MAX) {
            Ok((_, rows, _)) => rows
                .into_iter()
                .filter_map(|r| Some((r.first()?.to_i64()?, r.get(1)?.as_string()?.clone())))
                .collect(),
            Err(_) => HashMap::new(),
        }
    }

    /// A value of a query's answer, shaped as the embedded executor
    /// returns it (a node without its key, with `_label`; a relationship
    /// with `_type`, `_from` and `_to`; floats to six decimals).
    fn answer(v: &FalkorValue, names: &HashMap<i64, String>) -> Value {
        let schema = Schema::embedded();
        match v {
            FalkorValue::Node(n) => {
                let mut o: Props = n
                    .properties
                    .iter()
                    .filter(|(k, _)| {
                        k.as_str() != "id" && k.as_str() != "key" && !k.starts_with('_')
                    })
                    .map(|(k, v)| (k.clone(), Self::answer(v, names)))
                    .collect();
                o.insert(
                    "_label".into(),
                    json!(n.labels.first().cloned().unwrap_or_default()),
                );
                Value::Object(o)
            }
            FalkorValue::Edge(e) => {
                let mut o: Props = e
                    .properties
                    .iter()
                    .filter(|(k, _)| !k.starts_with('_'))
                    .map(|(k, v)| {
                        let mut j = Self::answer(v, names);
                        if schema.relation_property(&e.relationship_type, k) == Some(PropType::Map)
                        {
                            if let Some(p) = j.as_str().and_then(|s| serde_json::from_str(s).ok()) {
                                j = p;
                            }
                        }
                        (k.clone(), j)
                    })
                    .collect();
                o.insert("_type".into(), json!(e.relationship_type));
                let name = |i: i64| json!(names.get(&i).cloned().unwrap_or_default());
                o.insert("_from".into(), name(e.src_node_id));
                o.insert("_to".into(), name(e.dst_node_id));
                Value::Object(o)
            }
            FalkorValue::F64(f) if f.is_finite() => json!((f * 1e6).round() / 1e6),
            // A map property is kept as its JSON text (FalkorDB stores no
            // maps); read as a property it is the map again.
            FalkorValue::String(t) if t.starts_with('{') && t.ends_with('}') => {
                match serde_json::from_str::<Value>(t) {
                    Ok(m @ Value::Object(_)) => m,
                    _ => json!(t),
                }
            }
            FalkorValue::Array(a) => {
                Value::Array(a.iter().map(|x| Self::answer(x, names)).collect())
            }
            FalkorValue::Map(m) => Value::Object(
                m.iter()
                    .map(|(k, x)| (k.clone(), Self::answer(x, names)))
                    .collect::<BTreeMap<_, _>>()
                    .into_iter()
                    .collect(),
            ),
            FalkorValue::Path(p) => Value::Array(
                p.nodes
                    .iter()
                    .cloned()
                    .map(FalkorValue::Node)
                    .map(|n| Self::answer(&n, names))
                    .collect(),
            ),
            other => to_json(other),
        }
    }
}

fn edge_ends(v: &FalkorValue, out: &mut BTreeSet<i64>) {
    match v {
        FalkorValue::Edge(e) => {
            out.insert(e.src_node_id);
            out.insert(e.dst_node_id);
        }
        FalkorValue::Array(a) => a.iter().for_each(|x| edge_ends(x, out)),
        FalkorValue::Map(m) => m.values().for_each(|x| edge_ends(x, out)),
        FalkorValue::Path(p) => p.relationships.iter().for_each(|e| {
            out.insert(e.src_node_id);
            out.insert(e.dst_node_id);
        }),
        _ => {}
    }
}

impl GraphBackend for FalkorStore {
    fn location(&self) -> String {
        self.location.clone()
    }

    fn graph(&self) -> &Graph {
        self.mirror.graph()
    }

    fn refresh(&mut self) -> Result<(), StoreError> {
        let cs = self.read_all()?;
        let mut m = GraphStore::in_memory();
        m.apply(&cs)?;
        self.mirror = m;
        Ok(())
    }

    fn apply(&mut self, cs: &ChangeSet) -> Result<(), StoreError> {
        if cs.is_empty() {
            return Ok(());
        }
        self.ensure_indexes(cs)?;
        let all = self.write_query(cs, false)?;
        let now = self.write_query(cs, true)?;
        {
            let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
            let r: redis::RedisResult<Vec<redis::Value>> = redis::pipe()
                .atomic()
                .cmd("GRAPH.QUERY")
                .arg(&self.name)
                .arg(&all)
                .cmd("GRAPH.QUERY")
                .arg(self.now_name())
                .arg(&now)
                .query(&mut *w);
            r.map_err(|e| server_err(&self.location, e))?;
        }
        if self.mirror.apply(cs).is_err() {
            // The server took it; the mirror is read again rather than guessed.
            self.refresh()?;
        }
        Ok(())
    }

    fn mark_forgotten(&mut self, person: &str, at: &str) -> Result<(), StoreError> {
        let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        redis::cmd("HSET")
            .arg(self.forgotten_key())
            .arg(forgotten_field(person))
            .arg(at)
            .query::<i64>(&mut *w)
            .map(|_| ())
            .map_err(|e| server_err(&self.location, e))
    }

    fn forgotten_at(&self, person: &str) -> Result<Option<String>, StoreError> {
        let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        redis::cmd("HGET")
            .arg(self.forgotten_key())
            .arg(forgotten_field(person))
            .query::<Option<String>>(&mut *w)
            .map_err(|e| server_err(&self.location, e))
    }

    fn query(&self, src: &str, opts: &QueryOpts) -> Result<QueryResult, CypherError> {
        // The engine's checks first: read-only, the schema's names, the
        // size and depth limits; then the server runs it.
        let plan = cypher::prepare(self.graph(), src)?;
        let now = !(opts.history || plan.history);
        let ms = opts.time_limit.as_millis().max(1) as i64;
        let native = rewrite::names_for_server(src);
        let (columns, rows, truncated) = self
            .rows(now, &native, Some(ms), opts.row_limit)
            .map_err(|e| {
                if e.to_lowercase().contains("timed out") || e.to_lowercase().contains("timeout") {
                    CypherError::Timeout(ms as u64)
                } else {
                    CypherError::Runtime(format!("{} says: {e}", self.location))
                }
            })?;
        let mut ends = BTreeSet::new();
        rows.iter().flatten().for_each(|v| edge_ends(v, &mut ends));
        let names = self.names(now, &ends);
        Ok(QueryResult {
            columns,
            rows: rows
                .iter()
                .map(|r| r.iter().map(|v| Self::answer(v, &names)).collect())
                .collect(),
            truncated,
        })
    }
}

impl FalkorStore {
    /// Delete both of this store's graphs from the server (a benchmark's
    /// generated people, when it is done with them).
    pub fn delete_graphs(&mut self) -> Result<(), StoreError> {
        let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        redis::cmd("DEL")
            .arg(self.forgotten_key())
            .query::<i64>(&mut *w)
            .map_err(|e| server_err(&self.location, e))?;
        for g in [self.name.clone(), self.now_name()] {
            let r: redis::RedisResult<redis::Value> =
                redis::cmd("GRAPH.DELETE").arg(&g).query(&mut *w);
            match r {
                Ok(_) => {}
                Err(e)
                    if e.to_string().contains("empty key")
                        || e.to_string().contains("not exist") => {}
                Err(e) => return Err(server_err(&self.location, e)),
            }
        }
        drop(w);
        self.indexed.clear();
        self.mirror = GraphStore::in_memory();
        Ok(())
    }

    /// Every graph this server holds (for a lab's operator: which memories
    /// are there).
    pub fn graphs(&self) -> Result<Vec<String>, StoreError> {
        self.client
            .list_graphs()
            .map_err(|e| server_err(&self.location, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn literals_escape_what_would_end_a_string() {
        let v = json!({"name": "O'Brien \\ \"x\"\n\ttab", "n": 3, "f": 0.5, "l": [1, null, true]});
        assert_eq!(
            lit(&v),
            r#"{`f`:0.5,`l`:[1,null,true],`n`:3,`name`:'O\'Brien \\ "x"\n\ttab'}"#
        );
        assert_eq!(quote_ident("a`b"), "`a``b`");
        assert!(check_ident("Person").is_ok());
        assert!(check_ident("a b").is_err());
        let p = Props::from_iter([
            ("m".to_string(), json!({"knee": 3.5})),
            ("l".to_string(), json!([{"a": 1}])),
            ("s".to_string(), json!(["x", "y"])),
        ]);
        assert_eq!(
            storable(&p),
            json!({"m": "{\"knee\":3.5}", "l": "[{\"a\":1}]", "s": ["x", "y"]})
        );
    }
}
