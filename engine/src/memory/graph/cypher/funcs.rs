//! Scalar functions.

use super::value::Val;
use super::CypherError;
use crate::memory::graph::model::Graph;

fn rt(msg: impl Into<String>) -> CypherError {
    CypherError::Runtime(msg.into())
}

/// Most elements `range()` may build. Its list is materialised at once and
/// every element may become a row (UNWIND); the largest real use, a range
/// over session numbers or levels, is in the hundreds, and 100,000 values
/// (a few MB) stay well under the executor's row and time limits.
pub const MAX_RANGE_LEN: usize = 100_000;

pub const NAMES: [&str; 34] = [
    "tolower",
    "toupper",
    "lower",
    "upper",
    "trim",
    "ltrim",
    "rtrim",
    "size",
    "length",
    "coalesce",
    "tostring",
    "tointeger",
    "toint",
    "tofloat",
    "round",
    "abs",
    "ceil",
    "floor",
    "sqrt",
    "keys",
    "labels",
    "type",
    "id",
    "head",
    "last",
    "tail",
    "properties",
    "split",
    "replace",
    "substring",
    "left",
    "right",
    "reverse",
    "range",
];

pub fn call(g: &Graph, name: &str, a: &[Val]) -> Result<Val, CypherError> {
    let arg = |i: usize| a.get(i).cloned().unwrap_or(Val::Null);
    let want = |n: usize| {
        if a.len() < n {
            Err(rt(format!("{name} needs {n} argument(s)")))
        } else {
            Ok(())
        }
    };
    if name == "exists" {
        return Ok(Val::Bool(arg(0) != Val::Null));
    }
    if name != "coalesce" && a.first() == Some(&Val::Null) {
        return Ok(Val::Null);
    }
    let s = |v: Val| -> Result<String, CypherError> {
        match v {
            Val::Str(s) => Ok(s),
            other => Err(rt(format!(
                "{name} needs a string, not {}",
                other.display(g)
            ))),
        }
    };
    let int = |v: Val| -> Result<i64, CypherError> {
        match v {
            Val::Int(i) => Ok(i),
            Val::Float(f) => Ok(f as i64),
            other => Err(rt(format!(
                "{name} needs an integer, not {}",
                other.display(g)
            ))),
        }
    };
    let num = |v: Val| -> Result<f64, CypherError> {
        v.as_f64()
            .ok_or_else(|| rt(format!("{name} needs a number")))
    };
    Ok(match name {
        "tolower" | "lower" => {
            want(1)?;
            Val::Str(s(arg(0))?.to_lowercase())
        }
        "toupper" | "upper" => {
            want(1)?;
            Val::Str(s(arg(0))?.to_uppercase())
        }
        "trim" => Val::Str(s(arg(0))?.trim().to_string()),
        "ltrim" => Val::Str(s(arg(0))?.trim_start().to_string()),
        "rtrim" => Val::Str(s(arg(0))?.trim_end().to_string()),
        "size" | "length" => match arg(0) {
            Val::List(l) => Val::Int(l.len() as i64),
            Val::Str(x) => Val::Int(x.chars().count() as i64),
            Val::Map(m) => Val::Int(m.len() as i64),
            other => return Err(rt(format!("{name} of {}", other.display(g)))),
        },
        "coalesce" => a
            .iter()
            .find(|v| **v != Val::Null)
            .cloned()
            .unwrap_or(Val::Null),
        "tostring" => Val::Str(arg(0).display(g)),
        "tointeger" | "toint" => match arg(0) {
            Val::Str(x) => x
                .trim()
                .parse::<f64>()
                .map(|f| Val::Int(f as i64))
                .unwrap_or(Val::Null),
            Val::Bool(b) => Val::Int(b as i64),
            v => Val::Int(int(v)?),
        },
        "tofloat" => match arg(0) {
            Val::Str(x) => x.trim().parse().map(Val::Float).unwrap_or(Val::Null),
            v => Val::Float(num(v)?),
        },
        "round" => {
            let x = num(arg(0))?;
            match a.get(1) {
                Some(p) => {
                    let m = 10f64.powi(int(p.clone())? as i32);
                    Val::Float((x * m).round() / m)
                }
                None => Val::Float(x.round()),
            }
        }
        "abs" => match arg(0) {
            Val::Int(i) => Val::Int(
                i.checked_abs()
                    .ok_or_else(|| super::eval::overflow(format_args!("abs({i})")))?,
            ),
            v => Val::Float(num(v)?.abs()),
        },
        "ceil" => Val::Float(num(arg(0))?.ceil()),
        "floor" => Val::Float(num(arg(0))?.floor()),
        "sqrt" => Val::Float(num(arg(0))?.sqrt()),
        "keys" | "properties" => {
            let m = match arg(0) {
                Val::Node(n) => g.nodes[n]
                    .props
                    .iter()
                    .map(|(k, v)| (k.clone(), Val::from_json(v)))
                    .collect(),
                Val::Rel(r) => g.rels[r]
                    .props
                    .iter()
                    .map(|(k, v)| (k.clone(), Val::from_json(v)))
                    .collect(),
                Val::Map(m) => m,
                other => return Err(rt(format!("{name} of {}", other.display(g)))),
            };
            if name == "keys" {
                Val::List(m.into_keys().map(Val::Str).collect())
            } else {
                Val::Map(m)
            }
        }
        "labels" => match arg(0) {
            Val::Node(n) => Val::List(vec![Val::Str(g.nodes[n].label.clone())]),
            other => return Err(rt(format!("labels of {}", other.display(g)))),
        },
        "type" => match arg(0) {
            Val::Rel(r) => Val::Str(g.rels[r].rel_type.clone()),
            other => return Err(rt(format!("type of {}", other.display(g)))),
        },
        "id" => match arg(0) {
            Val::Node(n) => Val::Int(n as i64),
            Val::Rel(r) => Val::Int(r as i64),
            other => return Err(rt(format!("id of {}", other.display(g)))),
        },
        "head" | "last" | "tail" | "reverse" => match arg(0) {
            Val::List(l) => match name {
                "head" => l.first().cloned().unwrap_or(Val::Null),
                "last" => l.last().cloned().unwrap_or(Val::Null),
                "tail" => Val::List(l.into_iter().skip(1).collect()),
                _ => Val::List(l.into_iter().rev().collect()),
            },
            Val::Str(x) if name == "reverse" => Val::Str(x.chars().rev().collect()),
            other => return Err(rt(format!("{name} of {}", other.display(g)))),
        },
        "split" => {
            want(2)?;
            let sep = s(arg(1))?;
            Val::List(
                s(arg(0))?
                    .split(sep.as_str())
                    .map(|p| Val::Str(p.to_string()))
                    .collect(),
            )
        }
        "replace" => {
            want(3)?;
            Val::Str(s(arg(0))?.replace(&s(arg(1))?, &s(arg(2))?))
        }
        "substring" => {
            want(2)?;
            let x: Vec<char> = s(arg(0))?.chars().collect();
            let start = (int(arg(1))?.max(0) as usize).min(x.len());
            let len = match a.get(2) {
                Some(l) => int(l.clone())?.max(0) as usize,
                None => x.len(),
            };
            Val::Str(x[start..(start + len).min(x.len())].iter().collect())
        }
        "left" | "right" => {
            want(2)?;
            let x: Vec<char> = s(arg(0))?.chars().collect();
            let n = (int(arg(1))?.max(0) as usize).min(x.len());
            Val::Str(if name == "left" {
                x[..n].iter().collect()
            } else {
                x[x.len() - n..].iter().collect()
            })
        }
        "range" => {
            want(2)?;
            let (from, to) = (int(arg(0))?, int(arg(1))?);
            let step = a.get(2).map(|v| int(v.clone())).transpose()?.unwrap_or(1);
            range(from, to, step)?
        }
        other => {
            return Err(rt(format!(
                "unknown function {other}; functions: {}, and count, collect, sum, avg, min, max",
                NAMES.join(", ")
            )))
        }
    })
}

/// `range(from, to, step)`, both ends included. The length is computed in
/// 128 bits so that ends near the limits of i64 neither wrap nor loop.
fn range(from: i64, to: i64, step: i64) -> Result<Val, CypherError> {
    if step == 0 {
        return Err(rt(format!(
            "range({from}, {to}, 0): the step must not be 0"
        )));
    }
    let span = to as i128 - from as i128;
    let len = if span == 0 || (span > 0) == (step > 0) {
        span / step as i128 + 1
    } else {
        0
    };
    if len > MAX_RANGE_LEN as i128 {
        return Err(rt(format!(
            "range({from}, {to}, {step}) would have {len} elements; at most {MAX_RANGE_LEN} are allowed"
        )));
    }
    // Every element lies between the ends, so it fits in i64 even where
    // `k * step` alone would not.
    Ok(Val::List(
        (0..len)
            .map(|k| Val::Int((from as i128 + k * step as i128) as i64))
            .collect(),
    ))
}
