//! Bottles, YARP's message type: a list of ints, floats, strings, vocabs,
//! blobs and nested lists, in the text form (`set all hap`, `(1 2) "two words"
//! [ok]`) and the binary form of the tcp carrier.
//!
//! Both parsers take bytes from the network, so they never panic, never
//! allocate more than the input can hold, and bound nesting (the fuzz target
//! in `models/yarp/fuzz` checks this).

mod binary;
mod text;

pub use binary::{from_binary, to_binary, BinaryReader};
pub use text::{from_text, to_text};

/// Items a Bottle holds. Float32 from the wire widens to `Float`.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Int(i32),
    Int64(i64),
    Float(f64),
    String(String),
    /// Up to four (YARP 3) or eight (vocab64, YARP 4) ASCII characters, `[ok]`.
    Vocab(String),
    Blob(Vec<u8>),
    List(Vec<Value>),
}

pub type Bottle = Vec<Value>;

/// YARP 4.0 renumbered the float tags: float32 10 → ..., float64 10 → 20.
/// Text is the same in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dialect {
    #[default]
    Yarp3,
    Yarp4,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum BottleError {
    #[error("binary bottle ends early at byte {at} (wanted {wanted} more)")]
    Truncated { at: usize, wanted: usize },
    #[error("binary bottle: unknown tag {tag} at byte {at}")]
    BadTag { tag: i32, at: usize },
    #[error("binary bottle: {what} {value} at byte {at} is out of range")]
    BadCount {
        what: &'static str,
        value: i64,
        at: usize,
    },
    #[error("bottle nested deeper than {MAX_DEPTH} lists at byte {at}")]
    TooDeep { at: usize },
    #[error("binary bottle: {extra} bytes after the end")]
    Trailing { extra: usize },
    #[error("text bottle, column {col}: {message}")]
    Text { col: usize, message: String },
}

pub const MAX_DEPTH: usize = 64;

pub(crate) const TAG_INT32: i32 = 1;
pub(crate) const TAG_STRING: i32 = 4;
pub(crate) const TAG_VOCAB32: i32 = 9;
pub(crate) const TAG_BLOB: i32 = 12;
pub(crate) const TAG_INT64: i32 = 17;
pub(crate) const TAG_VOCAB64: i32 = 18;
pub(crate) const TAG_INT8: i32 = 32;
pub(crate) const TAG_INT16: i32 = 64;
pub(crate) const TAG_LIST: i32 = 256;
pub(crate) const TAG_DICT: i32 = 512;

impl Dialect {
    pub(crate) fn float64(self) -> i32 {
        match self {
            Dialect::Yarp3 => 10,
            Dialect::Yarp4 => 20,
        }
    }
    pub(crate) fn float32(self) -> i32 {
        match self {
            Dialect::Yarp3 => 128,
            Dialect::Yarp4 => 10,
        }
    }
}

#[cfg(test)]
#[allow(clippy::approx_constant)] // 3.14 is what the captured bytes hold
mod tests {
    use super::*;

    fn s(x: &str) -> Value {
        Value::String(x.into())
    }

    /// `yarp write` sent this for `hello 42 3.14 (nested list 1 2) "quoted str" [vocb]`
    /// (YARP 3.5, ../shared/reference/yarp.md).
    const CAPTURED: &str = "00 01 00 00 06 00 00 00 04 00 00 00 05 00 00 00 68 65 6c 6c 6f 01 00 00 00 2a 00 00 00 \
        0a 00 00 00 1f 85 eb 51 b8 1e 09 40 00 01 00 00 04 00 00 00 04 00 00 00 06 00 00 00 6e 65 73 74 65 64 \
        04 00 00 00 04 00 00 00 6c 69 73 74 01 00 00 00 01 00 00 00 01 00 00 00 02 00 00 00 \
        04 00 00 00 0a 00 00 00 71 75 6f 74 65 64 20 73 74 72 09 00 00 00 76 6f 63 62";

    fn hex(h: &str) -> Vec<u8> {
        h.split_whitespace()
            .map(|b| u8::from_str_radix(b, 16).unwrap())
            .collect()
    }

    fn sample() -> Bottle {
        vec![
            s("hello"),
            Value::Int(42),
            Value::Float(3.14),
            Value::List(vec![s("nested"), s("list"), Value::Int(1), Value::Int(2)]),
            s("quoted str"),
            Value::Vocab("vocb".into()),
        ]
    }

    #[test]
    fn captured_yarp3_bytes_parse_and_re_encode_exactly() {
        let bytes = hex(CAPTURED);
        let b = from_binary(&bytes, Dialect::Yarp3).unwrap();
        assert_eq!(b, sample());
        assert_eq!(to_binary(&b, Dialect::Yarp3), bytes);
    }

