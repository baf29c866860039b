//! The graph as the query executor and the renderers see it: nodes and
//! relationships with JSON properties and adjacency lists, rebuilt from the
//! indradb store after every change. A per-session relation is stored as one
//! indradb edge with an `attempts` list (indradb allows one edge per
//! endpoint pair and type) and appears here as one relationship per attempt.

use serde_json::{Map, Value};
use std::collections::HashMap;

pub type Props = Map<String, Value>;

#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub id: [u8; 16],
    pub label: String,
    pub props: Props,
}

impl Node {
    pub fn name(&self) -> &str {
        self.props.get("name").and_then(Value::as_str).unwrap_or("")
    }
    pub fn key(&self) -> &str {
        self.props.get("key").and_then(Value::as_str).unwrap_or("")
    }
    pub fn custom(&self) -> bool {
        self.props.get("custom").and_then(Value::as_bool) == Some(true)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Rel {
    pub from: usize,
    pub to: usize,
    pub rel_type: String,
    /// The type as a small number: hot loops compare these, not strings.
    pub tid: u16,
    pub props: Props,
    is_valid: bool,
}

fn props_valid(p: &Props) -> bool {
    p.get("valid").and_then(Value::as_bool) != Some(false)
}

impl Rel {
    /// Current facts are those not contradicted by a later session.
    pub fn valid(&self) -> bool {
        self.is_valid
    }
}

/// One neighbour in an adjacency list: the relationship, the node at its
/// other end and its type, so that a walk filters by type and moves on
/// without touching the relationship itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Adj {
    pub rel: u32,
    pub end: u32,
    pub tid: u16,
}

#[derive(Debug, Default)]
pub struct Graph {
    /// Relationship properties by name, one column over all relationships,
    /// built on first use and dropped at the next change: a property in a
    /// relationship's map costs several cache misses to find, a column one.
    columns: std::sync::Mutex<HashMap<String, std::sync::Arc<Vec<Value>>>>,
    pub nodes: Vec<Node>,
    pub rels: Vec<Rel>,
    by_key: HashMap<(String, String), usize>,
    by_id: HashMap<[u8; 16], usize>,
    types: HashMap<String, u16>,
    /// Type and validity of each relationship, packed apart from the
    /// relationships themselves: pattern matching scans these for every
    /// neighbour and touches a relationship only when they match.
    rel_tids: Vec<u16>,
    rel_valid: Vec<bool>,
    out_adj: Vec<Vec<Adj>>,
    in_adj: Vec<Vec<Adj>>,
    by_label: HashMap<String, Vec<usize>>,
    out: Vec<Vec<usize>>,
    inc: Vec<Vec<usize>>,
}

/// A stored edge before per-session expansion.
#[derive(Debug, Clone)]
pub struct StoredEdge {
    pub from: [u8; 16],
    pub to: [u8; 16],
    pub rel_type: String,
    pub props: Props,
}

impl Graph {
    pub fn build(nodes: Vec<Node>, edges: Vec<StoredEdge>) -> Graph {
        let mut g = Graph {
            out: vec![Vec::new(); nodes.len()],
            inc: vec![Vec::new(); nodes.len()],
            out_adj: vec![Vec::new(); nodes.len()],
            in_adj: vec![Vec::new(); nodes.len()],
            nodes,
            ..Default::default()
        };
        for (i, n) in g.nodes.iter().enumerate() {
            g.by_id.insert(n.id, i);
            g.by_key.insert((n.label.clone(), n.key().to_string()), i);
            g.by_label.entry(n.label.clone()).or_default().push(i);
        }
        for e in edges {
            let (Some(&from), Some(&to)) = (g.by_id.get(&e.from), g.by_id.get(&e.to)) else {
                continue;
            };
            if e.props.contains_key("attempts") {
                g.push_attempts(from, to, &e);
            } else {
                g.push_rel(from, to, &e.rel_type, e.props);
            }
        }
        g
    }

