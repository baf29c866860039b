//! Merging one session into the graph. The performance figures and the
//! summary's code-written lines (name, level, language, poses) become facts
//! deterministically; the extractor adds what only a reader of the prose can
//! find. The merge is planned against the current graph as a [`ChangeSet`] and
//! applied as one unit, so a failed session leaves the graph as it was.

use super::backend::GraphBackend;
use super::model::{Graph, Node, Props, StoredEdge};
use super::resolve::{normalise, Resolver};
use super::schema::{Schema, RELATED_TO};
use super::sources::SessionDoc;
use super::store::{node_id, ChangeSet, StoreError};
use crate::memory::dataset::summary::is_none;
use serde_json::{json, Value};
use std::collections::HashMap;

/// A fact read from a summary: `(Person)-[rel_type]->(label {name})`.
#[derive(Debug, Clone, PartialEq)]
pub struct Fact {
    pub rel_type: String,
    pub label: String,
    pub name: String,
    pub props: Props,
    /// A label the schema does not have, added by the extractor.
    pub custom: bool,
}

#[derive(Debug, thiserror::Error)]
pub enum ExtractError {
    #[error("extraction: {0}")]
    Llm(#[from] crate::llm::LlmError),
    #[error("extraction produced malformed output for field {field}: {message}")]
    Malformed { field: String, message: String },
}

/// Reads facts out of a summary's prose.
pub trait Extractor {
    fn extract(&mut self, doc: &SessionDoc) -> Result<Vec<Fact>, ExtractError>;
}

/// An extractor that finds nothing: ingest with performance data only.
pub struct NoExtractor;

impl Extractor for NoExtractor {
    fn extract(&mut self, _doc: &SessionDoc) -> Result<Vec<Fact>, ExtractError> {
        Ok(Vec::new())
    }
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "outcome", rename_all = "snake_case")]
pub enum Outcome {
    Added {
        user: String,
        session: String,
        facts: usize,
        nodes: usize,
        edges: usize,
    },
    Unchanged {
        user: String,
        session: String,
    },
    Failed {
        user: String,
        session: String,
        error: String,
    },
    /// The person was forgotten (on another robot sharing the graph) after
    /// this session: it is not ingested, and its folder here is removed.
    Forgotten {
        user: String,
        session: String,
        at: String,
    },
}

#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// Ingest `doc` into `store`. Extraction errors are an outcome (the session is
/// recorded as failed and the graph is untouched); store errors are errors.
pub fn ingest(
    store: &mut dyn GraphBackend,
    resolver: &Resolver,
    extractor: &mut dyn Extractor,
    doc: &SessionDoc,
) -> Result<Outcome, IngestError> {
    let schema = Schema::embedded();
    if let Some(s) = session_node(store.graph(), doc) {
        if store.graph().nodes[s]
            .props
            .get("digest")
            .and_then(Value::as_str)
            == Some(&doc.digest)
        {
            return Ok(Outcome::Unchanged {
                user: doc.user.clone(),
                session: doc.session.clone(),
            });
        }
    }
    // A paper summary's prose is read by code: its fields are labelled and
    // its sentences formulaic (the model took half a minute a summary and
    // filed pose names as sports).
    let extracted = match &doc.paper {
        Some(p) => Ok(super::prose::facts(p, resolver)),
        None => extractor.extract(doc),
    };
    let facts = match extracted {
        Ok(f) => f,
        Err(e) => {
            return Ok(Outcome::Failed {
                user: doc.user.clone(),
                session: doc.session.clone(),
                error: e.to_string(),
            })
        }
    };
    let cs = plan(store.graph(), schema, resolver, doc, &facts);
    let (nodes, edges) = (cs.nodes.len(), cs.edges.len());
    store.apply(&cs)?;
    Ok(Outcome::Added {
        user: doc.user.clone(),
        session: doc.session.clone(),
        facts: facts.len(),
        nodes,
        edges,
    })
}

type EdgeKey = ([u8; 16], String, [u8; 16]);

/// Planned writes, starting from what the graph holds.
struct Planner<'a> {
    g: &'a Graph,
    resolver: &'a Resolver,
    session: &'a str,
    nodes: Vec<Node>,
    node_index: HashMap<[u8; 16], usize>,
    edges: Vec<StoredEdge>,
    edge_index: HashMap<EdgeKey, usize>,
}

fn str_prop<'p>(p: &'p Props, k: &str) -> Option<&'p str> {
    p.get(k).and_then(Value::as_str)
}

impl<'a> Planner<'a> {
    /// The node for `(label, name)`, created if new. Returns its id.
    fn node(&mut self, label: &str, name: &str, extra: Props) -> Option<[u8; 16]> {
        let key = self.resolver.key(label, name);
        self.node_keyed(label, &key, name, extra)
    }

