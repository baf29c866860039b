//! The graph schema, parsed from `data/graph/schema.toml`. Everything that
//! names a label or a relation type goes through here, so a misspelt built-in
//! name is an error at the place it is written, never a new type in the store.

use serde::Deserialize;
use std::collections::BTreeMap;

const EMBEDDED: &str = include_str!("../../../../data/graph/schema.toml");

/// Relation type for concepts the schema does not foresee.
pub const RELATED_TO: &str = "RELATED_TO";
/// Properties every relation carries.
pub const FACT_PROPERTIES: [(&str, PropType); 4] = [
    ("first_seen", PropType::String),
    ("last_seen", PropType::String),
    ("valid", PropType::Bool),
    ("ended_in", PropType::String),
];

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PropType {
    String,
    Int,
    Float,
    Bool,
    Map,
}

impl PropType {
    pub fn as_str(self) -> &'static str {
        match self {
            PropType::String => "string",
            PropType::Int => "int",
            PropType::Float => "float",
            PropType::Bool => "bool",
            PropType::Map => "map",
        }
    }
}

#[derive(Debug, Clone, Deserialize)]
pub struct LabelDef {
    pub name: String,
    pub about: String,
    #[serde(default)]
    pub properties: BTreeMap<String, PropType>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct RelationDef {
    #[serde(rename = "type")]
    pub rel_type: String,
    pub from: String,
    /// A label, or `*` for any (custom) label.
    pub to: String,
    pub about: String,
    #[serde(default)]
    pub one: bool,
    #[serde(default)]
    pub per_session: bool,
    #[serde(default)]
    pub properties: BTreeMap<String, PropType>,
}

#[derive(Debug, Clone, Deserialize)]
pub struct ExtractDef {
    pub field: String,
    pub relation: String,
    #[serde(default)]
    pub set: BTreeMap<String, serde_json::Value>,
    pub item: Vec<String>,
    pub ask: String,
    #[serde(default = "default_items")]
    pub max_items: usize,
    #[serde(default)]
    pub split: bool,
    #[serde(default)]
    pub heading: Option<String>,
}

fn default_items() -> usize {
    4
}

#[derive(Debug, Clone, Deserialize)]
pub struct Schema {
    #[serde(rename = "label")]
    pub labels: Vec<LabelDef>,
    #[serde(rename = "relation")]
    pub relations: Vec<RelationDef>,
    #[serde(rename = "extract")]
    pub extract: Vec<ExtractDef>,
}

#[derive(Debug, thiserror::Error)]
pub enum SchemaError {
    #[error("graph schema: {0}")]
    Parse(#[from] toml::de::Error),
    #[error("graph schema: {0}")]
    Invalid(String),
}

impl Schema {
    pub fn embedded() -> &'static Schema {
        static S: std::sync::OnceLock<Schema> = std::sync::OnceLock::new();
        S.get_or_init(|| Schema::parse(EMBEDDED).expect("the embedded graph schema is valid"))
    }

    pub fn parse(text: &str) -> Result<Schema, SchemaError> {
        let s: Schema = toml::from_str(text)?;
        s.check()?;
        Ok(s)
    }

    fn check(&self) -> Result<(), SchemaError> {
        let bad = |m: String| Err(SchemaError::Invalid(m));
        for r in &self.relations {
            if self.label(&r.from).is_none() {
                return bad(format!(
                    "relation {} comes from unknown label {}",
                    r.rel_type, r.from
                ));
            }
            if r.to != "*" && self.label(&r.to).is_none() {
                return bad(format!(
                    "relation {} goes to unknown label {}",
                    r.rel_type, r.to
                ));
            }
        }
        for e in &self.extract {
            let Some(r) = self.relation(&e.relation) else {
                return bad(format!(
                    "extract field {} names unknown relation {}",
                    e.field, e.relation
                ));
            };
            for k in e.set.keys() {
                if !r.properties.contains_key(k) {
                    return bad(format!(
                        "extract field {} sets unknown property {k}",
                        e.field
                    ));
                }
            }
            if !e.item.iter().any(|i| i == "name") {
                return bad(format!("extract field {} has no name in its item", e.field));
            }
        }
        Ok(())
    }

    pub fn label(&self, name: &str) -> Option<&LabelDef> {
        self.labels.iter().find(|l| l.name == name)
    }

    pub fn relation(&self, t: &str) -> Option<&RelationDef> {
        self.relations.iter().find(|r| r.rel_type == t)
    }

    /// The type of a property on a relation (its own or a fact property).
    pub fn relation_property(&self, t: &str, prop: &str) -> Option<PropType> {
        let r = self.relation(t)?;
        r.properties.get(prop).copied().or_else(|| {
            FACT_PROPERTIES
                .iter()
                .find(|(n, _)| *n == prop)
                .map(|(_, t)| *t)
        })
    }

