//! Bottles, YARP's message type: a list of ints, floats, strings, vocabs,
//! blobs and nested lists, in the text form (`set all hap`, `(1 2) "two words"
//! [ok]`) and the binary form of the tcp carrier.
//!
//! Both parsers take bytes from the network, so they never panic, never
//! allocate more than the input can hold, and bound nesting (the fuzz target
//! in `models/yarp/fuzz` checks this).

use std::fmt::{self, Write as _};
use std::io::Read;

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

const TAG_INT32: i32 = 1;
const TAG_STRING: i32 = 4;
const TAG_VOCAB32: i32 = 9;
const TAG_BLOB: i32 = 12;
const TAG_INT64: i32 = 17;
const TAG_VOCAB64: i32 = 18;
const TAG_INT8: i32 = 32;
const TAG_INT16: i32 = 64;
const TAG_LIST: i32 = 256;
const TAG_DICT: i32 = 512;

impl Dialect {
    fn float64(self) -> i32 {
        match self {
            Dialect::Yarp3 => 10,
            Dialect::Yarp4 => 20,
        }
    }
    fn float32(self) -> i32 {
        match self {
            Dialect::Yarp3 => 128,
            Dialect::Yarp4 => 10,
        }
    }
}

// ---------------------------------------------------------------- text

/// A word that can go unquoted: it must read back as the same string.
fn bare(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|c| c.is_ascii_graphic() && !b"()[]{}\"\\".contains(&c))
        && number(s).is_none()
}

fn write_value(out: &mut String, v: &Value) {
    match v {
        Value::Int(i) => write!(out, "{i}").unwrap(),
        Value::Int64(i) => write!(out, "{i}").unwrap(),
        Value::Float(f) => {
            if f.is_finite() && f.fract() == 0.0 && f.abs() < 1e15 {
                write!(out, "{f:.1}").unwrap()
            } else if f.is_finite() && f.fract() == 0.0 {
                write!(out, "{f:e}").unwrap()
            } else {
                write!(out, "{f}").unwrap()
            }
        }
        Value::String(s) if bare(s) => out.push_str(s),
        Value::String(s) => {
            out.push('"');
            for c in s.chars() {
                match c {
                    '"' => out.push_str("\\\""),
                    '\\' => out.push_str("\\\\"),
                    '\n' => out.push_str("\\n"),
                    '\r' => out.push_str("\\r"),
                    '\t' => out.push_str("\\t"),
                    '\0' => out.push_str("\\0"),
                    c => out.push(c),
                }
            }
            out.push('"');
        }
        Value::Vocab(s) => write!(out, "[{s}]").unwrap(),
        Value::Blob(b) => {
            out.push('{');
            for (i, x) in b.iter().enumerate() {
                if i > 0 {
                    out.push(' ');
                }
                write!(out, "{x}").unwrap();
            }
            out.push('}');
        }
        Value::List(items) => {
            out.push('(');
            write_items(out, items);
            out.push(')');
        }
    }
}

fn write_items(out: &mut String, items: &[Value]) {
    for (i, v) in items.iter().enumerate() {
        if i > 0 {
            out.push(' ');
        }
        write_value(out, v);
    }
}

/// The text form, as `yarp write` takes it.
pub fn to_text(b: &[Value]) -> String {
    let mut s = String::new();
    write_items(&mut s, b);
    s
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = String::new();
        write_value(&mut s, self);
        f.write_str(&s)
    }
}

struct TextParser<'a> {
    s: &'a [u8],
    i: usize,
}