    /// The node of `label` with `key`, shown as `name` when created.
    fn node_keyed(&mut self, label: &str, key: &str, name: &str, extra: Props) -> Option<[u8; 16]> {
        let key = key.to_string();
        if key.is_empty() || is_none(&key) {
            return None;
        }
        let id = node_id(label, &key);
        if let Some(&i) = self.node_index.get(&id) {
            self.nodes[i].props.extend(extra);
            return Some(id);
        }
        let mut props = Props::new();
        match self.g.find(label, &key) {
            Some(_) => {}
            None => {
                // People keep their capitals; concepts are written as keys are
                // compared, in lowercase, so answers read the same whoever said them.
                let display = match (label, self.resolver.pose(name)) {
                    ("YogaPose", Some((p, _))) => p.to_string(),
                    ("Person" | "Session" | "Language", _) => name.trim().to_string(),
                    _ => name
                        .split_whitespace()
                        .collect::<Vec<_>>()
                        .join(" ")
                        .to_lowercase(),
                };
                props.insert("name".into(), json!(display));
                props.insert("key".into(), json!(key));
            }
        }
        props.extend(extra);
        self.node_index.insert(id, self.nodes.len());
        self.nodes.push(Node {
            id,
            label: label.into(),
            props,
        });
        Some(id)
    }

    /// Current properties of an edge: planned, else stored, else none.
    fn edge_props(&self, key: &EdgeKey) -> Option<Props> {
        if let Some(&i) = self.edge_index.get(key) {
            return Some(self.edges[i].props.clone());
        }
        let from = self.g.index_of(&key.0)?;
        self.g
            .outgoing(from)
            .iter()
            .map(|&r| &self.g.rels[r])
            .find(|r| r.rel_type == key.1 && self.g.nodes[r.to].id == key.2)
            .map(|r| r.props.clone())
    }

    fn put_edge(&mut self, key: EdgeKey, props: Props) {
        match self.edge_index.get(&key) {
            Some(&i) => self.edges[i].props = props,
            None => {
                self.edge_index.insert(key.clone(), self.edges.len());
                self.edges.push(StoredEdge {
                    from: key.0,
                    to: key.2,
                    rel_type: key.1,
                    props,
                });
            }
        }
    }

    /// Every edge of `rel_type` from `from`, planned or stored.
    fn edges_from(&self, from: [u8; 16], rel_type: &str) -> Vec<EdgeKey> {
        let mut out: Vec<EdgeKey> = self
            .edges
            .iter()
            .filter(|e| e.from == from && e.rel_type == rel_type)
            .map(|e| (e.from, e.rel_type.clone(), e.to))
            .collect();
        if let Some(i) = self.g.index_of(&from) {
            for &r in self.g.outgoing(i) {
                let r = &self.g.rels[r];
                let k = (from, r.rel_type.clone(), self.g.nodes[r.to].id);
                if r.rel_type == rel_type && !out.contains(&k) {
                    out.push(k);
                }
            }
        }
        out
    }

    /// Record a fact seen in this session, with the schema's time rules.
    fn fact(&mut self, from: [u8; 16], rel: &str, to: [u8; 16], mut new: Props, one: bool) {
        let s = self.session;
        let key = (from, rel.to_string(), to);
        if one {
            for other in self.edges_from(from, rel) {
                if other.2 == to {
                    continue;
                }
                if let Some(mut p) = self.edge_props(&other) {
                    let later = str_prop(&p, "last_seen").is_none_or(|l| l < s);
                    if p.get("valid") != Some(&json!(false)) && later {
                        p.insert("valid".into(), json!(false));
                        p.insert("ended_in".into(), json!(s));
                        self.put_edge(other, p);
                    }
                }
            }
        }
        let props = match self.edge_props(&key) {
            None => {
                new.insert("first_seen".into(), json!(s));
                new.insert("last_seen".into(), json!(s));
                new.insert("valid".into(), json!(true));
                new
            }
            Some(mut p) => {
                let first = str_prop(&p, "first_seen").unwrap_or(s).min(s).to_string();
                let last_before = str_prop(&p, "last_seen").unwrap_or("").to_string();
                p.insert("first_seen".into(), json!(first));
                if s >= last_before.as_str() {
                    let was_current = p.get("current") == Some(&json!(true));
                    let now_past = new.get("current") == Some(&json!(false));
                    if was_current && now_past && p.get("valid") != Some(&json!(false)) {
                        // "Stopped swimming": the current fact is no longer valid.
                        p.insert("valid".into(), json!(false));
                        p.insert("ended_in".into(), json!(s));
                        new.remove("current");
                    } else {
                        p.insert("valid".into(), json!(true));
                        p.insert("ended_in".into(), Value::Null);
                    }
                    p.insert("last_seen".into(), json!(s));
                    for (k, v) in new {
                        if !(v.is_string() && v.as_str().is_some_and(is_none)) {
                            p.insert(k, v);
                        }
                    }
                }
                p
            }
        };
        self.put_edge(key, props);
    }

