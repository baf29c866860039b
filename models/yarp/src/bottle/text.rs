//! The text form: what `yarp write` takes and the text carrier sends.

use super::{Bottle, BottleError, Value, MAX_DEPTH};
use std::fmt::{self, Write as _};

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