    /// The built-in label closest to `name` if `name` looks like a misspelling
    /// of it (same letters ignoring case, or at most two edits away).
    pub fn near_label(&self, name: &str) -> Option<&LabelDef> {
        let low = name.to_lowercase();
        self.labels.iter().find(|l| {
            let ll = l.name.to_lowercase();
            ll == low || (low.len() > 3 && edit_distance(&ll, &low) <= 2)
        })
    }

    /// The schema as text for prompts: labels with properties, relations as
    /// patterns.
    pub fn prompt_text(&self) -> String {
        let mut s = String::from("Node labels (every node has name and key):\n");
        for l in &self.labels {
            let extra: Vec<String> = l
                .properties
                .iter()
                .filter(|(k, _)| *k != "name" && *k != "key")
                .map(|(k, t)| format!("{k}: {}", t.as_str()))
                .collect();
            s.push_str(&format!("- {}: {}", l.name, l.about));
            if !extra.is_empty() {
                s.push_str(&format!(" ({})", extra.join(", ")));
            }
            s.push('\n');
        }
        s.push_str("Relationships (every one has first_seen, last_seen, valid):\n");
        for r in &self.relations {
            let to = if r.to == "*" { "AnyLabel" } else { &r.to };
            s.push_str(&format!(
                "- (:{})-[:{}]->(:{to}): {}",
                r.from, r.rel_type, r.about
            ));
            if !r.properties.is_empty() {
                let p: Vec<String> = r
                    .properties
                    .iter()
                    .map(|(k, t)| format!("{k}: {}", t.as_str()))
                    .collect();
                s.push_str(&format!(" ({})", p.join(", ")));
            }
            s.push('\n');
        }
        s
    }

    /// The schema as Markdown, for `tutor graph schema`.
    pub fn markdown(&self) -> String {
        let mut s = String::from("# Knowledge graph schema\n\nGenerated from `data/graph/schema.toml`.\n\n## Labels\n\n| label | about | properties |\n|---|---|---|\n");
        for l in &self.labels {
            let p: Vec<String> = l
                .properties
                .iter()
                .map(|(k, t)| format!("`{k}` {}", t.as_str()))
                .collect();
            s.push_str(&format!(
                "| {} | {} | {} |\n",
                l.name,
                l.about,
                p.join(", ")
            ));
        }
        s.push_str("\n## Relations\n\nEvery relation also has `first_seen`, `last_seen` (session ids), `valid` and `ended_in`.\n\n| pattern | about | properties | notes |\n|---|---|---|---|\n");
        for r in &self.relations {
            let p: Vec<String> = r
                .properties
                .iter()
                .map(|(k, t)| format!("`{k}` {}", t.as_str()))
                .collect();
            let mut notes = Vec::new();
            if r.one {
                notes.push("one current value");
            }
            if r.per_session {
                notes.push("one per session");
            }
            s.push_str(&format!(
                "| (:{})-[:{}]->(:{}) | {} | {} | {} |\n",
                r.from,
                r.rel_type,
                r.to,
                r.about,
                p.join(", "),
                notes.join(", ")
            ));
        }
        s.push_str("\n## Extraction fields\n\n| field | relation | asks for |\n|---|---|---|\n");
        for e in &self.extract {
            s.push_str(&format!("| {} | {} | {} |\n", e.field, e.relation, e.ask));
        }
        s
    }
}

/// Levenshtein distance over characters.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_schema_is_consistent() {
        let s = Schema::embedded();
        assert!(s.label("Person").is_some());
        assert!(s
            .relation("PRACTISES")
            .unwrap()
            .properties
            .contains_key("frequency"));
        assert_eq!(
            s.relation_property("PERFORMED", "success"),
            Some(PropType::Bool)
        );
        assert_eq!(
            s.relation_property("PERFORMED", "valid"),
            Some(PropType::Bool)
        );
        assert_eq!(s.relation_property("PERFORMED", "sucess"), None);
        assert!(s.prompt_text().contains("(:Person)-[:PRACTISES]->(:Sport)"));
        assert!(s.markdown().contains("| WORKS_AS |") || s.markdown().contains("[:WORKS_AS]"));
    }

    #[test]
    fn misspelt_labels_map_to_the_built_in_one() {
        let s = Schema::embedded();
        assert_eq!(s.near_label("sprot").unwrap().name, "Sport");
        assert_eq!(s.near_label("HOBBY").unwrap().name, "Hobby");
        assert!(s.near_label("Pet").is_none());
    }

    #[test]
    fn a_relation_to_an_unknown_label_is_refused() {
        let bad = EMBEDDED.replace("to = \"Sport\"", "to = \"Sprot\"");
        let e = Schema::parse(&bad).unwrap_err().to_string();
        assert!(e.contains("PRACTISES") && e.contains("Sprot"), "{e}");
    }
}
