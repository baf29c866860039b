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

/// A name `forget` refuses before touching anything: it would match more
/// than one person (the empty name is every anonymous session), or it looks
/// like a pattern or a path, which forget never treats as one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("refusing to forget {name:?}: {why}; give the person's name as the tutor knows it (letters and digits, at least one)")]
pub struct BadName {
    pub name: String,
    pub why: String,
}

/// Refuses an empty or whitespace-only name, one without a letter or digit,
/// one with a control character, a wildcard (`*`, `?`, `%`), `..`, or a path
/// separator, and `unknown` (the folder of sessions whose person never said
/// their name).
pub fn check_name(name: &str) -> Result<(), BadName> {
    let bad = |why: String| {
        Err(BadName {
            name: name.to_string(),
            why,
        })
    };
    if name.trim().is_empty() {
        return bad("the name is empty".into());
    }
    if let Some(c) = name.chars().find(|c| c.is_control()) {
        return bad(format!("it holds a control character (U+{:04X})", c as u32));
    }
    if let Some(c) = name.chars().find(|c| matches!(c, '*' | '?' | '%')) {
        return bad(format!(
            "{c:?} looks like a wildcard, and names are matched whole"
        ));
    }
    if name.contains("..") {
        return bad("\"..\" is a path, not a name".into());
    }
    if let Some(c) = name.chars().find(|c| matches!(c, '/' | '\\')) {
        return bad(format!("{c:?} is a path separator"));
    }
    if !name.chars().any(char::is_alphanumeric) {
        return bad("it has no letter or digit".into());
    }
    if crate::memory::dataset::user_dir_name(name) == "unknown" {
        return bad("\"unknown\" holds the sessions of everyone who never said their name".into());
    }
    Ok(())
}

/// What removing `person` takes; `None` when no such person is in the
/// graph, or the name is one [`check_name`] refuses.
pub fn plan(g: &Graph, person: &str) -> Option<(ChangeSet, Forgotten)> {
    check_name(person).ok()?;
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
