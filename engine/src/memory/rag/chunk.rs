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
}
