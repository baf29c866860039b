//! Word error rate: the speech tests' and benchmark's measure.

/// Lower-case words with punctuation dropped; numbers stay as written.
pub fn words(s: &str) -> Vec<String> {
    s.split_whitespace()
        .map(|w| {
            w.chars()
                .filter(|c| c.is_alphanumeric() || *c == '\'')
                .collect::<String>()
                .to_lowercase()
        })
        .filter(|w| !w.is_empty())
        .collect()
}

/// Word-level edit distance (substitutions + deletions + insertions).
pub fn edits(reference: &[String], hypothesis: &[String]) -> usize {
    let mut prev: Vec<usize> = (0..=hypothesis.len()).collect();
    for (i, r) in reference.iter().enumerate() {
        let mut cur = vec![i + 1; hypothesis.len() + 1];
        for (j, h) in hypothesis.iter().enumerate() {
            let sub = prev[j] + usize::from(r != h);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[hypothesis.len()]
}

/// Corpus WER over (reference, hypothesis) pairs: total edits over total
/// reference words.
pub fn wer<'a>(pairs: impl IntoIterator<Item = (&'a str, &'a str)>) -> f64 {
    let (mut e, mut n) = (0, 0);
    for (r, h) in pairs {
        let r = words(r);
        e += edits(&r, &words(h));
        n += r.len();
    }
    if n == 0 {
        0.0
    } else {
        e as f64 / n as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_edits() {
        assert_eq!(wer([("Raise your arms.", "raise your arms")]), 0.0);
        assert!((wer([("raise your left arm", "raise the arm now")]) - 0.75).abs() < 1e-9);
        assert_eq!(wer([("a b", "")]), 1.0);
    }
}