impl TextParser<'_> {
    fn err(&self, message: impl Into<String>) -> BottleError {
        BottleError::Text {
            col: self.i + 1,
            message: message.into(),
        }
    }

    fn skip_space(&mut self) {
        while self.i < self.s.len() && (self.s[self.i] as char).is_ascii_whitespace() {
            self.i += 1;
        }
    }

    fn items(&mut self, close: Option<u8>, depth: usize) -> Result<Vec<Value>, BottleError> {
        if depth > MAX_DEPTH {
            return Err(BottleError::TooDeep { at: self.i });
        }
        let mut out = Vec::new();
        loop {
            self.skip_space();
            let Some(&c) = self.s.get(self.i) else {
                return match close {
                    Some(c) => Err(self.err(format!("missing '{}'", c as char))),
                    None => Ok(out),
                };
            };
            if Some(c) == close {
                self.i += 1;
                return Ok(out);
            }
            out.push(match c {
                b'(' => {
                    self.i += 1;
                    Value::List(self.items(Some(b')'), depth + 1)?)
                }
                b')' | b']' | b'}' => return Err(self.err(format!("unexpected '{}'", c as char))),
                b'[' => {
                    self.i += 1;
                    let start = self.i;
                    while self.i < self.s.len() && self.s[self.i] != b']' {
                        self.i += 1;
                    }
                    if self.i >= self.s.len() {
                        return Err(self.err("missing ']'"));
                    }
                    let v = String::from_utf8_lossy(&self.s[start..self.i]).into_owned();
                    self.i += 1;
                    Value::Vocab(v)
                }
                b'{' => {
                    self.i += 1;
                    let mut blob = Vec::new();
                    loop {
                        self.skip_space();
                        match self.s.get(self.i) {
                            Some(b'}') => {
                                self.i += 1;
                                break;
                            }
                            None => return Err(self.err("missing '}'")),
                            _ => {
                                let w = self.word();
                                let n: u8 = w.parse().map_err(|_| {
                                    self.err(format!("blob byte {w:?} is not 0-255"))
                                })?;
                                blob.push(n);
                            }
                        }
                    }
                    Value::Blob(blob)
                }
                b'"' => {
                    self.i += 1;
                    Value::String(self.quoted()?)
                }
                _ => {
                    let w = self.word();
                    number(&w).unwrap_or(Value::String(w))
                }
            });
        }
    }

    fn word(&mut self) -> String {
        let start = self.i;
        while self.i < self.s.len() {
            let c = self.s[self.i];
            if (c as char).is_ascii_whitespace() || b"()[]{}\"".contains(&c) {
                break;
            }
            self.i += 1;
        }
        String::from_utf8_lossy(&self.s[start..self.i]).into_owned()
    }

    fn quoted(&mut self) -> Result<String, BottleError> {
        let mut out = Vec::new();
        loop {
            let Some(&c) = self.s.get(self.i) else {
                return Err(self.err("missing closing '\"'"));
            };
            self.i += 1;
            match c {
                b'"' => return Ok(String::from_utf8_lossy(&out).into_owned()),
                b'\\' => {
                    let Some(&e) = self.s.get(self.i) else {
                        return Err(self.err("a '\\' ends the text"));
                    };
                    self.i += 1;
                    out.push(match e {
                        b'n' => b'\n',
                        b'r' => b'\r',
                        b't' => b'\t',
                        b'0' => 0,
                        other => other,
                    });
                }
                c => out.push(c),
            }
        }
    }
}

fn number(w: &str) -> Option<Value> {
    let int = |v: i64| i32::try_from(v).map(Value::Int).unwrap_or(Value::Int64(v));
    if let Some(hex) = w.strip_prefix("0x").or_else(|| w.strip_prefix("0X")) {
        return i64::from_str_radix(hex, 16).ok().map(int);
    }
    let first = w.as_bytes().first()?;
    if !(first.is_ascii_digit() || matches!(first, b'-' | b'+' | b'.')) {
        return None;
    }
    if let Ok(v) = w.parse::<i64>() {
        return Some(int(v));
    }
    w.parse::<f64>().ok().map(Value::Float)
}

/// Parse one line of text-form Bottle.
pub fn from_text(text: &str) -> Result<Bottle, BottleError> {
    let mut p = TextParser {
        s: text.as_bytes(),
        i: 0,
    };
    p.items(None, 0)
}

