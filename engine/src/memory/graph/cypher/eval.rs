//! Expression evaluation over one row.

use super::plan::{BinOp, Ex};
use super::value::Val;
use super::CypherError;
use crate::memory::graph::model::Graph;
use crate::memory::graph::resolve::{normalise, singular};
use std::collections::BTreeMap;

pub struct Scope<'a> {
    pub cols: &'a [String],
    pub row: &'a [Val],
    /// Aggregate values of the current group, by slot.
    pub aggs: Option<&'a [Val]>,
}

fn rt(msg: impl Into<String>) -> CypherError {
    CypherError::Runtime(msg.into())
}

/// Integers are 64-bit and never wrap: a wrapped sum would be a wrong answer
/// read as a right one, so overflow is an error naming the operation.
pub(super) fn overflow(what: std::fmt::Arguments) -> CypherError {
    rt(format!("integer overflow in {what} (integers are 64-bit)"))
}

/// Names compare as the store resolves them: case, spacing and English
/// plurals do not matter (`'Swimming'` finds `swimming`).
pub fn loose(s: &str) -> String {
    singular(&normalise(s))
}

fn is_name(e: &Ex) -> bool {
    matches!(e, Ex::Prop(_, k, _) if k == "name")
}

/// Relationships in a graph before property columns pay for building them.
const COLUMNS_FROM: usize = 20_000;

pub fn prop(g: &Graph, base: &Val, key: &str) -> Result<Val, CypherError> {
    Ok(match base {
        Val::Node(n) => g.nodes[*n]
            .props
            .get(key)
            .map(Val::from_json)
            .unwrap_or(Val::Null),
        // Large graphs read relationship properties from columns.
        Val::Rel(r) if g.rels.len() > COLUMNS_FROM => Val::from_json(&g.rel_column(key)[*r]),
        Val::Rel(r) => g.rels[*r]
            .props
            .get(key)
            .map(Val::from_json)
            .unwrap_or(Val::Null),
        Val::Map(m) => m.get(key).cloned().unwrap_or(Val::Null),
        Val::Null => Val::Null,
        other => {
            return Err(rt(format!(
                "cannot read property {key} of {}",
                other.display(g)
            )))
        }
    })
}

fn and3(a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match (a, b) {
        (Some(false), _) | (_, Some(false)) => Some(false),
        (Some(true), Some(true)) => Some(true),
        _ => None,
    }
}

fn or3(a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match (a, b) {
        (Some(true), _) | (_, Some(true)) => Some(true),
        (Some(false), Some(false)) => Some(false),
        _ => None,
    }
}

fn b3(v: Option<bool>) -> Val {
    v.map(Val::Bool).unwrap_or(Val::Null)
}

fn logic(v: &Val, g: &Graph) -> Result<Option<bool>, CypherError> {
    match v {
        Val::Bool(b) => Ok(Some(*b)),
        Val::Null => Ok(None),
        other => Err(rt(format!("{} is not true or false", other.display(g)))),
    }
}

