//! Grammars for the spans of a reply: the model samples each value under
//! one, so whatever a small model writes parses.

/// A GBNF grammar (llama.cpp dialect) whose start rule is `root`, for one span
/// of a reply, together with the literal that closes the span (a fake model
/// needs it to know where its scripted value stops).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Grammar {
    pub gbnf: String,
    pub end: String,
}

impl Grammar {
    /// Exactly one of `choices`, followed by `end`.
    pub fn one_of(choices: &[&str], end: &str) -> Self {
        let alts: Vec<String> = choices.iter().map(|c| gbnf_literal(c)).collect();
        Grammar {
            gbnf: format!("root ::= ({}) {}\n", alts.join(" | "), gbnf_literal(end)),
            end: end.to_string(),
        }
    }

    /// Free text on one line in Latin script, without double quotes or
    /// backslashes, 1..=max_chars, closed by `end`: a JSON string body that
    /// needs no escaping (small models otherwise drift into other scripts).
    pub fn text(max_chars: usize, end: &str) -> Self {
        Grammar {
            gbnf: format!(
                "root ::= ch ch{{0,{}}} {}\nch ::= [ !#-\\[\\]-~¡-žʼ‘’“”–—…€]\n",
                max_chars.saturating_sub(1),
                gbnf_literal(end)
            ),
            end: end.to_string(),
        }
    }
}

impl Grammar {
    /// A person's name: letters, spaces, apostrophes and hyphens.
    pub fn name(max_chars: usize, end: &str) -> Self {
        Grammar {
            gbnf: format!(
                "root ::= [A-Za-zÀ-ÿ] [A-Za-zÀ-ÿ' -]{{0,{}}} {}\n",
                max_chars.saturating_sub(1),
                gbnf_literal(end)
            ),
            end: end.to_string(),
        }
    }
}

/// A GBNF string literal for `s`.
pub fn gbnf_literal(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            _ => out.push(c),
        }
    }
    out.push('"');
    out
}
