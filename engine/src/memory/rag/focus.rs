//! The lines of the retrieved summaries that bear on the question, for the
//! answering model. Four whole chunks are ~520 tokens of context: on two
//! cores the 0.5B model spent ~4 s evaluating them, and then answered about
//! the first person it read ("The user found the session fun." to a question
//! about balance). The sessions the chunks come from are joined back into
//! their text, cut into lines (a summary's fields; long paragraphs into
//! sentences), and only the lines nearest the question in the embedder's
//! space go to the model, each under the person it is about.

use super::{chunk, Hit, RagError, RagIndex};
use crate::memory::embed::Embedder;

/// Lines kept for the model when the caller does not say.
pub const LINES: usize = 6;
/// Lines longer than this are cut into sentences.
const LONG_LINE: usize = 240;

/// One session's kept lines, in the order the summary says them.
#[derive(Debug, Clone, PartialEq)]
pub struct Focused {
    pub user: String,
    pub session: String,
    pub lines: Vec<String>,
}

impl Focused {
    /// The block the model reads. A summary calls its person "the user":
    /// with four people's lines side by side the model answered "The user
    /// felt pain…", so each line says whom it is about by name.
    pub fn render(&self) -> String {
        let lines: Vec<String> = self.lines.iter().map(|l| by_name(l, &self.user)).collect();
        format!(
            "[{} / session {}]\n{}",
            self.user,
            self.session,
            lines.join("\n")
        )
    }
}

/// `line` with "the user" (any case; Italian "l'utente") as `name`.
fn by_name(line: &str, name: &str) -> String {
    let mut out = String::with_capacity(line.len());
    let mut i = 0;
    'outer: while i < line.len() {
        let before_ok = line[..i]
            .chars()
            .next_back()
            .is_none_or(|c| !c.is_alphanumeric());
        if before_ok {
            for pat in ["the user", "l'utente", "l’utente"] {
                let end = i + pat.len();
                if line.is_char_boundary(end)
                    && line[i..end].eq_ignore_ascii_case(pat)
                    && line[end..]
                        .chars()
                        .next()
                        .is_none_or(|c| !c.is_alphanumeric())
                {
                    out.push_str(name);
                    i = end;
                    continue 'outer;
                }
            }
        }
        let c = line[i..].chars().next().expect("a char at a boundary");
        out.push(c);
        i += c.len_utf8();
    }
    out
}

/// The lines of a summary that can carry a fact: headings ("**User
/// Information:**", a label with nothing after it) and blank lines go, long
/// paragraphs (the narrative layout) are cut at sentence ends.
pub fn lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for raw in text.lines() {
        let l = raw.trim().trim_matches('*').trim();
        if l.is_empty() || l.ends_with(':') {
            continue;
        }
        if l.chars().count() <= LONG_LINE {
            out.push(l.to_string());
            continue;
        }
        let mut start = 0;
        for (i, _) in l.match_indices(['.', '!', '?']) {
            let next = l[i + 1..].chars().next();
            if next.is_some_and(char::is_whitespace) {
                let s = l[start..=i].trim();
                if !s.is_empty() {
                    out.push(s.to_string());
                }
                start = i + 1;
            }
        }
        let rest = l[start..].trim();
        if !rest.is_empty() {
            out.push(rest.to_string());
        }
    }
    out
}

/// The `n` lines of the hits' sessions nearest `question_vec`, grouped by
/// session in the order the hits rank them.
pub fn focus(
    rag: &RagIndex,
    embedder: &mut dyn Embedder,
    question_vec: &[f32],
    hits: &[Hit],
    n: usize,
) -> Result<Vec<Focused>, RagError> {
    let mut sessions: Vec<(String, String)> = Vec::new();
    for h in hits {
        let key = (h.chunk.user.clone(), h.chunk.session.clone());
        if !sessions.contains(&key) {
            sessions.push(key);
        }
    }
    // (session, line) for every line that a retrieved chunk holds, whole or
    // in part: the session's chunks are joined back so that a line cut at a
    // chunk's edge is read whole.
    let mut candidates: Vec<(usize, String)> = Vec::new();
    for (i, (user, session)) in sessions.iter().enumerate() {
        let mut parts: Vec<_> = rag
            .chunks()
            .iter()
            .filter(|c| c.user == *user && c.session == *session)
            .collect();
        parts.sort_by_key(|c| c.id);
        let texts: Vec<&str> = parts.iter().map(|c| c.text.as_str()).collect();
        let retrieved: Vec<&str> = hits
            .iter()
            .filter(|h| h.chunk.user == *user && h.chunk.session == *session)
            .map(|h| h.chunk.text.as_str())
            .collect();
        for l in lines(&chunk::join(&texts)) {
            if retrieved.iter().any(|c| holds_part(c, &l)) {
                candidates.push((i, l));
            }
        }
    }
    if candidates.is_empty() {
        return Ok(Vec::new());
    }
    let texts: Vec<String> = candidates.iter().map(|c| c.1.clone()).collect();
    let vecs = embedder.embed(&texts)?;
    let mut ranked: Vec<(f32, usize)> = vecs
        .iter()
        .enumerate()
        .map(|(i, v)| (v.iter().zip(question_vec).map(|(a, b)| a * b).sum(), i))
        .collect();
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut kept: Vec<usize> = ranked.iter().take(n).map(|r| r.1).collect();
    kept.sort_unstable();
    let mut out: Vec<Focused> = Vec::new();
    for (s, (user, session)) in sessions.iter().enumerate() {
        let mine: Vec<String> = kept
            .iter()
            .filter(|&&i| candidates[i].0 == s)
            .map(|&i| candidates[i].1.clone())
            .collect();
        if !mine.is_empty() {
            out.push(Focused {
                user: user.clone(),
                session: session.clone(),
                lines: mine,
            });
        }
    }
    Ok(out)
}