pub fn eval(g: &Graph, e: &Ex, s: &Scope) -> Result<Val, CypherError> {
    Ok(match e {
        Ex::Lit(v) => v.clone(),
        Ex::Var(name, _) => match s.cols.iter().rposition(|c| c == name) {
            Some(i) => s.row[i].clone(),
            None => return Err(rt(format!("variable {name} is not defined"))),
        },
        Ex::Prop(base, key, _) => prop(g, &eval(g, base, s)?, key)?,
        Ex::List(v) => Val::List(v.iter().map(|x| eval(g, x, s)).collect::<Result<_, _>>()?),
        Ex::Map(m) => Val::Map(
            m.iter()
                .map(|(k, x)| Ok((k.clone(), eval(g, x, s)?)))
                .collect::<Result<BTreeMap<_, _>, CypherError>>()?,
        ),
        Ex::Not(x) => b3(logic(&eval(g, x, s)?, g)?.map(|b| !b)),
        Ex::Neg(x) => match eval(g, x, s)? {
            Val::Int(i) => Val::Int(
                i.checked_neg()
                    .ok_or_else(|| overflow(format_args!("-({i})")))?,
            ),
            Val::Float(f) => Val::Float(-f),
            Val::Null => Val::Null,
            other => return Err(rt(format!("cannot negate {}", other.display(g)))),
        },
        Ex::IsNull(x, negated) => Val::Bool((eval(g, x, s)? == Val::Null) != *negated),
        Ex::HasLabel(x, labels) => match eval(g, x, s)? {
            Val::Node(n) => Val::Bool(labels.iter().any(|l| *l == g.nodes[n].label)),
            Val::Rel(r) => Val::Bool(labels.iter().any(|l| *l == g.rels[r].rel_type)),
            Val::Null => Val::Null,
            _ => Val::Bool(false),
        },
        Ex::Bin(op, a, b) => binary(g, *op, a, b, s)?,
        Ex::Func(name, args, _) => {
            let vals = args
                .iter()
                .map(|a| eval(g, a, s))
                .collect::<Result<Vec<_>, _>>()?;
            super::funcs::call(g, name, &vals)?
        }
        Ex::Agg { slot, .. } => match s.aggs {
            Some(a) => a[*slot].clone(),
            None => return Err(rt("aggregate functions belong in RETURN or WITH")),
        },
        Ex::Case {
            operand,
            arms,
            default,
        } => {
            let op = operand.as_ref().map(|o| eval(g, o, s)).transpose()?;
            for (w, t) in arms {
                let wv = eval(g, w, s)?;
                let hit = match &op {
                    Some(o) => o.equals(&wv) == Some(true),
                    None => wv == Val::Bool(true),
                };
                if hit {
                    return eval(g, t, s);
                }
            }
            match default {
                Some(d) => eval(g, d, s)?,
                None => Val::Null,
            }
        }
        Ex::Index(base, idx) => match (eval(g, base, s)?, eval(g, idx, s)?) {
            (Val::List(l), Val::Int(i)) => {
                let i = if i < 0 { l.len() as i64 + i } else { i };
                l.get(i as usize).cloned().unwrap_or(Val::Null)
            }
            (b @ (Val::Map(_) | Val::Node(_) | Val::Rel(_)), Val::Str(k)) => prop(g, &b, &k)?,
            (Val::Null, _) | (_, Val::Null) => Val::Null,
            (b, i) => {
                return Err(rt(format!(
                    "cannot index {} with {}",
                    b.display(g),
                    i.display(g)
                )))
            }
        },
        Ex::Comprehension {
            var,
            list,
            pred,
            proj,
        } => {
            let items = match eval(g, list, s)? {
                Val::List(l) => l,
                Val::Null => return Ok(Val::Null),
                other => return Err(rt(format!("{} is not a list", other.display(g)))),
            };
            let mut cols = s.cols.to_vec();
            cols.push(var.clone());
            let mut out = Vec::new();
            for it in items {
                let mut row = s.row.to_vec();
                row.push(it.clone());
                let inner = Scope {
                    cols: &cols,
                    row: &row,
                    aggs: s.aggs,
                };
                if let Some(p) = pred {
                    if eval(g, p, &inner)? != Val::Bool(true) {
                        continue;
                    }
                }
                out.push(match proj {
                    Some(p) => eval(g, p, &inner)?,
                    None => it,
                });
            }
            Val::List(out)
        }
    })
}

