//! Names compared as the embedded executor compares them, on the server.
//!
//! The engine's executor matches a name as the store resolves it: case,
//! plurals, articles and a pose's other names do not matter
//! (`{name: 'giulia'}` finds Giulia, `{name: 'Albero'}` the tree pose). A
//! server compares strings exactly, so before a query goes there its name
//! literals are rewritten to what the store keeps beside each name: a
//! labelled pattern's `{name: 'x'}` becomes `{key: <the key x resolves to>}`,
//! and `n.name = 'x'`, `n.name <> 'x'`, `n.name IN ['x', …]` and an unlabelled
//! `{name: 'x'}` compare `_loose` (the name lowercased and singular). Only
//! tokens are rewritten, never the query's shape: what runs is what the
//! engine validated.

use crate::memory::graph::cypher::eval::loose;
use crate::memory::graph::cypher::exec::resolver;

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Str(String),
    Punct(char),
    Other,
}

/// Tokens and their byte spans; comments and whitespace are dropped.
fn lex(src: &str) -> Vec<(Tok, usize, usize)> {
    let b: Vec<(usize, char)> = src.char_indices().collect();
    let end_of = |i: usize| b.get(i).map(|&(o, _)| o).unwrap_or(src.len());
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let (start, c) = b[i];
        if c.is_whitespace() {
            i += 1;
        } else if c == '/' && b.get(i + 1).map(|x| x.1) == Some('/') {
            while i < b.len() && b[i].1 != '\n' {
                i += 1;
            }
        } else if c == '/' && b.get(i + 1).map(|x| x.1) == Some('*') {
            i += 2;
            while i < b.len() && !(b[i].1 == '*' && b.get(i + 1).map(|x| x.1) == Some('/')) {
                i += 1;
            }
            i += 2;
        } else if c == '\'' || c == '"' {
            let mut s = String::new();
            i += 1;
            while i < b.len() && b[i].1 != c {
                if b[i].1 == '\\' && i + 1 < b.len() {
                    i += 1;
                    s.push(match b[i].1 {
                        'n' => '\n',
                        't' => '\t',
                        'r' => '\r',
                        x => x,
                    });
                } else {
                    s.push(b[i].1);
                }
                i += 1;
            }
            i += 1;
            out.push((Tok::Str(s), start, end_of(i)));
        } else if c == '`' {
            let mut s = String::new();
            i += 1;
            while i < b.len() && b[i].1 != '`' {
                s.push(b[i].1);
                i += 1;
            }
            i += 1;
            out.push((Tok::Ident(s), start, end_of(i)));
        } else if c.is_alphabetic() || c == '_' {
            let mut s = String::new();
            while i < b.len() && (b[i].1.is_alphanumeric() || b[i].1 == '_') {
                s.push(b[i].1);
                i += 1;
            }
            out.push((Tok::Ident(s), start, end_of(i)));
        } else if "(){}[]:.,=<>".contains(c) {
            out.push((Tok::Punct(c), start, end_of(i + 1)));
            i += 1;
        } else {
            out.push((Tok::Other, start, end_of(i + 1)));
            i += 1;
        }
    }
    out
}

fn quoted(s: &str) -> String {
    let mut v = String::new();
    super::literal(&serde_json::Value::String(s.to_string()), &mut v);
    v
}

fn is(t: Option<&(Tok, usize, usize)>, p: char) -> bool {
    matches!(t, Some((Tok::Punct(c), _, _)) if *c == p)
}

/// The label of the node pattern whose property map opens at token `open`,
/// if it has exactly one; `None` when the map is not a node pattern's.
fn pattern_label(toks: &[(Tok, usize, usize)], open: usize) -> Option<Option<String>> {
    let mut labels = Vec::new();
    let mut j = open;
    while j > 0 {
        j -= 1;
        match &toks[j].0 {
            Tok::Punct('(') => {
                return Some(if labels.len() == 1 {
                    labels.pop()
                } else {
                    None
                })
            }
            Tok::Punct(':') => {}
            Tok::Ident(s) => {
                if is(toks.get(j.wrapping_sub(1)), ':') {
                    labels.push(s.clone());
                }
            }
            _ => return None,
        }
    }
    None
}

