//! Exports of the whole graph for other tools: Cypher statements for Neo4j,
//! GraphML for Gephi, DOT for Graphviz, and JSON.

use super::model::{Graph, Props};
use serde_json::{json, Value};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Cypher,
    Graphml,
    Dot,
    Json,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "cypher" => Ok(Format::Cypher),
            "graphml" => Ok(Format::Graphml),
            "dot" => Ok(Format::Dot),
            "json" => Ok(Format::Json),
            other => Err(format!(
                "unknown export format {other:?}; formats: cypher, graphml, dot, json"
            )),
        }
    }
}

pub fn export(g: &Graph, f: Format) -> String {
    match f {
        Format::Cypher => cypher(g),
        Format::Graphml => graphml(g),
        Format::Dot => dot(g),
        Format::Json => serde_json::to_string_pretty(&json_value(g)).expect("JSON serialises"),
    }
}

fn cypher_str(s: &str) -> String {
    let mut out = String::from("'");
    for c in s.chars() {
        match c {
            '\'' => out.push_str("\\'"),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('\'');
    out
}

fn cypher_value(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        Value::String(s) => cypher_str(s),
        Value::Array(a) => format!(
            "[{}]",
            a.iter().map(cypher_value).collect::<Vec<_>>().join(", ")
        ),
        // Neo4j has no map properties: store them as JSON text.
        Value::Object(_) => cypher_str(&v.to_string()),
    }
}

fn cypher_map(p: &Props) -> String {
    let items: Vec<String> = p
        .iter()
        .map(|(k, v)| format!("`{}`: {}", k.replace('`', "``"), cypher_value(v)))
        .collect();
    format!("{{{}}}", items.join(", "))
}

/// One CREATE per node and one MATCH ... CREATE per relationship, joined
/// through a temporary `_id` property that the last statement removes.
fn cypher(g: &Graph) -> String {
    let mut s = String::from("// tutor knowledge graph: load with cypher-shell < FILE\n");
    for (i, n) in g.nodes.iter().enumerate() {
        let mut p = n.props.clone();
        p.insert("_id".into(), json!(i));
        s.push_str(&format!("CREATE (:`{}` {});\n", n.label, cypher_map(&p)));
    }
    for r in &g.rels {
        s.push_str(&format!(
            "MATCH (a {{_id: {}}}), (b {{_id: {}}}) CREATE (a)-[:`{}` {}]->(b);\n",
            r.from,
            r.to,
            r.rel_type,
            cypher_map(&r.props)
        ));
    }
    s.push_str("MATCH (n) REMOVE n._id;\n");
    s
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn graphml(g: &Graph) -> String {
    let mut node_keys = std::collections::BTreeSet::new();
    let mut edge_keys = std::collections::BTreeSet::new();
    for n in &g.nodes {
        node_keys.extend(n.props.keys().cloned());
    }
    for r in &g.rels {
        edge_keys.extend(r.props.keys().cloned());
    }
    let mut s = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<graphml xmlns=\"http://graphml.graphdrawing.org/xmlns\">\n");
    s.push_str("  <key id=\"label\" for=\"node\" attr.name=\"label\" attr.type=\"string\"/>\n");
    s.push_str("  <key id=\"type\" for=\"edge\" attr.name=\"type\" attr.type=\"string\"/>\n");
    for k in &node_keys {
        s.push_str(&format!(
            "  <key id=\"n_{0}\" for=\"node\" attr.name=\"{0}\" attr.type=\"string\"/>\n",
            xml(k)
        ));
    }
    for k in &edge_keys {
        s.push_str(&format!(
            "  <key id=\"e_{0}\" for=\"edge\" attr.name=\"{0}\" attr.type=\"string\"/>\n",
            xml(k)
        ));
    }
    s.push_str("  <graph id=\"tutor\" edgedefault=\"directed\">\n");
    for (i, n) in g.nodes.iter().enumerate() {
        s.push_str(&format!(
            "    <node id=\"n{i}\">\n      <data key=\"label\">{}</data>\n",
            xml(&n.label)
        ));
        for (k, v) in &n.props {
            s.push_str(&format!(
                "      <data key=\"n_{}\">{}</data>\n",
                xml(k),
                xml(&scalar(v))
            ));
        }
        s.push_str("    </node>\n");
    }
    for (i, r) in g.rels.iter().enumerate() {
        s.push_str(&format!(
            "    <edge id=\"e{i}\" source=\"n{}\" target=\"n{}\">\n      <data key=\"type\">{}</data>\n",
            r.from,
            r.to,
            xml(&r.rel_type)
        ));
        for (k, v) in &r.props {
            s.push_str(&format!(
                "      <data key=\"e_{}\">{}</data>\n",
                xml(k),
                xml(&scalar(v))
            ));
        }
        s.push_str("    </edge>\n");
    }
    s.push_str("  </graph>\n</graphml>\n");
    s
}

fn dot_str(s: &str) -> String {
    format!(
        "\"{}\"",
        s.replace('\\', "\\\\")
            .replace('"', "\\\"")
            .replace('\n', "\\n")
    )
}

fn dot(g: &Graph) -> String {
    let mut s = String::from("digraph tutor {\n  node [shape=box];\n");
    for (i, n) in g.nodes.iter().enumerate() {
        s.push_str(&format!(
            "  n{i} [label={}];\n",
            dot_str(&format!("{}\n{}", n.label, n.name()))
        ));
    }
    for r in &g.rels {
        let style = if r.valid() { "" } else { ", style=dashed" };
        s.push_str(&format!(
            "  n{} -> n{} [label={}{style}];\n",
            r.from,
            r.to,
            dot_str(&r.rel_type)
        ));
    }
    s.push_str("}\n");
    s
}

pub fn json_value(g: &Graph) -> Value {
    json!({
        "nodes": g.nodes.iter().enumerate().map(|(i, n)| json!({"id": i, "label": n.label, "properties": n.props})).collect::<Vec<_>>(),
        "relationships": g.rels.iter().map(|r| json!({"from": r.from, "to": r.to, "type": r.rel_type, "properties": r.props})).collect::<Vec<_>>(),
    })
}