// ---------------------------------------------------------------- binary

fn put_i32(out: &mut Vec<u8>, v: i32) {
    out.extend_from_slice(&v.to_le_bytes());
}

fn tag_of(v: &Value, d: Dialect) -> i32 {
    match v {
        Value::Int(_) => TAG_INT32,
        Value::Int64(_) => TAG_INT64,
        Value::Float(_) => d.float64(),
        Value::String(_) => TAG_STRING,
        Value::Vocab(s) if s.chars().count() > 4 => TAG_VOCAB64,
        Value::Vocab(_) => TAG_VOCAB32,
        Value::Blob(_) => TAG_BLOB,
        Value::List(_) => TAG_LIST,
    }
}

fn put_body(out: &mut Vec<u8>, v: &Value, d: Dialect) {
    match v {
        Value::Int(i) => put_i32(out, *i),
        Value::Int64(i) => out.extend_from_slice(&i.to_le_bytes()),
        Value::Float(f) => out.extend_from_slice(&f.to_le_bytes()),
        Value::String(s) => {
            // Readers drop one trailing NUL (old senders added one), so a
            // string that really ends in NUL gets one more.
            let extra = s.ends_with('\0') as usize;
            put_i32(out, (s.len() + extra) as i32);
            out.extend_from_slice(s.as_bytes());
            if extra == 1 {
                out.push(0);
            }
        }
        Value::Vocab(s) => {
            // One byte a character (Latin-1), as the reader maps them.
            let n = if s.chars().count() > 4 { 8 } else { 4 };
            let mut b = [0u8; 8];
            for (i, c) in s.chars().take(n).enumerate() {
                b[i] = u8::try_from(c as u32).unwrap_or(b'?');
            }
            out.extend_from_slice(&b[..n]);
        }
        Value::Blob(b) => {
            put_i32(out, b.len() as i32);
            out.extend_from_slice(b);
        }
        Value::List(items) => put_list(out, items, d),
    }
}

/// Lists are always written mixed (code 256, a tag before each item): every
/// YARP reader takes that, and it is what `yarp write` sent.
fn put_list(out: &mut Vec<u8>, items: &[Value], d: Dialect) {
    put_i32(out, TAG_LIST);
    put_i32(out, items.len() as i32);
    for v in items {
        let tag = tag_of(v, d);
        if tag != TAG_LIST {
            put_i32(out, tag);
        }
        put_body(out, v, d);
    }
}

/// The binary form of the tcp carrier.
pub fn to_binary(b: &[Value], d: Dialect) -> Vec<u8> {
    let mut out = Vec::new();
    put_list(&mut out, b, d);
    out
}

/// Reads a binary Bottle from a stream (an rpc reply is not framed, so it is
/// parsed as it arrives). Counts are checked against `limit` before anything
/// is allocated.
pub struct BinaryReader<R> {
    r: R,
    at: usize,
    limit: usize,
    dialect: Dialect,
}

impl<R: Read> BinaryReader<R> {
    pub fn new(r: R, dialect: Dialect, limit: usize) -> Self {
        Self {
            r,
            at: 0,
            limit,
            dialect,
        }
    }

    pub fn consumed(&self) -> usize {
        self.at
    }

    fn bytes<const N: usize>(&mut self) -> Result<[u8; N], BottleError> {
        let mut b = [0u8; N];
        self.fill(&mut b)?;
        Ok(b)
    }

    fn fill(&mut self, b: &mut [u8]) -> Result<(), BottleError> {
        let mut got = 0;
        while got < b.len() {
            match self.r.read(&mut b[got..]) {
                Ok(0) | Err(_) => {
                    return Err(BottleError::Truncated {
                        at: self.at + got,
                        wanted: b.len() - got,
                    })
                }
                Ok(n) => got += n,
            }
        }
        self.at += b.len();
        Ok(())
    }