    /// Add one pose attempt of this session to a per-session edge.
    fn attempt(&mut self, from: [u8; 16], to: [u8; 16], attempt: Value) {
        let key = (from, "PERFORMED".to_string(), to);
        let mut attempts: Vec<Value> = match self.edge_index.get(&key) {
            Some(&i) => self.edges[i].props["attempts"]
                .as_array()
                .cloned()
                .unwrap_or_default(),
            None => {
                let fi = self.g.index_of(&from);
                fi.map(|fi| {
                    self.g
                        .outgoing(fi)
                        .iter()
                        .map(|&r| &self.g.rels[r])
                        .filter(|r| r.rel_type == "PERFORMED" && self.g.nodes[r.to].id == to)
                        .map(|r| {
                            let mut p = r.props.clone();
                            for k in ["first_seen", "last_seen", "valid"] {
                                p.remove(k);
                            }
                            Value::Object(p)
                        })
                        .collect()
                })
                .unwrap_or_default()
            }
        };
        // Re-ingesting a changed session replaces its attempts, not adds to them.
        let session = attempt["session"].clone();
        let n_this = attempts.iter().filter(|a| a["session"] == session).count();
        let planned_this = self.edge_index.contains_key(&key);
        if !planned_this && n_this > 0 {
            attempts.retain(|a| a["session"] != session);
        }
        attempts.push(attempt);
        let mut props = Props::new();
        props.insert("attempts".into(), Value::Array(attempts));
        self.put_edge(key, props);
    }
}

/// A pose node's level, and whether it is one of the library's: a lab's
/// summaries name the original library's poses, which become pose nodes
/// marked `in_library = false` (with the original level) until that
/// library is imported.
fn pose_props(resolver: &Resolver, pose: &str) -> Props {
    match resolver.pose(pose) {
        Some((_, l)) => Props::from_iter([("level".to_string(), json!(l))]),
        None => {
            let mut p = Props::from_iter([("in_library".to_string(), json!(false))]);
            if let Some((_, _, l)) = super::lexicon::paper_pose(pose) {
                p.insert("level".into(), json!(l));
            }
            p
        }
    }
}

fn language_name(code: &str) -> String {
    match code.trim().to_lowercase().as_str() {
        "en" | "english" | "inglese" => "English".into(),
        "it" | "italian" | "italiano" => "Italian".into(),
        other => other.to_string(),
    }
}

/// A session's key: its person's and its own. A lab's folders are often
/// `s1`, `s2`, … for everyone, so a session id alone would make every
/// person's first session one node (each ingest overwriting its digest).
pub fn session_key(user: &str, session: &str) -> String {
    format!("{}/{}", normalise(user), normalise(session))
}

/// The graph's node for `doc`'s session: by its per-person key, or, in a
/// store written before sessions were keyed per person, the node keyed by
/// the id alone that this person attended (so an unchanged session is not
/// extracted again).
fn session_node(g: &Graph, doc: &SessionDoc) -> Option<usize> {
    if let Some(s) = g.find("Session", &session_key(&doc.user, &doc.session)) {
        return Some(s);
    }
    legacy_session(g, doc)
        .filter(|&(_, _, shared)| !shared)
        .map(|(legacy, _, _)| legacy)
}

/// In a store written before sessions were keyed per person: the node keyed
/// by `doc`'s id alone that `doc`'s person attended, the person, and whether
/// others attended it too (everyone's `s1` was one node).
fn legacy_session(g: &Graph, doc: &SessionDoc) -> Option<(usize, usize, bool)> {
    let legacy = g.find("Session", &normalise(&doc.session))?;
    let person = g.find("Person", &normalise(&doc.user))?;
    let attended: Vec<usize> = g
        .incoming(legacy)
        .iter()
        .filter(|&&r| g.rels[r].rel_type == "ATTENDED")
        .map(|&r| g.rels[r].from)
        .collect();
    attended
        .contains(&person)
        .then(|| (legacy, person, attended.iter().any(|&p| p != person)))
}

fn session_date(session: &str) -> Option<String> {
    let d = session.get(..8)?;
    d.chars()
        .all(|c| c.is_ascii_digit())
        .then(|| format!("{}-{}-{}", &d[..4], &d[4..6], &d[6..8]))
}

