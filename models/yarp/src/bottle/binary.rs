//! The binary form of the tcp carrier.

use super::*;
use std::io::Read;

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