/// Whether `chunk` holds `line` or one of its ends (its first or last 24
/// characters, or all of a shorter line); the markup `lines` strips is
/// looked for without it.
fn holds_part(chunk: &str, line: &str) -> bool {
    let chars: Vec<char> = line.chars().collect();
    const END: usize = 24;
    if chars.len() <= END {
        return chunk.contains(line);
    }
    let head: String = chars[..END].iter().collect();
    let tail: String = chars[chars.len() - END..].iter().collect();
    chunk.contains(&head) || chunk.contains(&tail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_is_cut_into_its_fact_lines() {
        let text = "**User Information:**\n\n1) User interests and hobbies: Chess.\n\n\
                    **Training Session:**\n\n- Training Level: Beginner\n";
        assert_eq!(
            lines(text),
            vec![
                "1) User interests and hobbies: Chess.",
                "- Training Level: Beginner"
            ]
        );
        let long = format!(
            "{}. Second one? Third, at 3.5 km.",
            "Word ".repeat(60).trim()
        );
        let l = lines(&long);
        assert_eq!(l.len(), 3, "{l:?}");
        assert_eq!(l[1], "Second one?");
        assert_eq!(l[2], "Third, at 3.5 km.");
    }

    #[test]
    fn the_lines_nearest_the_question_come_whole_under_their_person() {
        use crate::memory::graph::sources::doc_from_text;
        use crate::testing::embed::FakeEmbedder;
        let mut emb = FakeEmbedder { dim: 256 };
        let mut rag = RagIndex::in_memory(&emb).unwrap();
        let filler = "The user talked about the weather and the city for a while. ".repeat(6);
        for (user, hobby) in [
            ("Ada Rossi", "knitting scarves"),
            ("Bo Lind", "restoring clocks"),
        ] {
            let text = format!(
                "**User Information:**\n\n1) Notes: {filler}\n\n2) User interests and hobbies: \
                 The user spends weekends {hobby} with friends.\n\n3) More notes: {filler}"
            );
            let doc = doc_from_text(&text, user, "s1").unwrap();
            assert!(rag.add(&doc, &mut emb).unwrap() >= 2, "several chunks");
        }
        let q = "What hobbies do people have on weekends?";
        let qv = emb.embed(&[q.to_string()]).unwrap().remove(0);
        let hits = rag.search(q, &qv, None, 4).unwrap();
        let kept = focus(&rag, &mut emb, &qv, &hits, 2).unwrap();
        let all: Vec<String> = kept.iter().map(Focused::render).collect();
        let all = all.join("\n");
        assert!(
            all.contains("2) User interests and hobbies: Ada Rossi spends weekends knitting scarves with friends."),
            "{all}"
        );
        assert!(
            all.contains("Bo Lind spends weekends restoring clocks"),
            "{all}"
        );
        assert!(!all.contains("weather"), "{all}");
        assert_eq!(kept.iter().map(|f| f.lines.len()).sum::<usize>(), 2);
    }

    #[test]
    fn the_user_is_said_by_name() {
        assert_eq!(
            by_name(
                "Feedback given by the user: The user's wrist hurt; users agree.",
                "Ada Rossi"
            ),
            "Feedback given by Ada Rossi: Ada Rossi's wrist hurt; users agree."
        );
        assert_eq!(
            by_name("L'utente ama lo sci. Città", "Ugo"),
            "Ugo ama lo sci. Città"
        );
        assert_eq!(by_name("the users said", "Ugo"), "the users said");
    }

    #[test]
    fn a_line_cut_at_a_chunk_edge_belongs_to_the_chunk() {
        let line = "5) Difficulties: the right wrist hurt in the ruota pose.";
        assert!(holds_part(
            "…wrist hurt in the ruota pose.\n\n6) Feedback",
            line
        ));
        assert!(holds_part(
            "4) Yoga: never.\n\n5) Difficulties: the right",
            line
        ));
        assert!(!holds_part("4) Yoga: never.", line));
        assert!(holds_part("a short line. more", "a short line."));
    }
}
