//! Cypher values during execution, and their JSON form in results.

use crate::memory::graph::model::Graph;
use serde_json::{json, Value};
use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::fmt::Write;

#[derive(Debug, Clone, PartialEq)]
pub enum Val {
    Null,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    List(Vec<Val>),
    Map(BTreeMap<String, Val>),
    Node(usize),
    Rel(usize),
}

impl Val {
    pub fn from_json(v: &Value) -> Val {
        match v {
            Value::Null => Val::Null,
            Value::Bool(b) => Val::Bool(*b),
            Value::Number(n) => match n.as_i64() {
                Some(i) => Val::Int(i),
                None => Val::Float(n.as_f64().unwrap_or(f64::NAN)),
            },
            Value::String(s) => Val::Str(s.clone()),
            Value::Array(a) => Val::List(a.iter().map(Val::from_json).collect()),
            Value::Object(o) => Val::Map(
                o.iter()
                    .map(|(k, v)| (k.clone(), Val::from_json(v)))
                    .collect(),
            ),
        }
    }

    /// The JSON form of a result cell: a node is its properties with its
    /// label under `_label`, a relationship its properties with `_type`.
    pub fn to_json(&self, g: &Graph) -> Value {
        match self {
            Val::Null => Value::Null,
            Val::Bool(b) => json!(b),
            Val::Int(i) => json!(i),
            Val::Float(f) => {
                if f.is_finite() {
                    json!((f * 1e6).round() / 1e6)
                } else {
                    Value::Null
                }
            }
            Val::Str(s) => json!(s),
            Val::List(l) => Value::Array(l.iter().map(|v| v.to_json(g)).collect()),
            Val::Map(m) => {
                Value::Object(m.iter().map(|(k, v)| (k.clone(), v.to_json(g))).collect())
            }
            Val::Node(n) => {
                let node = &g.nodes[*n];
                let mut o = node.props.clone();
                o.remove("key");
                o.insert("_label".into(), json!(node.label));
                Value::Object(o)
            }
            Val::Rel(r) => {
                let rel = &g.rels[*r];
                let mut o = rel.props.clone();
                o.insert("_type".into(), json!(rel.rel_type));
                o.insert("_from".into(), json!(g.nodes[rel.from].name()));
                o.insert("_to".into(), json!(g.nodes[rel.to].name()));
                Value::Object(o)
            }
        }
    }

    /// Text for tables and prompts.
    pub fn display(&self, g: &Graph) -> String {
        match self {
            Val::Null => "null".into(),
            Val::Str(s) => s.clone(),
            Val::Node(n) => format!("({}:{})", g.nodes[*n].name(), g.nodes[*n].label),
            Val::Rel(r) => format!("[:{}]", g.rels[*r].rel_type),
            Val::List(l) => format!(
                "[{}]",
                l.iter()
                    .map(|v| v.display(g))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            other => other.to_json(g).to_string(),
        }
    }

    pub fn truthy(&self) -> Option<bool> {
        match self {
            Val::Bool(b) => Some(*b),
            _ => None,
        }
    }

    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Val::Int(i) => Some(*i as f64),
            Val::Float(f) => Some(*f),
            _ => None,
        }
    }

    fn rank(&self) -> u8 {
        match self {
            Val::Map(_) => 0,
            Val::Node(_) => 1,
            Val::Rel(_) => 2,
            Val::List(_) => 3,
            Val::Str(_) => 4,
            Val::Bool(_) => 5,
            Val::Int(_) | Val::Float(_) => 6,
            Val::Null => 7,
        }
    }

    /// Cypher's ORDER BY order: nulls last, numbers compared as numbers.
    pub fn order(&self, other: &Val) -> Ordering {
        match (self, other) {
            (Val::Str(a), Val::Str(b)) => a.cmp(b),
            (Val::Bool(a), Val::Bool(b)) => a.cmp(b),
            (a, b) if a.as_f64().is_some() && b.as_f64().is_some() => {
                a.as_f64().unwrap().total_cmp(&b.as_f64().unwrap())
            }
            (Val::List(a), Val::List(b)) => {
                for (x, y) in a.iter().zip(b) {
                    let o = x.order(y);
                    if o != Ordering::Equal {
                        return o;
                    }
                }
                a.len().cmp(&b.len())
            }
            (Val::Node(a), Val::Node(b)) | (Val::Rel(a), Val::Rel(b)) => a.cmp(b),
            (a, b) => a.rank().cmp(&b.rank()),
        }
    }

    /// A key for grouping and DISTINCT: equal values, equal keys.
    pub fn group_key(&self, out: &mut String) {
        match self {
            Val::Null => out.push('N'),
            Val::Bool(b) => out.push(if *b { 'T' } else { 'F' }),
            // 1 and 1.0 are the same group.
            Val::Int(i) => {
                let _ = write!(out, "n{i}");
            }
            Val::Float(f) if f.fract() == 0.0 && f.abs() < 9e15 => {
                let _ = write!(out, "n{}", *f as i64);
            }
            Val::Float(f) => {
                let _ = write!(out, "n{f}");
            }
            Val::Str(s) => {
                out.push('s');
                out.push_str(&s.len().to_string());
                out.push(':');
                out.push_str(s);
            }
            Val::List(l) => {
                out.push('[');
                for v in l {
                    v.group_key(out);
                    out.push(',');
                }
                out.push(']');
            }
            Val::Map(m) => {
                out.push('{');
                for (k, v) in m {
                    out.push_str(k);
                    out.push('=');
                    v.group_key(out);
                    out.push(',');
                }
                out.push('}');
            }
            Val::Node(n) => {
                let _ = write!(out, "v{n}");
            }
            Val::Rel(r) => {
                let _ = write!(out, "e{r}");
            }
        }
    }

    /// Three-valued equality: null when either side is null.
    pub fn equals(&self, other: &Val) -> Option<bool> {
        match (self, other) {
            (Val::Null, _) | (_, Val::Null) => None,
            (a, b) if a.as_f64().is_some() && b.as_f64().is_some() => {
                Some(a.as_f64() == b.as_f64())
            }
            (Val::List(a), Val::List(b)) => {
                if a.len() != b.len() {
                    return Some(false);
                }
                let mut all = Some(true);
                for (x, y) in a.iter().zip(b) {
                    match x.equals(y) {
                        Some(false) => return Some(false),
                        None => all = None,
                        _ => {}
                    }
                }
                all
            }
            (a, b) => Some(a == b),
        }
    }
}
