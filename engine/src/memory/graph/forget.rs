//! Removing a person from the graph: their node, every relationship of
//! theirs, their sessions, and concepts that nobody else is linked to.

use super::model::Graph;
use super::store::ChangeSet;

#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Forgotten {
    pub nodes: usize,
    pub relationships: usize,
    pub sessions: usize,
}

pub fn plan(g: &Graph, person: &str) -> Option<(ChangeSet, Forgotten)> {
    let p = g.person(person)?;
    let mut cs = ChangeSet::default();
    let mut f = Forgotten::default();
    let mut gone = vec![p];
    for &r in g.outgoing(p).iter().chain(g.incoming(p)) {
        let rel = &g.rels[r];
        let other = if rel.from == p { rel.to } else { rel.from };
        let key = (
            g.nodes[rel.from].id,
            rel.rel_type.clone(),
            g.nodes[rel.to].id,
        );
        if !cs.delete_edges.contains(&key) {
            cs.delete_edges.push(key);
        }
        f.relationships += 1;
        // A concept stays while anyone else is linked to it.
        let shared = g
            .incoming(other)
            .iter()
            .chain(g.outgoing(other))
            .any(|&o| g.rels[o].from != p && g.rels[o].to != p);
        if !shared && !gone.contains(&other) {
            if g.nodes[other].label == "Session" {
                f.sessions += 1;
            }
            gone.push(other);
        }
    }
    f.nodes = gone.len();
    cs.delete_nodes = gone.iter().map(|&i| g.nodes[i].id).collect();
    Some((cs, f))
}
