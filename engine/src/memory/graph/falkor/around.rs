//! One person's part of the graph, read natively: what identity recall
//! renders (their facts, their level and sessions, and for each thing they
//! have, a few others who have it and how many), without reading the rest
//! of a lab's graph.

use super::{id_from_hex, server_err, to_json, FalkorStore};
use crate::memory::graph::model::{Node, Props, StoredEdge};
use crate::memory::graph::resolve::normalise;
use crate::memory::graph::store::{node_id, ChangeSet, GraphStore, StoreError};
use falkordb::FalkorValue;
use serde_json::{json, Value};

/// Relations render does not list others for (classes of users).
const NOT_SHARED: &str = "['ATTENDED', 'GAVE_FEEDBACK', 'SPEAKS', 'HAS_LEVEL', 'PERFORMED']";

impl FalkorStore {
    /// `person`'s node and relationships, their concepts, and for each
    /// concept up to `named` others linked to it the same way (and
    /// placeholders for the rest, so a renderer counts them); `None` when
    /// nobody of that name is known.
    pub fn around(&self, person: &str, named: usize) -> Result<Option<GraphStore>, StoreError> {
        let err = |e: String| server_err(&self.location, e);
        let key = super::lit(&json!(normalise(person)));
        let own = format!(
            "MATCH (p:Person {{key: {key}}}) OPTIONAL MATCH (p)-[r]->(x) WHERE type(r) <> 'PERFORMED' \
             RETURN properties(p), type(r), properties(r), labels(x)[0], properties(x)"
        );
        let (_, rows, _) = self.rows(false, &own, None, usize::MAX).map_err(err)?;
        let mut cs = ChangeSet::default();
        let node = |label: &str, props: Value| -> Option<Node> {
            let Value::Object(mut props) = props else {
                return None;
            };
            let id = props.remove("id")?.as_str().and_then(id_from_hex)?;
            props.remove("_loose");
            Some(Node {
                id,
                label: label.to_string(),
                props,
            })
        };
        let Some(p) = rows
            .first()
            .and_then(|r| node("Person", r.first().map(to_json)?))
        else {
            return Ok(None);
        };
        let pid = p.id;
        cs.nodes.push(p);
        for r in &rows {
            let (Some(FalkorValue::String(t)), Some(FalkorValue::String(label))) =
                (r.get(1), r.get(3))
            else {
                continue;
            };
            let Some(x) = r.get(4).map(to_json).and_then(|v| node(label, v)) else {
                continue;
            };
            let props = match r.get(2).map(to_json) {
                Some(Value::Object(o)) => o,
                _ => Props::new(),
            };
            cs.edges.push(StoredEdge {
                from: pid,
                to: x.id,
                rel_type: t.clone(),
                props,
            });
            if !cs.nodes.iter().any(|n| n.id == x.id) {
                cs.nodes.push(x);
            }
        }
        // Others, from the graph of current facts.
        let shared = format!(
            "MATCH (p:Person {{key: {key}}})-[r]->(x)<-[o]-(q:Person) \
             WHERE type(o) = type(r) AND q <> p AND NOT type(r) IN {NOT_SHARED} \
             WITH x, type(r) AS t, q ORDER BY id(q) \
             RETURN x.id, t, count(DISTINCT q), collect(DISTINCT [q.id, q.name])[0..{named}]"
        );
        let (_, rows, _) = self.rows(true, &shared, None, usize::MAX).map_err(err)?;
        for r in rows {
            let (Some(FalkorValue::String(x)), Some(FalkorValue::String(t))) =
                (r.first(), r.get(1))
            else {
                continue;
            };
            let Some(xid) = id_from_hex(x) else { continue };
            let total = r.get(2).and_then(FalkorValue::to_i64).unwrap_or(0).max(0) as usize;
            let mut seen = 0;
            let link = |cs: &mut ChangeSet, id: [u8; 16], name: &str| {
                if !cs.nodes.iter().any(|n| n.id == id) {
                    cs.nodes.push(Node {
                        id,
                        label: "Person".into(),
                        props: Props::from_iter([("name".to_string(), json!(name))]),
                    });
                }
                cs.edges.push(StoredEdge {
                    from: id,
                    to: xid,
                    rel_type: t.clone(),
                    props: Props::from_iter([("valid".to_string(), json!(true))]),
                });
            };
            for pair in r.get(3).and_then(FalkorValue::as_vec).into_iter().flatten() {
                let Some([FalkorValue::String(qid), FalkorValue::String(qn)]) =
                    pair.as_vec().map(Vec::as_slice)
                else {
                    continue;
                };
                if let Some(id) = id_from_hex(qid) {
                    link(&mut cs, id, qn);
                    seen += 1;
                }
            }
            for i in seen..total {
                link(
                    &mut cs,
                    node_id("Person", &format!("\u{0}more {x} {t} {i}")),
                    "",
                );
            }
        }
        let mut g = GraphStore::in_memory();
        g.apply(&cs)?;
        Ok(Some(g))
    }
}