/// `src` with its name literals rewritten for the server.
pub fn names_for_server(src: &str) -> String {
    let toks = lex(src);
    let mut edits: Vec<(usize, usize, String)> = Vec::new();
    let lit_at = |k: usize| match toks.get(k) {
        Some((Tok::Str(s), a, b)) => Some((s.clone(), *a, *b)),
        _ => None,
    };
    let mut depth_open: Vec<usize> = Vec::new();
    for (i, (t, a, b)) in toks.iter().enumerate() {
        match t {
            Tok::Punct('{') => depth_open.push(i),
            Tok::Punct('}') => {
                depth_open.pop();
            }
            Tok::Ident(n) if n == "name" => {
                let after_dot = i > 0 && is(toks.get(i - 1), '.');
                if after_dot {
                    // n.name = 'x' / <> 'x' / IN ['x', ...]
                    let mut k = i + 1;
                    let op_ok = if is(toks.get(k), '=') {
                        k += 1;
                        true
                    } else if is(toks.get(k), '<') && is(toks.get(k + 1), '>') {
                        k += 2;
                        true
                    } else {
                        false
                    };
                    let mut lits = Vec::new();
                    if op_ok {
                        if let Some(l) = lit_at(k) {
                            lits.push(l);
                        }
                    } else if matches!(toks.get(k), Some((Tok::Ident(w), _, _)) if w.eq_ignore_ascii_case("in"))
                        && is(toks.get(k + 1), '[')
                    {
                        let mut m = k + 2;
                        while let Some(l) = lit_at(m) {
                            lits.push(l);
                            m += 1;
                            if is(toks.get(m), ',') {
                                m += 1;
                            } else {
                                break;
                            }
                        }
                        if !is(toks.get(m), ']') {
                            lits.clear();
                        }
                    }
                    if !lits.is_empty() {
                        edits.push((*a, *b, "_loose".into()));
                        for (s, la, lb) in lits {
                            edits.push((la, lb, quoted(&loose(&s))));
                        }
                    }
                } else if is(toks.get(i + 1), ':') {
                    let (Some(&open), Some((s, la, lb))) = (depth_open.last(), lit_at(i + 2))
                    else {
                        continue;
                    };
                    match pattern_label(&toks, open) {
                        Some(Some(label)) => {
                            edits.push((*a, *b, "key".into()));
                            edits.push((la, lb, quoted(&resolver().key(&label, &s))));
                        }
                        Some(None) => {
                            edits.push((*a, *b, "_loose".into()));
                            edits.push((la, lb, quoted(&loose(&s))));
                        }
                        None => {}
                    }
                }
            }
            _ => {}
        }
    }
    edits.extend(round_with_digits(src, &toks));
    let mut out = src.to_string();
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    for (a, b, s) in edits {
        out.replace_range(a..b, &s);
    }
    out
}

/// `round(x, n)` (the engine's, and Neo4j's) as FalkorDB's one-argument
/// round: `(round((x) * 10^n) / 10^n)`. Only the two ends are edited, so
/// edits inside `x` (names) still apply.
fn round_with_digits(src: &str, toks: &[(Tok, usize, usize)]) -> Vec<(usize, usize, String)> {
    let mut edits = Vec::new();
    for (i, (t, a, _)) in toks.iter().enumerate() {
        if !matches!(t, Tok::Ident(n) if n.eq_ignore_ascii_case("round"))
            || !is(toks.get(i + 1), '(')
        {
            continue;
        }
        let (mut depth, mut comma, mut close) = (0usize, None, None);
        for (k, (tk, _, _)) in toks.iter().enumerate().skip(i + 1) {
            match tk {
                Tok::Punct('(' | '[' | '{') => depth += 1,
                Tok::Punct(')' | ']' | '}') => {
                    depth -= 1;
                    if depth == 0 {
                        close = Some(k);
                        break;
                    }
                }
                Tok::Punct(',') if depth == 1 => {
                    if comma.is_some() {
                        comma = None;
                        close = None;
                        break;
                    }
                    comma = Some(k);
                }
                _ => {}
            }
        }
        let (Some(c), Some(e)) = (comma, close) else {
            continue;
        };
        let digits = src[toks[c].2..toks[e].1].trim();
        let Ok(n) = digits.parse::<u8>() else {
            continue;
        };
        if n > 12 {
            continue;
        }
        let scale = format!("1e{n}");
        // `round(` → `(round((`, `, n)` → `) * 1e{n}) / 1e{n})`.
        edits.push((*a, toks[i + 1].2, "(round((".into()));
        edits.push((toks[c].1, toks[e].2, format!(") * {scale}) / {scale})")));
    }
    edits
}

#[cfg(test)]
mod tests {
    use super::names_for_server as r;

    #[test]
    fn names_become_keys_and_nothing_else_moves() {
        assert_eq!(
            r("MATCH (:Person {name: 'giulia'})-[r:PERFORMED]->(y:YogaPose {name: 'Albero'}) RETURN r"),
            "MATCH (:Person {key: 'giulia'})-[r:PERFORMED]->(y:YogaPose {key: 'tree'}) RETURN r"
        );
        assert_eq!(
            r("MATCH (p)-[:ENJOYS]->(h) WHERE h.name = \"Paintings\" AND p.name IN ['Anna', 'MARCO'] RETURN p.name"),
            "MATCH (p)-[:ENJOYS]->(h) WHERE h._loose = 'painting' AND p._loose IN ['anna', 'marco'] RETURN p.name"
        );
        assert_eq!(
            r("MATCH (n {name: 'The Dogs'}) RETURN {name: 'x'} AS m, n.name AS name"),
            "MATCH (n {_loose: 'the dog'}) RETURN {name: 'x'} AS m, n.name AS name"
        );
        // Strings and comments that look like names stay as written.
        let q = "MATCH (p:Person) // p.name = 'x'\nWHERE p.age > 3 RETURN 'p.name = \\'y\\''";
        assert_eq!(r(q), q);
        assert_eq!(
            r("RETURN round(avg(r.x), 1) AS e, round(2.5) AS f, round(x, y) AS g"),
            "RETURN (round((avg(r.x)) * 1e1) / 1e1) AS e, round(2.5) AS f, round(x, y) AS g"
        );
        assert_eq!(
            r("MATCH (p:Person {name: 'O\\'Brien'}) RETURN p"),
            "MATCH (p:Person {key: 'o\\'brien'}) RETURN p"
        );
    }
}
