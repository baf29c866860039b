//! Recall by identity from the knowledge graph: a known user's two-hop
//! subgraph, rendered for the interaction manager's prompt.

use super::backend::{GraphBackend, GraphTarget};
use super::falkor::FalkorStore;
use super::render;
use super::store::StoreError;
use crate::memory::recall::{MemoryRecall, RecallError, Recollection};

/// Others named beside a shared fact ("enjoys painting: also Marco").
const OTHERS_NAMED: usize = 4;

pub struct GraphRecall {
    pub target: GraphTarget,
    pub max_chars: usize,
}

impl GraphRecall {
    /// Recall from `target`: a home's store (a path) or a lab's server.
    pub fn new(target: impl Into<GraphTarget>) -> Self {
        Self {
            target: target.into(),
            max_chars: 900,
        }
    }
}

impl MemoryRecall for GraphRecall {
    fn recall(&self, user: &str) -> Result<Option<Recollection>, RecallError> {
        // Opened per call: a recall happens once a session, and the store may
        // have changed since (another session ended, an operator forgot someone).
        // On a server, only this person's part of the graph is read.
        let opened = match &self.target {
            GraphTarget::Falkor { host, port, graph } => {
                FalkorStore::connect_lazy(host, *port, graph)
                    .and_then(|s| s.around(user, OTHERS_NAMED))
                    .map(|g| g.map(|g| Box::new(g) as Box<dyn GraphBackend>))
            }
            t => t.open().map(Some),
        };
        let store = match opened {
            Ok(Some(s)) => s,
            Ok(None) => return Ok(None),
            // A lab's server that is away leaves the session to go on as
            // with someone not met yet, rather than end it.
            Err(e @ StoreError::Unreachable { .. }) => {
                tracing::warn!("no recall for {user}: {e}");
                return Ok(None);
            }
            Err(e) => return Err(RecallError::Graph(e.to_string())),
        };
        let g = store.graph();
        let Some(p) = g.person(user) else {
            return Ok(None);
        };
        let sessions = g
            .outgoing(p)
            .iter()
            .filter(|&&r| g.rels[r].rel_type == "ATTENDED")
            .count();
        let text = render::subgraph(g, p, OTHERS_NAMED);
        let facts: String = text.chars().take(self.max_chars).collect();
        let level = g
            .outgoing(p)
            .iter()
            .map(|&r| &g.rels[r])
            .find(|r| r.rel_type == "HAS_LEVEL" && r.valid())
            .and_then(|r| {
                g.nodes[r.to]
                    .props
                    .get("level")
                    .and_then(serde_json::Value::as_u64)
            })
            .map(|l| l as u8);
        Ok(Some(Recollection {
            user: g.nodes[p].name().to_string(),
            sessions,
            facts,
            level,
        }))
    }
}
