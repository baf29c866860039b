//! Mutations of one input, AFL-style "havoc": a few random edits stacked,
//! so most children stay close to a seed (and reach deep into the parser)
//! while some wander far. No dependency: a run is reproduced by its seed.

/// SplitMix64: the same seed gives the same mutations, so a run can be
/// repeated exactly.
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `0..n` (0 when `n` is 0, so callers need no guard).
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }

    /// True one time in `n`.
    pub fn one_in(&mut self, n: usize) -> bool {
        self.below(n) == 0
    }
}

/// Bytes that sit on parser boundaries: delimiters, quotes, escapes and the
/// edges of signed and unsigned ranges.
const INTERESTING: &[u8] = &[
    0, 1, 0x7f, 0x80, 0xff, b'"', b'\'', b'\\', b'{', b'}', b'[', b']', b'(', b')', b',', b':',
    b'=', b'\n', b'\r', b'\t', b' ', b'#', b'-', b'.', b'0', b'9', b'e',
];

/// A random range of `len` bytes: (start, end), never empty unless `len` is.
fn range(rng: &mut Rng, len: usize) -> (usize, usize) {
    let a = rng.below(len);
    // Short ranges most of the time: a token, not half the file.
    let max = if rng.one_in(4) {
        len - a
    } else {
        (len - a).min(16)
    };
    (a, a + 1 + rng.below(max.max(1)))
}

/// How often a duplicated range is repeated: usually a few times, sometimes
/// thousands, which turns `[` or `(` into nesting far past any depth limit.
fn repeats(rng: &mut Rng) -> usize {
    match rng.below(8) {
        0 => 256 + rng.below(4096),
        1 => 32 + rng.below(256),
        _ => 1 + rng.below(8),
    }
}

/// Replace `input` with a mutated version of itself; `corpus` is for
/// splicing, `dict` holds the target's tokens. The result is cut at
/// `max_len`.
pub fn mutate(
    rng: &mut Rng,
    input: &mut Vec<u8>,
    corpus: &[Vec<u8>],
    dict: &[&[u8]],
    max_len: usize,
) {
    let most = if rng.one_in(4) { 16 } else { 4 };
    let edits = 1 + rng.below(most);
    for _ in 0..edits {
        edit(rng, input, corpus, dict);
        input.truncate(max_len);
    }
}

fn edit(rng: &mut Rng, input: &mut Vec<u8>, corpus: &[Vec<u8>], dict: &[&[u8]]) {
    let len = input.len();
    match rng.below(12) {
        // Flip one bit.
        0 if len > 0 => {
            let i = rng.below(len);
            input[i] ^= 1 << rng.below(8);
        }
        // Overwrite a byte with a boundary or a random value.
        1 if len > 0 => {
            let i = rng.below(len);
            input[i] = if rng.one_in(2) {
                INTERESTING[rng.below(INTERESTING.len())]
            } else {
                rng.next() as u8
            };
        }
        // Insert a few bytes.
        2 => {
            let at = rng.below(len + 1);
            let n = 1 + rng.below(4);
            for _ in 0..n {
                let b = if rng.one_in(2) {
                    INTERESTING[rng.below(INTERESTING.len())]
                } else {
                    rng.next() as u8
                };
                input.insert(at, b);
            }
        }
        // Delete one byte.
        3 if len > 0 => {
            input.remove(rng.below(len));
        }
        // Delete a range.
        4 if len > 1 => {
            let (a, b) = range(rng, len);
            input.drain(a..b);
        }
        // Duplicate a range in place, possibly many times.
        5 if len > 0 => {
            let (a, b) = range(rng, len);
            let piece = input[a..b].to_vec();
            let n = repeats(rng);
            let mut grown = Vec::with_capacity(len + piece.len() * n);
            grown.extend_from_slice(&input[..b]);
            for _ in 0..n {
                grown.extend_from_slice(&piece);
            }
            grown.extend_from_slice(&input[b..]);
            *input = grown;
        }
        // Insert a dictionary token (the way to reach keywords and numbers
        // a byte flip never spells).
        6 | 7 if !dict.is_empty() => {
            let tok = dict[rng.below(dict.len())];
            let at = rng.below(len + 1);
            input.splice(at..at, tok.iter().copied());
        }
        // Overwrite with a dictionary token.
        8 if !dict.is_empty() && len > 0 => {
            let tok = dict[rng.below(dict.len())];
            let at = rng.below(len);
            let end = (at + tok.len()).min(len);
            input.splice(at..end, tok.iter().copied());
        }
        // Splice: this input's start with another entry's end.
        9 if !corpus.is_empty() => {
            let other = &corpus[rng.below(corpus.len())];
            let cut = rng.below(len + 1);
            let from = rng.below(other.len() + 1);
            input.truncate(cut);
            input.extend_from_slice(&other[from..]);
        }
        // Truncate.
        10 if len > 0 => {
            input.truncate(rng.below(len));
        }
        // Copy a range over another place in the same input.
        11 if len > 1 => {
            let (a, b) = range(rng, len);
            let piece = input[a..b].to_vec();
            let at = rng.below(len);
            input.splice(at..at, piece);
        }
        // The chosen edit did not apply (an empty input): grow it instead.
        _ => input.push(INTERESTING[rng.below(INTERESTING.len())]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mutations_are_reproducible_and_bounded() {
        let run = |seed| {
            let mut rng = Rng(seed);
            let mut x = b"MATCH (p:Person) RETURN p.name".to_vec();
            let corpus = vec![b"RETURN 1".to_vec()];
            let dict: &[&[u8]] = &[b"WHERE ", b"["];
            let mut all = Vec::new();
            for _ in 0..2000 {
                mutate(&mut rng, &mut x, &corpus, dict, 4096);
                assert!(x.len() <= 4096);
                all.push(x.clone());
            }
            all
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }
}