    /// Apply writes in place, as indradb applied them (given properties
    /// overwrite, null removes). Returns false when only a rebuild can
    /// follow (deletions, or a session's attempts replaced rather than added).
    pub fn apply(&mut self, nodes: &[Node], edges: &[StoredEdge]) -> bool {
        self.columns
            .get_mut()
            .unwrap_or_else(|e| e.into_inner())
            .clear();
        fn merge(into: &mut Props, from: &Props) {
            for (k, v) in from {
                if v.is_null() {
                    into.remove(k);
                } else {
                    into.insert(k.clone(), v.clone());
                }
            }
        }
        for n in nodes {
            match self.by_id.get(&n.id) {
                Some(&i) => merge(&mut self.nodes[i].props, &n.props),
                None => {
                    let i = self.nodes.len();
                    let mut node = Node {
                        id: n.id,
                        label: n.label.clone(),
                        props: Props::new(),
                    };
                    merge(&mut node.props, &n.props);
                    self.by_id.insert(n.id, i);
                    self.by_key
                        .insert((node.label.clone(), node.key().to_string()), i);
                    self.by_label.entry(node.label.clone()).or_default().push(i);
                    self.nodes.push(node);
                    self.out.push(Vec::new());
                    self.inc.push(Vec::new());
                    self.out_adj.push(Vec::new());
                    self.in_adj.push(Vec::new());
                }
            }
        }
        for e in edges {
            let (Some(&from), Some(&to)) = (self.by_id.get(&e.from), self.by_id.get(&e.to)) else {
                return false;
            };
            let existing: Vec<usize> = self.out[from]
                .iter()
                .copied()
                .filter(|&r| self.rels[r].rel_type == e.rel_type && self.rels[r].to == to)
                .collect();
            match e.props.get("attempts").and_then(Value::as_array) {
                Some(attempts) => {
                    // The stored list must extend what is shown.
                    if attempts.len() < existing.len() {
                        tracing::debug!(
                            stored = attempts.len(),
                            shown = existing.len(),
                            "fewer attempts than shown"
                        );
                        return false;
                    }
                    for (a, &r) in attempts.iter().zip(&existing) {
                        let mut shown = self.rels[r].props.clone();
                        for k in ["first_seen", "last_seen", "valid"] {
                            shown.remove(k);
                        }
                        if Some(&shown) != a.as_object() {
                            tracing::debug!(?shown, stored = ?a, "an attempt changed");
                            return false;
                        }
                    }
                    let fresh: Vec<StoredEdge> = attempts[existing.len()..]
                        .iter()
                        .map(|a| StoredEdge {
                            from: e.from,
                            to: e.to,
                            rel_type: e.rel_type.clone(),
                            props: Props::from_iter([(
                                "attempts".to_string(),
                                Value::Array(vec![a.clone()]),
                            )]),
                        })
                        .collect();
                    for f in fresh {
                        self.push_attempts(from, to, &f);
                    }
                }
                None => match existing.first() {
                    Some(&r) => {
                        merge(&mut self.rels[r].props, &e.props);
                        self.rels[r].is_valid = props_valid(&self.rels[r].props);
                        self.rel_valid[r] = self.rels[r].is_valid;
                    }
                    None => {
                        let mut props = Props::new();
                        merge(&mut props, &e.props);
                        self.push_rel(from, to, &e.rel_type, props);
                    }
                },
            }
        }
        true
    }

    fn push_attempts(&mut self, from: usize, to: usize, e: &StoredEdge) {
        for a in e.props["attempts"].as_array().into_iter().flatten() {
            let mut props = a.as_object().cloned().unwrap_or_default();
            if let Some(s) = props.get("session").cloned() {
                props.insert("first_seen".into(), s.clone());
                props.insert("last_seen".into(), s);
            }
            props.insert("valid".into(), Value::Bool(true));
            self.push_rel(from, to, &e.rel_type, props);
        }
    }

    fn push_rel(&mut self, from: usize, to: usize, t: &str, props: Props) {
        let i = self.rels.len();
        let n = self.types.len() as u16;
        let tid = *self.types.entry(t.to_string()).or_insert(n);
        self.rel_tids.push(tid);
        self.rel_valid.push(props_valid(&props));
        self.rels.push(Rel {
            from,
            to,
            rel_type: t.to_string(),
            tid,
            is_valid: props_valid(&props),
            props,
        });
        self.out[from].push(i);
        self.inc[to].push(i);
        self.out_adj[from].push(Adj {
            rel: i as u32,
            end: to as u32,
            tid,
        });
        self.in_adj[to].push(Adj {
            rel: i as u32,
            end: from as u32,
            tid,
        });
    }

    pub fn find(&self, label: &str, key: &str) -> Option<usize> {
        self.by_key
            .get(&(label.to_string(), key.to_string()))
            .copied()
    }

    /// The column of relationship property `key` (null where absent).
    pub fn rel_column(&self, key: &str) -> std::sync::Arc<Vec<Value>> {
        let mut cols = self.columns.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(c) = cols.get(key) {
            return c.clone();
        }
        let c = std::sync::Arc::new(
            self.rels
                .iter()
                .map(|r| r.props.get(key).cloned().unwrap_or(Value::Null))
                .collect::<Vec<_>>(),
        );
        cols.insert(key.to_string(), c.clone());
        c
    }

    pub fn rel_tid(&self, r: usize) -> u16 {
        self.rel_tids[r]
    }

    pub fn out_adj(&self, n: usize) -> &[Adj] {
        &self.out_adj[n]
    }

    pub fn in_adj(&self, n: usize) -> &[Adj] {
        &self.in_adj[n]
    }

    pub fn rel_valid(&self, r: usize) -> bool {
        self.rel_valid[r]
    }

    /// The number of a relationship type, if any relationship has it.
    pub fn type_id(&self, t: &str) -> Option<u16> {
        self.types.get(t).copied()
    }

    pub fn index_of(&self, id: &[u8; 16]) -> Option<usize> {
        self.by_id.get(id).copied()
    }

    pub fn with_label(&self, label: &str) -> &[usize] {
        self.by_label.get(label).map(Vec::as_slice).unwrap_or(&[])
    }

    pub fn outgoing(&self, n: usize) -> &[usize] {
        &self.out[n]
    }

    pub fn incoming(&self, n: usize) -> &[usize] {
        &self.inc[n]
    }

    pub fn labels(&self) -> impl Iterator<Item = &String> {
        self.by_label.keys()
    }

    /// A person's node, by any spelling of their name.
    pub fn person(&self, name: &str) -> Option<usize> {
        self.find("Person", &crate::memory::graph::resolve::normalise(name))
    }
}
