//! Cutting a reply into sentences as it streams in, so the first one can be
//! spoken while the rest is still being generated. A sentence ends at `.`,
//! `!`, `?` or `;` followed by a space (so "3.5" stays whole); one that runs
//! past `max_chars` is cut at its last comma or space, because synthesisers
//! fail on very long input (the paper's did).

#[derive(Debug, Clone)]
pub struct Splitter {
    buf: String,
    max_chars: usize,
    /// Cut the first piece at its first clause (`, ` after 3 words), so the
    /// first audio comes sooner; the rest go by whole sentences.
    first_clause: bool,
    emitted: bool,
}

/// The longest sentence handed to a synthesiser by default, in characters.
pub const MAX_CHARS: usize = 200;

impl Default for Splitter {
    fn default() -> Self {
        Self::new(MAX_CHARS)
    }
}

fn clean(s: &str) -> Option<String> {
    let t = s.trim().trim_matches('"').trim();
    (!t.is_empty() && t.chars().any(|c| c.is_alphanumeric())).then(|| t.to_string())
}

impl Splitter {
    pub fn new(max_chars: usize) -> Self {
        Self {
            buf: String::new(),
            max_chars: max_chars.max(20),
            first_clause: false,
            emitted: false,
        }
    }

    pub fn first_clause(mut self, on: bool) -> Self {
        self.first_clause = on;
        self
    }

    /// Where the first clause ends, when it is long enough to stand alone.
    fn clause_cut(&self) -> Option<usize> {
        let i = self.buf.find(", ")?;
        (self.buf[..i].split_whitespace().count() >= 3).then_some(i + 1)
    }

    /// Feed a piece; the sentences it completed.
    pub fn push(&mut self, piece: &str) -> Vec<String> {
        self.buf.push_str(piece);
        let mut out = Vec::new();
        loop {
            let cut = sentence_end(&self.buf);
            let clause = match (self.first_clause && !self.emitted, self.clause_cut()) {
                (true, Some(c)) if cut.is_none_or(|s| c < s) => Some(c),
                _ => None,
            };
            let cut = match clause.or(cut) {
                Some(c) if self.buf[..c].chars().count() <= self.max_chars => c,
                _ if self.buf.chars().count() > self.max_chars => self.long_cut(),
                _ => break,
            };
            let head: String = self.buf.drain(..cut).collect();
            if let Some(h) = clean(&head) {
                self.emitted = true;
                out.push(h);
            }
        }
        out
    }

    /// Where to cut a sentence that is too long: the last comma, else the
    /// last space, within the limit.
    fn long_cut(&self) -> usize {
        let limit = self
            .buf
            .char_indices()
            .nth(self.max_chars)
            .map(|(i, _)| i)
            .unwrap_or(self.buf.len());
        let head = &self.buf[..limit];
        head.rfind(", ")
            .map(|i| i + 1)
            .or_else(|| head.rfind(' '))
            .filter(|&i| i > 0)
            .unwrap_or(limit)
    }

    /// The rest, at the end of the reply.
    pub fn finish(&mut self) -> Vec<String> {
        let mut out = self.push(" ");
        let rest = std::mem::take(&mut self.buf);
        out.extend(clean(&rest));
        out
    }
}

/// Where the first sentence of `text` ends (just after its mark), once the
/// space after the mark shows that it is no "3.5".
pub fn sentence_end(text: &str) -> Option<usize> {
    let b = text.as_bytes();
    (0..b.len().saturating_sub(1))
        .find(|&i| matches!(b[i], b'.' | b'!' | b'?' | b';') && b[i + 1].is_ascii_whitespace())
        .map(|i| i + 1)
}

/// All sentences of a whole text.
pub fn split(text: &str, max_chars: usize) -> Vec<String> {
    let mut s = Splitter::new(max_chars);
    let mut out = s.push(text);
    out.extend(s.finish());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sentence_ends_at_its_mark_once_a_space_follows() {
        assert_eq!(sentence_end("Hold it for 3.5 seconds"), None);
        assert_eq!(sentence_end("Well done! Next"), Some(10));
        assert_eq!(sentence_end("Why? Because"), Some(4));
        assert_eq!(sentence_end("The end."), None, "no space yet: maybe 3.5");
    }

    #[test]
    fn sentences_come_out_as_they_complete() {
        let mut s = Splitter::default();
        assert!(s.push("Hello there").is_empty());
        let mut got = s.push(". Hold it for 3.5");
        assert_eq!(got, ["Hello there."]);
        got.extend(s.push(" seconds! Now"));
        got.extend(s.finish());
        assert_eq!(got, ["Hello there.", "Hold it for 3.5 seconds!", "Now"]);
    }

    #[test]
    fn the_first_clause_can_go_first() {
        let mut s = Splitter::default().first_clause(true);
        let mut got = s.push("Well done Anna, you held it, really. And now, rest.");
        got.extend(s.finish());
        assert_eq!(
            got,
            ["Well done Anna,", "you held it, really.", "And now, rest."]
        );
        let mut s = Splitter::default().first_clause(true);
        // Too short a clause waits for the sentence.
        let mut got = s.push("Yes, good. Next");
        got.extend(s.finish());
        assert_eq!(got, ["Yes, good.", "Next"]);
    }

    #[test]
    fn quotes_and_empty_pieces_are_dropped() {
        assert_eq!(split("\"Great job. \"", 200), ["Great job."]);
        assert!(split(" \" ", 200).is_empty());
    }

    #[test]
    fn long_sentences_are_cut_at_a_comma_or_space() {
        let long = "one, ".repeat(30) + "end.";
        let parts = split(&long, 40);
        assert!(parts.iter().all(|p| p.chars().count() <= 40), "{parts:?}");
        assert_eq!(parts.join(" ").replace(" ,", ","), long.trim());
        let words = "word ".repeat(50);
        assert!(split(&words, 30).iter().all(|p| p.len() <= 30));
        let nospace = "x".repeat(100);
        assert_eq!(split(&nospace, 30).concat(), nospace);
    }
}