    fn i32(&mut self) -> Result<i32, BottleError> {
        Ok(i32::from_le_bytes(self.bytes::<4>()?))
    }

    fn count(&mut self, what: &'static str, min_item: usize) -> Result<usize, BottleError> {
        let at = self.at;
        let n = self.i32()?;
        let left = self.limit.saturating_sub(self.at);
        if n < 0 || (n as usize).saturating_mul(min_item) > left {
            return Err(BottleError::BadCount {
                what,
                value: n as i64,
                at,
            });
        }
        Ok(n as usize)
    }

    fn raw(&mut self, what: &'static str) -> Result<Vec<u8>, BottleError> {
        let n = self.count(what, 1)?;
        let mut v = vec![0u8; n];
        self.fill(&mut v)?;
        Ok(v)
    }

    fn vocab(&mut self, n: usize) -> Result<Value, BottleError> {
        let mut b = [0u8; 8];
        self.fill(&mut b[..n])?;
        let s: String = b[..n]
            .iter()
            .take_while(|&&c| c != 0)
            .map(|&c| c as char)
            .collect();
        Ok(Value::Vocab(s))
    }

    fn item(&mut self, tag: i32, at: usize, depth: usize) -> Result<Value, BottleError> {
        let d = self.dialect;
        Ok(match tag {
            TAG_INT32 => Value::Int(self.i32()?),
            TAG_INT8 => Value::Int(self.bytes::<1>()?[0] as i8 as i32),
            TAG_INT16 => Value::Int(i16::from_le_bytes(self.bytes::<2>()?) as i32),
            TAG_INT64 => Value::Int64(i64::from_le_bytes(self.bytes::<8>()?)),
            TAG_VOCAB32 => self.vocab(4)?,
            TAG_VOCAB64 => self.vocab(8)?,
            TAG_STRING => {
                let mut b = self.raw("string length")?;
                // YARP 3 keeps a NUL it was sent; older senders always sent one.
                if b.last() == Some(&0) {
                    b.pop();
                }
                Value::String(String::from_utf8_lossy(&b).into_owned())
            }
            TAG_BLOB => Value::Blob(self.raw("blob length")?),
            t if t == d.float64() => Value::Float(f64::from_le_bytes(self.bytes::<8>()?)),
            t if t == d.float32() => Value::Float(f32::from_le_bytes(self.bytes::<4>()?) as f64),
            t if t & TAG_LIST != 0 && t & TAG_DICT == 0 => {
                Value::List(self.list_body(t, at, depth + 1)?)
            }
            tag => return Err(BottleError::BadTag { tag, at }),
        })
    }

    fn list_body(&mut self, code: i32, at: usize, depth: usize) -> Result<Vec<Value>, BottleError> {
        if depth > MAX_DEPTH {
            return Err(BottleError::TooDeep { at });
        }
        let n = self.count("list length", 1)?;
        let each = code & !TAG_LIST;
        let mut items = Vec::with_capacity(n.min(1024));
        for _ in 0..n {
            let at = self.at;
            let tag = if each == 0 { self.i32()? } else { each };
            items.push(self.item(tag, at, depth)?);
        }
        Ok(items)
    }

    /// One whole Bottle.
    pub fn read_bottle(&mut self) -> Result<Bottle, BottleError> {
        let at = self.at;
        let code = self.i32()?;
        if code & TAG_LIST == 0 || code & TAG_DICT != 0 {
            return Err(BottleError::BadTag { tag: code, at });
        }
        self.list_body(code, at, 0)
    }
}

/// Parse a whole binary Bottle; bytes after it are an error.
pub fn from_binary(bytes: &[u8], d: Dialect) -> Result<Bottle, BottleError> {
    let mut r = BinaryReader::new(bytes, d, bytes.len());
    let b = r.read_bottle()?;
    let extra = bytes.len() - r.consumed();
    if extra > 0 {
        return Err(BottleError::Trailing { extra });
    }
    Ok(b)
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
