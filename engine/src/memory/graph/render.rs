//! The graph as compact text for prompts: one person's facts (recall and
//! naive graph QA on user questions), their two-hop neighbourhood (who shares
//! a sport or a pose), and the whole graph (naive graph QA on population
//! questions).

use super::model::{Graph, Rel};
use serde_json::Value;
use std::collections::BTreeMap;

fn attempt_text(r: &Rel) -> String {
    let ok = r.props.get("success").and_then(Value::as_bool) == Some(true);
    let mut s = if ok {
        "succeeded".to_string()
    } else {
        "failed".to_string()
    };
    if let Some(e) = r.props.get("mean_error").and_then(Value::as_f64) {
        s.push_str(&format!(", mean error {e:.0}°"));
    }
    if let Some(j) = r.props.get("worst_joint").and_then(Value::as_str) {
        s.push_str(&format!(", worst joint {}", j.replace('_', " ")));
    }
    if let Some(t) = r.props.get("time_to_success_s").and_then(Value::as_f64) {
        s.push_str(&format!(", in {t:.0} s"));
    }
    s
}

/// One line per relation type of `person`'s facts.
pub fn person(g: &Graph, person: usize, history: bool) -> String {
    let p = &g.nodes[person];
    let mut groups: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut sessions = 0;
    for &ri in g.outgoing(person) {
        let r = &g.rels[ri];
        if !history && !r.valid() {
            continue;
        }
        let target = &g.nodes[r.to];
        let name = target.name().to_string();
        let (head, item) = match r.rel_type.as_str() {
            "ATTENDED" => {
                sessions += 1;
                continue;
            }
            "PRACTISES" => {
                let current = r.props.get("current").and_then(Value::as_bool) != Some(false);
                let freq = r
                    .props
                    .get("frequency")
                    .and_then(Value::as_str)
                    .map(|f| format!(" ({f})"))
                    .unwrap_or_default();
                let when = if !r.valid() {
                    format!(
                        " [stopped, session {}]",
                        r.props
                            .get("ended_in")
                            .and_then(Value::as_str)
                            .unwrap_or("?")
                    )
                } else {
                    String::new()
                };
                if current {
                    ("sports now".to_string(), format!("{name}{freq}{when}"))
                } else {
                    ("sports in the past".to_string(), name)
                }
            }
            "PERFORMED" => ("poses".to_string(), format!("{name}: {}", attempt_text(r))),
            "RELATED_TO" => {
                let how = r
                    .props
                    .get("relation")
                    .and_then(Value::as_str)
                    .unwrap_or("RELATED_TO");
                (
                    format!(
                        "{} ({}, custom)",
                        how.to_lowercase().replace('_', " "),
                        target.label
                    ),
                    name,
                )
            }
            other => {
                let mut item = name;
                if !r.valid() {
                    item.push_str(" [no longer]");
                }
                (other.to_lowercase().replace('_', " "), item)
            }
        };
        groups.entry(head).or_default().push(item);
    }
    let mut s = format!(
        "{} ({} session{})\n",
        p.name(),
        sessions,
        if sessions == 1 { "" } else { "s" }
    );
    for (head, items) in groups {
        s.push_str(&format!("- {head}: {}\n", items.join("; ")));
    }
    s
}

/// `person`'s facts and, two hops out through shared concepts, who else
/// shares them (both directions, current facts only).
pub fn subgraph(g: &Graph, person: usize, max_others: usize) -> String {
    let mut s = person_line(g, person);
    let mut shared: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut visited = std::collections::HashSet::new();
    for &ri in g.outgoing(person) {
        let r = &g.rels[ri];
        // Poses, levels and languages are shared by whole classes of users:
        // naming them says nothing about this person.
        if !r.valid()
            || matches!(
                r.rel_type.as_str(),
                "ATTENDED" | "GAVE_FEEDBACK" | "SPEAKS" | "HAS_LEVEL" | "PERFORMED"
            )
            || !visited.insert(r.to)
        {
            continue;
        }
        let concept = r.to;
        // Popular concepts (a pose everyone tried) have thousands of links:
        // count them as integers and name only the first few.
        let mut seen = std::collections::HashSet::new();
        let mut others: Vec<&str> = Vec::new();
        for &i in g.incoming(concept) {
            let o = &g.rels[i];
            if o.tid == r.tid
                && o.from != person
                && o.valid()
                && seen.insert(o.from)
                && others.len() < max_others
            {
                others.push(g.nodes[o.from].name());
            }
        }
        if !seen.is_empty() {
            let more = seen.len().saturating_sub(max_others);
            let mut line = others.join(", ");
            if more > 0 {
                line.push_str(&format!(" and {more} more"));
            }
            shared.insert(
                format!(
                    "{} {}",
                    r.rel_type.to_lowercase().replace('_', " "),
                    g.nodes[concept].name()
                ),
                vec![line],
            );
        }
    }
    if !shared.is_empty() {
        s.push_str("Shared with others:\n");
        for (k, v) in shared {
            s.push_str(&format!("- {k}: also {}\n", v.join(", ")));
        }
    }
    s
}

fn person_line(g: &Graph, p: usize) -> String {
    person(g, p, false)
}

/// Every person's facts.
pub fn whole(g: &Graph, history: bool) -> String {
    let mut people: Vec<usize> = g.with_label("Person").to_vec();
    people.sort_by_key(|&i| g.nodes[i].name().to_lowercase());
    people
        .iter()
        .map(|&p| person(g, p, history))
        .collect::<Vec<_>>()
        .join("\n")
}