/// The writes that merge `doc` and its `facts` into `g`.
pub fn plan(
    g: &Graph,
    schema: &Schema,
    resolver: &Resolver,
    doc: &SessionDoc,
    facts: &[Fact],
) -> ChangeSet {
    let mut p = Planner {
        g,
        resolver,
        session: &doc.session,
        nodes: Vec::new(),
        node_index: HashMap::new(),
        edges: Vec::new(),
        edge_index: HashMap::new(),
    };
    let person_key = normalise(&doc.user);
    let known_session = session_node(g, doc).is_some();
    // A shared legacy node: this person's attendance moves to a node of
    // their own (below), so it is not counted twice.
    let moved = legacy_session(g, doc).filter(|l| l.2);
    let sessions = g
        .find("Person", &person_key)
        .map(|i| {
            g.outgoing(i)
                .iter()
                .filter(|&&r| g.rels[r].rel_type == "ATTENDED")
                .count()
        })
        .unwrap_or(0)
        + usize::from(!known_session)
        - usize::from(moved.is_some());
    let Some(person) = p.node(
        "Person",
        &doc.user,
        Props::from_iter([("sessions".to_string(), json!(sessions))]),
    ) else {
        return ChangeSet::default();
    };
    let mut sp = Props::new();
    sp.insert("digest".into(), json!(doc.digest));
    if let Some(d) = session_date(&doc.session) {
        sp.insert("date".into(), json!(d));
    }
    if let Some(l) = &doc.language {
        sp.insert("language".into(), json!(l));
    }
    let session = match session_node(g, doc) {
        // A legacy node this person attended stays theirs.
        Some(i)
            if g.nodes[i].props.get("key").and_then(Value::as_str)
                == Some(&normalise(&doc.session)) =>
        {
            p.node("Session", &doc.session, sp)
        }
        _ => p.node_keyed(
            "Session",
            &session_key(&doc.user, &doc.session),
            &doc.session,
            sp,
        ),
    };
    if let Some(session) = session {
        p.fact(person, "ATTENDED", session, Props::new(), false);
    }
    let mut delete_edges = Vec::new();
    if let Some((legacy, who, _)) = moved {
        delete_edges.push((g.nodes[who].id, "ATTENDED".to_string(), g.nodes[legacy].id));
    }
    if let Some(l) = &doc.language {
        if let Some(lang) = p.node("Language", &language_name(l), Props::new()) {
            p.fact(person, "SPEAKS", lang, Props::new(), false);
        }
    }
    if let Some(level) = doc.level {
        let extra = Props::from_iter([("level".to_string(), json!(level))]);
        if let Some(l) = p.node("TrainingLevel", &level.to_string(), extra) {
            p.fact(person, "HAS_LEVEL", l, Props::new(), true);
        }
    }
    for a in &doc.attempts {
        let extra = pose_props(resolver, &a.pose);
        let Some(pose) = p.node("YogaPose", &a.pose, extra) else {
            continue;
        };
        let mut v = json!({"session": doc.session, "success": a.success});
        if !a.mean_errors.is_empty() {
            let mean = a.mean_errors.values().sum::<f64>() / a.mean_errors.len() as f64;
            let worst = a
                .mean_errors
                .iter()
                .max_by(|x, y| x.1.total_cmp(y.1))
                .map(|(j, _)| j.clone());
            v["mean_error"] = json!((mean * 10.0).round() / 10.0);
            v["worst_joint"] = json!(worst);
            v["joint_errors"] = json!(a.mean_errors);
        }
        if let Some(t) = a.time_to_success_s {
            v["time_to_success_s"] = json!(t);
        }
        if let Some(t) = a.time_held_s {
            v["time_held_s"] = json!(t);
        }
        if let Some(f) = a.frames {
            v["frames"] = json!(f);
        }
        p.attempt(person, pose, v);
    }
    for f in facts {
        // A pose of the library is a yoga pose, never a sport, hobby or job:
        // small models copy pose names into every field.
        if matches!(f.label.as_str(), "Sport" | "Hobby" | "Interest" | "Job")
            && resolver.pose(&f.name).is_some()
        {
            continue;
        }
        let (label, rel, custom) = if f.custom {
            (f.label.as_str(), RELATED_TO, true)
        } else {
            (f.label.as_str(), f.rel_type.as_str(), false)
        };
        let extra = if custom {
            Props::from_iter([("custom".to_string(), json!(true))])
        } else {
            Props::new()
        };
        let Some(to) = p.node(label, &f.name, extra) else {
            continue;
        };
        let one = schema.relation(rel).is_some_and(|r| r.one);
        p.fact(person, rel, to, f.props.clone(), one);
    }
    ChangeSet {
        nodes: p.nodes,
        edges: p.edges,
        delete_edges,
        ..Default::default()
    }
}
