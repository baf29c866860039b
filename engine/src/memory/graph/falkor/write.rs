//! Change sets as Cypher: one statement per graph, its lists as parameters.

use super::{check_ident, hex_id, lit, quote_ident, server_err, storable, FalkorStore};
use crate::memory::graph::cypher;
use crate::memory::graph::model::Props;
use crate::memory::graph::schema::Schema;
use crate::memory::graph::store::{ChangeSet, StoreError};
use serde_json::{json, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

impl FalkorStore {
    fn label_of(&self, cs: &ChangeSet, id: &[u8; 16]) -> Option<String> {
        cs.nodes
            .iter()
            .find(|n| &n.id == id)
            .map(|n| n.label.clone())
            .or_else(|| {
                let g = self.mirror.graph();
                g.index_of(id).map(|i| g.nodes[i].label.clone())
            })
    }

    /// One Cypher statement writing `cs` into one of the two graphs; `now`
    /// drops the facts a session ended.
    pub(super) fn write_query(&self, cs: &ChangeSet, now: bool) -> Result<String, StoreError> {
        let schema = Schema::embedded();
        let mut q = String::new();
        let mut step = 0usize;
        let mut section = |q: &mut String, body: String| {
            if step > 0 {
                q.push(' ');
            }
            q.push_str(&body);
            let _ = write!(q, " WITH count(*) AS _{step}");
            step += 1;
        };
        // Lists go as parameters: FalkorDB plans a query with the same text
        // once, and reads a parameter several times faster than a literal
        // in the query.
        let mut params: Vec<String> = Vec::new();
        fn param(params: &mut Vec<String>, v: Value) -> String {
            let name = format!("p{}", params.len());
            params.push(format!("{name}={}", lit(&v)));
            format!("${name}")
        }
        let node_pat = |var: &str, label: Option<&str>, id: &str| match label {
            Some(l) => format!("({var}:{} {{id: {id}}})", quote_ident(l)),
            None => format!("({var} {{id: {id}}})"),
        };
        // Nodes, by label: a node's name and key only when it is created.
        let mut by_label: BTreeMap<&str, Vec<Value>> = BTreeMap::new();
        for n in &cs.nodes {
            check_ident(&n.label)?;
            let mut create = Props::new();
            let mut set = Props::new();
            for (k, v) in &n.props {
                if k == "name" || k == "key" {
                    create.insert(k.clone(), v.clone());
                } else {
                    set.insert(k.clone(), v.clone());
                }
            }
            if let Some(name) = create.get("name").and_then(Value::as_str) {
                create.insert("_loose".into(), json!(cypher::eval::loose(name)));
            }
            by_label.entry(&n.label).or_default().push(json!({
                "id": hex_id(&n.id), "c": storable(&create), "s": storable(&set),
            }));
        }
        for (label, rows) in by_label {
            section(
                &mut q,
                format!(
                    "UNWIND {} AS n MERGE (x:{} {{id: n.id}}) ON CREATE SET x += n.c SET x += n.s",
                    param(&mut params, Value::Array(rows)),
                    quote_ident(label)
                ),
            );
        }
        // Edges, by their end labels and type.
        type Group = (Option<String>, String, Option<String>);
        let mut merges: BTreeMap<Group, Vec<Value>> = BTreeMap::new();
        let mut attempts: BTreeMap<Group, (Vec<Value>, Vec<Value>)> = BTreeMap::new();
        let mut deletes: BTreeMap<Group, Vec<Value>> = BTreeMap::new();
        for e in &cs.edges {
            check_ident(&e.rel_type)?;
            let g = (
                self.label_of(cs, &e.from),
                e.rel_type.clone(),
                self.label_of(cs, &e.to),
            );
            if g.0.is_none() || g.2.is_none() {
                return Err(StoreError::Indradb(format!(
                    "edge {} between missing nodes",
                    e.rel_type
                )));
            }
            let ends = json!({"a": hex_id(&e.from), "b": hex_id(&e.to)});
            let per_session = schema.relation(&e.rel_type).is_some_and(|d| d.per_session)
                || e.props.contains_key("attempts");
            if per_session {
                let entry = attempts.entry(g).or_default();
                entry.0.push(ends.clone());
                for (i, a) in e.props["attempts"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .enumerate()
                {
                    let mut p = a.as_object().cloned().unwrap_or_default();
                    if let Some(s) = p.get("session").cloned() {
                        p.insert("first_seen".into(), s.clone());
                        p.insert("last_seen".into(), s);
                    }
                    p.insert("valid".into(), json!(true));
                    p.insert("_seq".into(), json!(i));
                    entry
                        .1
                        .push(json!({"a": ends["a"], "b": ends["b"], "p": storable(&p)}));
                }
            } else if now && e.props.get("valid") == Some(&json!(false)) {
                deletes.entry(g).or_default().push(ends);
            } else {
                merges
                    .entry(g)
                    .or_default()
                    .push(json!({"a": ends["a"], "b": ends["b"], "p": storable(&e.props)}));
            }
        }
        for ((fl, t, tl), rows) in merges {
            section(
                &mut q,
                format!(
                    "UNWIND {} AS e MATCH {} MATCH {} MERGE (a)-[r:{}]->(b) SET r += e.p",
                    param(&mut params, Value::Array(rows)),
                    node_pat("a", fl.as_deref(), "e.a"),
                    node_pat("b", tl.as_deref(), "e.b"),
                    quote_ident(&t)
                ),
            );
        }
        for ((fl, t, tl), (pairs, rows)) in attempts {
            section(
                &mut q,
                format!(
                    "UNWIND {} AS e MATCH {}-[r:{}]->{} DELETE r",
                    param(&mut params, Value::Array(pairs)),
                    node_pat("a", fl.as_deref(), "e.a"),
                    quote_ident(&t),
                    node_pat("b", tl.as_deref(), "e.b"),
                ),
            );
            if !rows.is_empty() {
                section(
                    &mut q,
                    format!(
                        "UNWIND {} AS e MATCH {} MATCH {} CREATE (a)-[r:{}]->(b) SET r += e.p",
                        param(&mut params, Value::Array(rows)),
                        node_pat("a", fl.as_deref(), "e.a"),
                        node_pat("b", tl.as_deref(), "e.b"),
                        quote_ident(&t)
                    ),
                );
            }
        }
        for (a, t, b) in &cs.delete_edges {
            check_ident(t)?;
            let g = (self.label_of(cs, a), t.clone(), self.label_of(cs, b));
            deletes
                .entry(g)
                .or_default()
                .push(json!({"a": hex_id(a), "b": hex_id(b)}));
        }
        for ((fl, t, tl), rows) in deletes {
            section(
                &mut q,
                format!(
                    "UNWIND {} AS e MATCH {}-[r:{}]->{} DELETE r",
                    param(&mut params, Value::Array(rows)),
                    node_pat("a", fl.as_deref(), "e.a"),
                    quote_ident(&t),
                    node_pat("b", tl.as_deref(), "e.b"),
                ),
            );
        }
        // A person or a session goes with whatever is still linked to it (a
        // forgotten person must be gone); a concept only when nobody is
        // linked to it any more, so a robot that links someone to it at the
        // same moment keeps it.
        let mut gone: BTreeMap<(Option<String>, bool), Vec<Value>> = BTreeMap::new();
        for id in &cs.delete_nodes {
            let label = self.label_of(cs, id);
            let whole = matches!(label.as_deref(), Some("Person" | "Session"));
            gone.entry((label, whole)).or_default().push(hex_id(id));
        }
        for ((label, whole), ids) in gone {
            let pat = node_pat("n", label.as_deref(), "i");
            section(
                &mut q,
                if whole {
                    format!(
                        "UNWIND {} AS i MATCH {pat} DETACH DELETE n",
                        param(&mut params, Value::Array(ids))
                    )
                } else {
                    format!(
                        "UNWIND {} AS i MATCH {pat} WHERE NOT (n)--() DELETE n",
                        param(&mut params, Value::Array(ids))
                    )
                },
            );
        }
        // A statement may not end on WITH.
        q.push_str(" RETURN 0");
        Ok(format!("CYPHER {} {q}", params.join(" ")))
    }

    /// An index on `id` for every label a change set writes, on both graphs.
    pub(super) fn ensure_indexes(&mut self, cs: &ChangeSet) -> Result<(), StoreError> {
        let labels: BTreeSet<String> = cs
            .nodes
            .iter()
            .map(|n| n.label.clone())
            .filter(|l| !self.indexed.contains(l))
            .collect();
        if labels.is_empty() {
            return Ok(());
        }
        let mut w = self.writer.lock().unwrap_or_else(|e| e.into_inner());
        for l in &labels {
            check_ident(l)?;
            for g in [self.name.clone(), self.now_name()] {
                let r: redis::RedisResult<redis::Value> = redis::cmd("GRAPH.QUERY")
                    .arg(&g)
                    .arg(format!("CREATE INDEX FOR (n:{}) ON (n.id)", quote_ident(l)))
                    .query(&mut *w);
                match r {
                    Ok(_) => {}
                    Err(e) if e.to_string().contains("already indexed") => {}
                    Err(e) => return Err(server_err(&self.location, e)),
                }
            }
        }
        drop(w);
        self.indexed.extend(labels);
        Ok(())
    }
}
