//! The one seam between the engine and where its graph lives. Everything the
//! engine does with the graph (ingest, identity recall, forget, exports,
//! schema checks, Cypher questions) reads the graph as the engine's model
//! ([`Graph`]) and writes it as change sets, so a second backend needs only
//! these few operations: the embedded store (one home, one process) and a
//! FalkorDB server (one memory for a lab's robots).

use super::cypher::{self, CypherError, QueryOpts, QueryResult};
use super::falkor::FalkorStore;
use super::model::Graph;
use super::store::{ChangeSet, GraphStore, StoreError};
use std::path::{Path, PathBuf};

/// The environment variable `--graph` sets: every process a command starts
/// (the speech child, a study's sessions) reads the same graph.
pub const GRAPH_ENV: &str = "TUTOR_GRAPH";

pub trait GraphBackend: Send {
    /// Where the graph lives, as a person would write it (`--graph`).
    fn location(&self) -> String;

    /// The graph as read when the backend was opened or last refreshed, with
    /// this process's own writes since.
    fn graph(&self) -> &Graph;

    /// Read the graph again: another process may have written it since.
    fn refresh(&mut self) -> Result<(), StoreError>;

    /// Apply `cs` as one unit: all of it or, on an error, none of it.
    fn apply(&mut self, cs: &ChangeSet) -> Result<(), StoreError>;

    /// Record that `person` was forgotten now (`at`: a session id made now, UTC
    /// time), for the other processes sharing this graph: their copies of
    /// the person's older sessions go when they next ingest. The embedded
    /// store is one home's, whose forget removes everything at once.
    fn mark_forgotten(&mut self, _person: &str, _at: &str) -> Result<(), StoreError> {
        Ok(())
    }

    /// When `person` was last forgotten by a process sharing this graph.
    fn forgotten_at(&self, _person: &str) -> Result<Option<String>, StoreError> {
        Ok(None)
    }

    /// A read-only openCypher query. The default runs the engine's executor
    /// on [`GraphBackend::graph`]; a server runs it itself.
    fn query(&self, src: &str, opts: &QueryOpts) -> Result<QueryResult, CypherError> {
        cypher::query(self.graph(), src, opts)
    }
}

impl GraphBackend for GraphStore {
    fn location(&self) -> String {
        match self.path() {
            Some(p) => p.display().to_string(),
            None => "(in memory)".into(),
        }
    }

    fn graph(&self) -> &Graph {
        GraphStore::graph(self)
    }

    fn refresh(&mut self) -> Result<(), StoreError> {
        match self.path().map(Path::to_path_buf) {
            Some(p) => {
                *self = GraphStore::open(&p)?;
                Ok(())
            }
            None => Ok(()),
        }
    }

    fn apply(&mut self, cs: &ChangeSet) -> Result<(), StoreError> {
        GraphStore::apply(self, cs)
    }
}

/// Where a home's graph lives.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum GraphTarget {
    /// The embedded store's files.
    Embedded(PathBuf),
    /// A FalkorDB server and the graph's name there.
    Falkor {
        host: String,
        port: u16,
        graph: String,
    },
}

#[derive(Debug, Clone, thiserror::Error, PartialEq, Eq)]
#[error("graph location {given:?}: {why}; write `embedded` or falkordb://HOST:PORT/GRAPH (GRAPH: letters, digits, _ and -)")]
pub struct BadTarget {
    pub given: String,
    pub why: String,
}

impl GraphTarget {
    /// `embedded`, or `falkordb://HOST[:PORT][/GRAPH]` (port 6379 and graph
    /// `tutor` when left out).
    pub fn parse(s: &str, home: &Path) -> Result<Self, BadTarget> {
        let bad = |why: &str| BadTarget {
            given: s.to_string(),
            why: why.to_string(),
        };
        let t = s.trim();
        if t.is_empty() || t == "embedded" {
            return Ok(GraphTarget::Embedded(super::super::graph_path(home)));
        }
        let rest = t
            .strip_prefix("falkordb://")
            .or_else(|| t.strip_prefix("falkor://"))
            .ok_or_else(|| bad("unknown scheme"))?;
        let (authority, graph) = match rest.split_once('/') {
            Some((a, g)) => (a, g.trim_end_matches('/')),
            None => (rest, ""),
        };
        let graph = if graph.is_empty() { "tutor" } else { graph };
        if !graph
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        {
            return Err(bad(
                "the graph name has characters other than letters, digits, _ and -",
            ));
        }
        let (host, port) = match authority.rsplit_once(':') {
            Some((h, p)) => (
                h,
                p.parse::<u16>()
                    .ok()
                    .filter(|&p| p > 0)
                    .ok_or_else(|| bad("the port is not a number from 1 to 65535"))?,
            ),
            None => (authority, 6379),
        };
        if host.is_empty() || host.contains(['@', '?', '#', ' ']) {
            return Err(bad("no host (or a user, query or space in it)"));
        }
        Ok(GraphTarget::Falkor {
            host: host.to_string(),
            port,
            graph: graph.to_string(),
        })
    }

    /// The home's graph: `TUTOR_GRAPH` when set (what `--graph` sets),
    /// else the embedded store under the home.
    pub fn for_home(home: &Path) -> Result<Self, BadTarget> {
        match std::env::var(GRAPH_ENV) {
            Ok(s) => GraphTarget::parse(&s, home),
            Err(_) => Ok(GraphTarget::Embedded(super::super::graph_path(home))),
        }
    }

    pub fn is_embedded(&self) -> bool {
        matches!(self, GraphTarget::Embedded(_))
    }

    pub fn open(&self) -> Result<Box<dyn GraphBackend>, StoreError> {
        Ok(match self {
            GraphTarget::Embedded(p) => Box::new(GraphStore::open(p)?),
            GraphTarget::Falkor { host, port, graph } => {
                Box::new(FalkorStore::connect(host, *port, graph)?)
            }
        })
    }
}

impl From<PathBuf> for GraphTarget {
    fn from(p: PathBuf) -> Self {
        GraphTarget::Embedded(p)
    }
}

impl std::fmt::Display for GraphTarget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GraphTarget::Embedded(p) => write!(f, "{}", p.display()),
            GraphTarget::Falkor { host, port, graph } => {
                write!(f, "falkordb://{host}:{port}/{graph}")
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_parse_and_bad_ones_say_why() {
        let h = Path::new("/h");
        assert_eq!(
            GraphTarget::parse("embedded", h).unwrap(),
            GraphTarget::Embedded(PathBuf::from("/h/graph/graph.kg"))
        );
        assert_eq!(
            GraphTarget::parse("falkordb://10.0.0.5:6380/lab", h).unwrap(),
            GraphTarget::Falkor {
                host: "10.0.0.5".into(),
                port: 6380,
                graph: "lab".into()
            }
        );
        assert_eq!(
            GraphTarget::parse("falkordb://robots", h)
                .unwrap()
                .to_string(),
            "falkordb://robots:6379/tutor"
        );
        for bad in [
            "redis://x:1/g",
            "falkordb://x:0/g",
            "falkordb://x:99999/g",
            "falkordb://:1/g",
            "falkordb://x:1/g h",
            "falkordb://u@x:1/g",
        ] {
            let e = GraphTarget::parse(bad, h).unwrap_err().to_string();
            assert!(e.contains("falkordb://HOST:PORT/GRAPH"), "{bad}: {e}");
        }
    }
}