    #[test]
    fn yarp4_floats_use_the_new_tags() {
        let b = vec![Value::Float(0.35)];
        let y4 = to_binary(&b, Dialect::Yarp4);
        assert_eq!(&y4[8..12], &20i32.to_le_bytes());
        assert_eq!(from_binary(&y4, Dialect::Yarp4).unwrap(), b);
        // Read as YARP 3, tag 20 means nothing.
        assert!(matches!(
            from_binary(&y4, Dialect::Yarp3),
            Err(BottleError::BadTag { tag: 20, .. })
        ));
        // A YARP 4 float32 (tag 10) is what YARP 3 calls float64.
        let mut f32b = hex("00 01 00 00 01 00 00 00 0a 00 00 00");
        f32b.extend_from_slice(&1.5f32.to_le_bytes());
        assert_eq!(
            from_binary(&f32b, Dialect::Yarp4).unwrap(),
            vec![Value::Float(1.5)]
        );
    }

    #[test]
    fn homogeneous_lists_and_small_ints() {
        // code 256+1: every item an int32, no per-item tags.
        let b = hex("01 01 00 00 02 00 00 00 07 00 00 00 f9 ff ff ff");
        assert_eq!(
            from_binary(&b, Dialect::Yarp3).unwrap(),
            vec![Value::Int(7), Value::Int(-7)]
        );
        let b = hex("00 01 00 00 02 00 00 00 20 00 00 00 ff 40 00 00 00 fe ff");
        assert_eq!(
            from_binary(&b, Dialect::Yarp3).unwrap(),
            vec![Value::Int(-1), Value::Int(-2)]
        );
    }

    #[test]
    fn a_trailing_nul_in_a_string_is_dropped() {
        let b = hex("00 01 00 00 01 00 00 00 04 00 00 00 03 00 00 00 68 69 00");
        assert_eq!(from_binary(&b, Dialect::Yarp3).unwrap(), vec![s("hi")]);
    }

    #[test]
    fn strings_ending_in_nul_survive_a_round_trip() {
        // Found by the fuzzer: "he\0\0" came back as "he\0".
        let b = vec![s("he\0\0"), Value::Float(5.9e-44)];
        assert_eq!(
            from_binary(&to_binary(&b, Dialect::Yarp3), Dialect::Yarp3).unwrap(),
            b
        );
    }

    #[test]
    fn bad_binary_is_an_error_never_a_panic_or_a_huge_allocation() {
        assert!(matches!(
            from_binary(&hex("00 01 00 00 ff ff ff 7f"), Dialect::Yarp3),
            Err(BottleError::BadCount { .. })
        ));
        assert!(matches!(
            from_binary(
                &hex("00 01 00 00 01 00 00 00 04 00 00 00 ff ff ff 7f"),
                Dialect::Yarp3
            ),
            Err(BottleError::BadCount { .. })
        ));
        assert!(matches!(
            from_binary(&hex("00 01 00"), Dialect::Yarp3),
            Err(BottleError::Truncated { .. })
        ));
        assert!(matches!(
            from_binary(&hex("00 01 00 00 01 00 00 00 63 00 00 00"), Dialect::Yarp3),
            Err(BottleError::BadTag { tag: 99, at: 8 })
        ));
        let mut deep = Vec::new();
        for _ in 0..100 {
            deep.extend(hex("00 01 00 00 01 00 00 00"));
        }
        assert!(matches!(
            from_binary(&deep, Dialect::Yarp3),
            Err(BottleError::TooDeep { .. }) | Err(BottleError::BadCount { .. })
        ));
    }

    #[test]
    fn text_round_trips() {
        let line = r#"hello 42 3.14 (nested list 1 2) "quoted str" [vocb]"#;
        assert_eq!(from_text(line).unwrap(), sample());
        assert_eq!(to_text(&sample()), line);
        let ctpq = "ctpq time 1.5 off 0 pos (-30.0 20.0 0.0 45.0)";
        assert_eq!(to_text(&from_text(ctpq).unwrap()), ctpq);
        let q = vec![s("Breathe in, and \"raise\" your arms"), Value::Int(-1)];
        assert_eq!(from_text(&to_text(&q)).unwrap(), q);
        // YARP's full-precision floats read as numbers.
        assert_eq!(
            from_text("0.349999999999999977796").unwrap(),
            vec![Value::Float(0.35)]
        );
        assert_eq!(
            from_text("{1 2 255} 0x10 5000000000").unwrap(),
            vec![
                Value::Blob(vec![1, 2, 255]),
                Value::Int(16),
                Value::Int64(5_000_000_000)
            ]
        );
    }

    #[test]
    fn words_that_would_read_back_differently_are_quoted() {
        for w in ["", "12", "two words", "-3", "inf", "(x", "a\"b", "1e5"] {
            let b = vec![s(w)];
            assert_eq!(from_text(&to_text(&b)).unwrap(), b, "{w:?}");
        }
    }

    #[test]
    fn bad_text_names_the_column() {
        assert_eq!(
            from_text("set (all hap").unwrap_err().to_string(),
            "text bottle, column 13: missing ')'"
        );
        assert!(from_text("\"open").is_err());
        assert!(from_text("a ) b").is_err());
        assert!(from_text("{1 300}").is_err());
    }
}
