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
    pub props: Props,
}

impl Rel {
    /// Current facts are those not contradicted by a later session.
    pub fn valid(&self) -> bool {
        self.props.get("valid").and_then(Value::as_bool) != Some(false)
    }
}

#[derive(Debug, Clone, Default)]
pub struct Graph {
    pub nodes: Vec<Node>,
    pub rels: Vec<Rel>,
    by_key: HashMap<(String, String), usize>,
    by_id: HashMap<[u8; 16], usize>,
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
            nodes,
            ..Default::default()
        };
        for (i, n) in g.nodes.iter().enumerate() {
            g.by_id.insert(n.id, i);
            g.by_key
                .insert((n.label.clone(), n.key().to_string()), i);
            g.by_label.entry(n.label.clone()).or_default().push(i);
        }
        for e in edges {
            let (Some(&from), Some(&to)) = (g.by_id.get(&e.from), g.by_id.get(&e.to)) else {
                continue;
            };
            match e.props.get("attempts").and_then(Value::as_array) {
                Some(attempts) => {
                    for a in attempts {
                        let mut props = a.as_object().cloned().unwrap_or_default();
                        if let Some(s) = props.get("session").cloned() {
                            props.insert("first_seen".into(), s.clone());
                            props.insert("last_seen".into(), s);
                        }
                        props.insert("valid".into(), Value::Bool(true));
                        g.push_rel(from, to, &e.rel_type, props);
                    }
                }
                None => g.push_rel(from, to, &e.rel_type, e.props),
            }
        }
        g
    }

    fn push_rel(&mut self, from: usize, to: usize, t: &str, props: Props) {
        let i = self.rels.len();
        self.rels.push(Rel {
            from,
            to,
            rel_type: t.to_string(),
            props,
        });
        self.out[from].push(i);
        self.inc[to].push(i);
    }

    pub fn find(&self, label: &str, key: &str) -> Option<usize> {
        self.by_key.get(&(label.to_string(), key.to_string())).copied()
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
        self.find("Person", &crate::graph::resolve::normalise(name))
    }
}