fn binary(g: &Graph, op: BinOp, a: &Ex, b: &Ex, s: &Scope) -> Result<Val, CypherError> {
    let names = is_name(a) || is_name(b);
    let av = eval(g, a, s)?;
    match op {
        BinOp::And => {
            let l = logic(&av, g)?;
            if l == Some(false) {
                return Ok(Val::Bool(false));
            }
            return Ok(b3(and3(l, logic(&eval(g, b, s)?, g)?)));
        }
        BinOp::Or => {
            let l = logic(&av, g)?;
            if l == Some(true) {
                return Ok(Val::Bool(true));
            }
            return Ok(b3(or3(l, logic(&eval(g, b, s)?, g)?)));
        }
        _ => {}
    }
    let bv = eval(g, b, s)?;
    let (a, b) = (av, bv);
    Ok(match op {
        BinOp::Xor => b3(match (logic(&a, g)?, logic(&b, g)?) {
            (Some(x), Some(y)) => Some(x != y),
            _ => None,
        }),
        BinOp::Eq | BinOp::Ne => {
            let eq = match (&a, &b) {
                (Val::Str(x), Val::Str(y)) if names => Some(loose(x) == loose(y)),
                _ => a.equals(&b),
            };
            b3(if op == BinOp::Eq { eq } else { eq.map(|e| !e) })
        }
        BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
            let ord = match (&a, &b) {
                (Val::Str(x), Val::Str(y)) => Some(x.cmp(y)),
                (x, y) => match (x.as_f64(), y.as_f64()) {
                    (Some(x), Some(y)) => x.partial_cmp(&y),
                    _ => None,
                },
            };
            b3(ord.map(|o| match op {
                BinOp::Lt => o.is_lt(),
                BinOp::Le => o.is_le(),
                BinOp::Gt => o.is_gt(),
                _ => o.is_ge(),
            }))
        }
        BinOp::In => match b {
            Val::List(l) => {
                let mut found = Some(false);
                for x in &l {
                    let eq = match (&a, x) {
                        (Val::Str(p), Val::Str(q)) if names => Some(loose(p) == loose(q)),
                        _ => a.equals(x),
                    };
                    match eq {
                        Some(true) => return Ok(Val::Bool(true)),
                        None => found = None,
                        _ => {}
                    }
                }
                b3(found)
            }
            Val::Null => Val::Null,
            other => return Err(rt(format!("IN needs a list, not {}", other.display(g)))),
        },
        BinOp::StartsWith | BinOp::EndsWith | BinOp::Contains => match (&a, &b) {
            (Val::Str(x), Val::Str(y)) => {
                let (x, y) = if names {
                    (x.to_lowercase(), y.to_lowercase())
                } else {
                    (x.clone(), y.clone())
                };
                Val::Bool(match op {
                    BinOp::StartsWith => x.starts_with(&y),
                    BinOp::EndsWith => x.ends_with(&y),
                    _ => x.contains(&y),
                })
            }
            _ => Val::Null,
        },
        BinOp::Add => match (a, b) {
            (Val::Null, _) | (_, Val::Null) => Val::Null,
            (x @ Val::Int(_), y @ Val::Int(_)) => arith(g, op, &x, &y)?,
            (Val::Str(x), y) => Val::Str(format!("{x}{}", y.display(g))),
            (x, Val::Str(y)) => Val::Str(format!("{}{y}", x.display(g))),
            (Val::List(mut x), Val::List(y)) => {
                x.extend(y);
                Val::List(x)
            }
            (Val::List(mut x), y) => {
                x.push(y);
                Val::List(x)
            }
            (x, y) => arith(g, op, &x, &y)?,
        },
        _ => match (&a, &b) {
            (Val::Null, _) | (_, Val::Null) => Val::Null,
            (x, y) => arith(g, op, x, y)?,
        },
    })
}

fn arith(g: &Graph, op: BinOp, a: &Val, b: &Val) -> Result<Val, CypherError> {
    if let (&Val::Int(x), &Val::Int(y)) = (a, b) {
        // Integer division by zero stays an error (floats give Infinity or
        // NaN, as in Neo4j); overflow is one too, never a wrapped value.
        let (sym, v) = match op {
            BinOp::Add => ("+", x.checked_add(y)),
            BinOp::Sub => ("-", x.checked_sub(y)),
            BinOp::Mul => ("*", x.checked_mul(y)),
            BinOp::Div | BinOp::Mod if y == 0 => return Err(rt("division by zero")),
            BinOp::Div => ("/", x.checked_div(y)),
            BinOp::Mod => ("%", x.checked_rem(y)),
            _ => return Ok(Val::Float((x as f64).powf(y as f64))),
        };
        return v
            .map(Val::Int)
            .ok_or_else(|| overflow(format_args!("{x} {sym} {y}")));
    }
    let (Some(x), Some(y)) = (a.as_f64(), b.as_f64()) else {
        return Err(rt(format!(
            "cannot compute with {} and {}",
            a.display(g),
            b.display(g)
        )));
    };
    Ok(Val::Float(match op {
        BinOp::Add => x + y,
        BinOp::Sub => x - y,
        BinOp::Mul => x * y,
        BinOp::Div => x / y,
        BinOp::Mod => x % y,
        _ => x.powf(y),
    }))
}
