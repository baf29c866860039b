//! Character chunks with overlap, cut at whitespace where possible, as the
//! paper's baseline did (500 characters, 50 overlap).

pub fn split(text: &str, size: usize, overlap: usize) -> Vec<String> {
    let chars: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut start = 0;
    while start < chars.len() {
        let mut end = (start + size).min(chars.len());
        if end < chars.len() {
            // Back up to a space, but not by more than a fifth of the chunk.
            if let Some(sp) = (start + size * 4 / 5..end)
                .rev()
                .find(|&i| chars[i].is_whitespace())
            {
                end = sp;
            }
        }
        let piece: String = chars[start..end].iter().collect();
        if !piece.trim().is_empty() {
            out.push(piece.trim().to_string());
        }
        if end == chars.len() {
            break;
        }
        let next = end.saturating_sub(overlap);
        start = if next > start { next } else { end };
    }
    out
}

/// A document joined back from its chunks in order: each chunk starts with
/// the end of the one before (cut at any character, trimmed), so the longest
/// end of the text so far that opens the next chunk is laid over it once.
/// Chunks that share less than a few characters are joined by a line break.
pub fn join<S: AsRef<str>>(chunks: &[S]) -> String {
    let mut out = String::new();
    for c in chunks {
        let c = c.as_ref();
        if out.is_empty() {
            out.push_str(c);
            continue;
        }
        let most = c.len().min(out.len());
        let shared = (8..=most)
            .rev()
            .find(|&l| c.is_char_boundary(l) && out.ends_with(&c[..l]));
        match shared {
            Some(l) => out.push_str(&c[l..]),
            None => {
                out.push('\n');
                out.push_str(c);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_overlap_and_respect_the_size() {
        let text: String = (0..300).map(|i| format!("w{i} ")).collect();
        let c = split(&text, 500, 50);
        assert!(c.len() >= 3);
        assert!(c.iter().all(|p| p.chars().count() <= 500));
        // The start of each chunk repeats the end of the one before.
        for w in c.windows(2) {
            let head: String = w[1].split(' ').next().unwrap().to_string();
            assert!(w[0].contains(&head), "{head} not in previous chunk");
        }
        assert_eq!(split("short", 500, 50), vec!["short".to_string()]);
        assert!(split("   ", 500, 50).is_empty());
    }

    #[test]
    fn chunks_join_back_into_their_text() {
        let text: String = (0..120)
            .map(|i| format!("{i}) Field número {i}: «valore {i}».\n\n"))
            .collect();
        let c = split(&text, 500, 50);
        assert!(c.len() >= 4);
        assert_eq!(join(&c), text.trim());
        assert_eq!(join(&["one two", "three"]), "one two\nthree");
        assert_eq!(join::<&str>(&[]), "");
    }
}
