//! The LLM extractor: reads a summary and fills the schema's extraction
//! fields one at a time on one assistant turn. The field names are forced and
//! each field's items are sampled under a grammar generated from the schema,
//! so the output always parses and can only name relations the schema has.

use super::ingest::{ExtractError, Extractor, Fact};
use super::model::Props;
use super::schema::{ExtractDef, Schema};
use super::sources::SessionDoc;
use crate::llm::{Grammar, LanguageModel, Message, Role, SampleOpts};
use crate::memory::dataset::summary::is_none;
use serde_json::{json, Value};

/// Characters per item: small models loop when given room.
const MAX_CHARS: usize = 40;
/// Logit bias against closing a field's list at once: without it the 0.5B
/// model answers `[]` for every field after the first (measured on the
/// fixture summary: 1 fact at 0, 7 at -2, 12 at -4 with some invented).
const EMPTY_BIAS: f32 = -3.0;

pub struct LlmExtractor<'m> {
    pub llm: &'m mut dyn LanguageModel,
}

/// The grammar for one field's items, after the forced `"field":[`.
pub fn field_grammar(def: &ExtractDef) -> Grammar {
    let item = if def.item.len() == 1 {
        "\"\\\"\" txt \"\\\"\"".to_string()
    } else {
        let parts: Vec<String> = def
            .item
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let lead = if i == 0 { "{" } else { "," };
                let rule = match k.as_str() {
                    "label" => "label",
                    "relation" => "rel",
                    _ => "txt",
                };
                format!("\"{lead}\\\"{k}\\\":\\\"\" {rule} \"\\\"\"")
            })
            .collect();
        format!("{} \"}}\"", parts.join(" "))
    };
    Grammar {
        gbnf: format!(
            "root ::= \"]\" | item (\",\" item){{0,{}}} \"]\"\n\
             item ::= {item}\n\
             txt ::= [a-zA-Z0-9À-ÿ] [a-zA-Z0-9À-ÿ ',.-]{{0,{}}}\n\
             label ::= [A-Z] [a-zA-Z]{{1,20}}\n\
             rel ::= [A-Z] [A-Z_]{{1,20}}\n",
            def.max_items.max(1) - 1,
            MAX_CHARS - 1
        ),
        end: "]".into(),
    }
}

/// The instructions, generated from the schema's extraction fields.
pub fn prompt(schema: &Schema) -> String {
    let mut s = String::from(
        "You read a summary of a yoga session and list facts about the person as JSON. \
         For each field write a JSON list of short items taken from the summary (a few words each, \
         no sentences). Write [] when the summary says nothing for the field. Do not invent.\n\nFields:\n",
    );
    for e in &schema.extract {
        s.push_str(&format!("- {}: {}", e.field, e.ask));
        if e.item.len() > 1 {
            s.push_str(&format!(" (objects with {})", e.item.join(", ")));
        }
        s.push('\n');
    }
    s.push_str(
        "\nExample: for \"Current sports: tennis on Sundays. Hobbies: chess and reading\" write \
         \"current_sports\":[{\"name\":\"tennis\",\"frequency\":\"on Sundays\"}], \"hobbies\":[\"chess\",\"reading\"].\n",
    );
    s
}

/// Turn one field's parsed items into facts.
pub fn facts_of(
    schema: &Schema,
    def: &ExtractDef,
    items: &[Value],
) -> Result<Vec<Fact>, ExtractError> {
    let rel = schema
        .relation(&def.relation)
        .expect("schema checks extraction relations");
    let mut out = Vec::new();
    for it in items {
        let obj = match it {
            Value::String(s) => Props::from_iter([("name".to_string(), json!(s))]),
            Value::Object(o) => o.clone(),
            other => {
                return Err(ExtractError::Malformed {
                    field: def.field.clone(),
                    message: format!("item {other} is neither a string nor an object"),
                })
            }
        };
        let name = obj
            .get("name")
            .and_then(Value::as_str)
            .unwrap_or("")
            .trim()
            .to_string();
        let names = if def.split {
            split_items(&name)
        } else {
            vec![name]
        };
        for name in names {
            if is_none(&name) {
                continue;
            }
            let mut props: Props = def.set.clone().into_iter().collect();
            for (k, v) in &obj {
                if rel.properties.contains_key(k) && v.as_str().is_none_or(|s| !is_none(s)) {
                    props.insert(k.clone(), v.clone());
                }
            }
            let (label, rel_type, custom) = if rel.to == "*" {
                let raw = obj.get("label").and_then(Value::as_str).unwrap_or("Thing");
                match schema.near_label(raw) {
                    // A misspelt or re-invented built-in label is the built-in one,
                    // with the relation the schema gives it.
                    Some(l) => match schema
                        .relations
                        .iter()
                        .find(|r| r.from == "Person" && r.to == l.name)
                    {
                        Some(r) => (l.name.clone(), r.rel_type.clone(), false),
                        None => continue,
                    },
                    // A new label under a built-in relation's verb ("Nurse", WORKS)
                    // is that relation's label.
                    None if builtin_by_verb(schema, &obj).is_some() => {
                        let r = builtin_by_verb(schema, &obj).expect("just checked");
                        (r.to.clone(), r.rel_type.clone(), false)
                    }
                    None => {
                        let relation = obj
                            .get("relation")
                            .and_then(Value::as_str)
                            .unwrap_or("RELATED_TO")
                            .to_uppercase();
                        props.insert("relation".into(), json!(relation));
                        (camel(raw), rel.rel_type.clone(), true)
                    }
                }
            } else {
                (rel.to.clone(), rel.rel_type.clone(), false)
            };
            if label.is_empty() {
                continue;
            }
            out.push(Fact {
                rel_type,
                label,
                name,
                props,
                custom,
            });
        }
    }
    Ok(out)
}

/// "painting and pottery" → painting, pottery; "volleyball at school" →
/// volleyball; "swimming three times a week" → swimming.
pub fn split_items(s: &str) -> Vec<String> {
    const STOP: [&str; 22] = [
        "at", "in", "on", "with", "since", "when", "every", "each", "once", "twice", "three",
        "four", "a", "the", "for", "from", "al", "alla", "ogni", "per", "da", "nel",
    ];
    s.split([',', ';', '/'])
        .flat_map(|p| {
            p.split(" and ")
                .flat_map(|q| q.split(" e "))
                .map(str::to_string)
                .collect::<Vec<_>>()
        })
        .map(|p| {
            let words: Vec<&str> = p.split_whitespace().collect();
            let keep = words
                .iter()
                .enumerate()
                .position(|(i, w)| i > 0 && STOP.contains(&w.to_lowercase().as_str()))
                .unwrap_or(words.len());
            words[..keep].join(" ")
        })
        .filter(|p| !p.trim().is_empty())
        .collect()
}

fn builtin_by_verb<'s>(schema: &'s Schema, obj: &Props) -> Option<&'s super::schema::RelationDef> {
    let verb = obj.get("relation").and_then(Value::as_str)?.to_uppercase();
    if verb.len() < 4 {
        return None;
    }
    schema.relations.iter().find(|r| {
        r.from == "Person" && r.to != "*" && !r.per_session && r.rel_type.starts_with(&verb)
    })
}

/// A label as CamelCase letters only, which indradb and Cypher both accept.
fn camel(s: &str) -> String {
    s.split(|c: char| !c.is_ascii_alphabetic())
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            let first = c.next().expect("non-empty").to_ascii_uppercase();
            format!("{first}{}", c.as_str())
        })
        .collect()
}

impl Extractor for LlmExtractor<'_> {
    fn extract(&mut self, doc: &SessionDoc) -> Result<Vec<Fact>, ExtractError> {
        let schema = Schema::embedded();
        let messages = [
            Message::new(Role::System, prompt(schema)),
            Message::new(Role::User, doc.summary.clone()),
        ];
        self.llm.start(&messages)?;
        let mut facts = Vec::new();
        let lines = crate::memory::dataset::summary::parse(&doc.summary);
        let structured = lines.contains_key("current sports") && lines.contains_key("hobbies");
        for (i, def) in schema.extract.iter().enumerate() {
            let lead = if i == 0 { "{" } else { "," };
            // The summary says "none" for this field: nothing to find. (With
            // the bias against empty lists the model would otherwise invent.)
            let said_none = def
                .heading
                .as_ref()
                .and_then(|h| lines.get(&h.to_lowercase()))
                .is_some_and(|v| v.split(',').all(is_none));
            if said_none {
                self.llm.push(&format!("{lead}\"{}\":[]", def.field))?;
                continue;
            }
            self.llm.push(&format!("{lead}\"{}\":[", def.field))?;
            let mut opts = SampleOpts::greedy(16 * def.max_items as u32);
            opts.prefer.push(("none".to_string(), -2.0));
            // In a summary of tutor's own layout, a field with no line of its
            // own (interests, job) is mostly absent: no push to fill it.
            if !(structured && def.heading.is_none()) {
                opts.prefer.push(("]".to_string(), EMPTY_BIAS));
            }
            let raw = self.llm.sample(&field_grammar(def), &opts, &mut |_| {})?;
            tracing::debug!(field = %def.field, raw = %raw, "extracted");
            let items: Vec<Value> =
                serde_json::from_str(&format!("[{raw}")).map_err(|e| ExtractError::Malformed {
                    field: def.field.clone(),
                    message: format!("{e}: [{raw}"),
                })?;
            facts.extend(facts_of(schema, def, &items)?);
        }
        self.llm.push("}")?;
        Ok(facts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_label_becomes_the_built_in_relation() {
        let s = Schema::embedded();
        let other = s.extract.iter().find(|e| e.field == "other").unwrap();
        let f = facts_of(
            s,
            other,
            &[
                json!({"label": "Sprot", "relation": "PLAYS", "name": "rugby"}),
                json!({"label": "Pet", "relation": "OWNS", "name": "a dog"}),
            ],
        )
        .unwrap();
        assert_eq!(f[0].label, "Sport");
        assert_eq!(f[0].rel_type, "PRACTISES");
        assert!(!f[0].custom);
        assert_eq!(f[1].label, "Pet");
        assert!(f[1].custom);
        assert_eq!(f[1].props["relation"], json!("OWNS"));
    }

    #[test]
    fn field_grammar_names_the_item_keys() {
        let s = Schema::embedded();
        let g = field_grammar(&s.extract[0]);
        assert!(g.gbnf.contains("frequency"), "{}", g.gbnf);
        assert_eq!(g.end, "]");
    }

    #[test]
    fn none_items_are_dropped() {
        let s = Schema::embedded();
        let hobbies = s.extract.iter().find(|e| e.field == "hobbies").unwrap();
        let f = facts_of(s, hobbies, &[json!("none"), json!("pottery")]).unwrap();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].label, "Hobby");
        assert_eq!(f[0].rel_type, "ENJOYS");
    }
}
