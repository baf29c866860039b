//! RETURN and WITH: grouping with aggregates, DISTINCT, ORDER BY (on the
//! projected columns or the variables before them), SKIP and LIMIT.

use super::eval::{eval, Scope};
use super::exec::{row_key, Exec, Table};
use super::plan::*;
use super::value::Val;
use super::CypherError;
use std::collections::HashMap;

impl Exec<'_> {
    pub(super) fn project(&mut self, t: Table, proj: &Projection) -> Result<Table, CypherError> {
        let mut items: Vec<(Ex, String)> = Vec::new();
        if proj.star {
            items.extend(t.cols.iter().map(|c| (Ex::Var(c.clone(), 0), c.clone())));
        }
        items.extend(proj.items.iter().cloned());
        let aggregating =
            items.iter().any(|(e, _)| e.has_agg()) || proj.order.iter().any(|(e, _)| e.has_agg());
        let names: Vec<String> = items.iter().map(|(_, n)| n.clone()).collect();
        // Each output row with the row it came from, for ORDER BY on
        // variables that are not projected.
        let mut out: Vec<(Vec<Val>, Vec<Val>, Vec<Val>)> = Vec::new();
        if !aggregating {
            for r in &t.rows {
                self.tick()?;
                let s = Scope {
                    cols: &t.cols,
                    row: r,
                    aggs: None,
                };
                let vals = items
                    .iter()
                    .map(|(e, _)| eval(self.g, e, &s))
                    .collect::<Result<Vec<_>, _>>()?;
                out.push((vals, r.clone(), Vec::new()));
            }
        } else {
            let mut aggs: Vec<(Agg, bool, Option<Ex>, usize)> = Vec::new();
            let mut collect = |e: &Ex| {
                if let Ex::Agg {
                    func,
                    distinct,
                    arg,
                    slot,
                } = e
                {
                    if !aggs.iter().any(|a| a.3 == *slot) {
                        aggs.push((*func, *distinct, arg.as_deref().cloned(), *slot));
                    }
                }
            };
            for (e, _) in &items {
                e.walk(&mut collect);
            }
            for (e, _) in &proj.order {
                e.walk(&mut collect);
            }
            let n_slots = aggs.iter().map(|a| a.3 + 1).max().unwrap_or(0);
            let keys: Vec<usize> = (0..items.len())
                .filter(|&i| !items[i].0.has_agg())
                .collect();
            let mut groups: Vec<(Vec<usize>, Vec<Val>)> = Vec::new();
            let mut index: HashMap<String, usize> = HashMap::new();
            let mut key = String::new();
            for (ri, r) in t.rows.iter().enumerate() {
                self.tick()?;
                let s = Scope {
                    cols: &t.cols,
                    row: r,
                    aggs: None,
                };
                let kv = keys
                    .iter()
                    .map(|&i| eval(self.g, &items[i].0, &s))
                    .collect::<Result<Vec<_>, _>>()?;
                key.clear();
                for v in &kv {
                    v.group_key(&mut key);
                    key.push('|');
                }
                match index.get(key.as_str()) {
                    Some(&gi) => groups[gi].0.push(ri),
                    None => {
                        index.insert(key.clone(), groups.len());
                        groups.push((vec![ri], kv));
                    }
                }
            }
            // No rows and no grouping keys: one row of empty aggregates.
            if groups.is_empty() && keys.is_empty() {
                groups.push((Vec::new(), Vec::new()));
            }
            let empty = vec![Val::Null; t.cols.len()];
            for (members, _) in groups {
                let mut slots = vec![Val::Null; n_slots];
                for (func, distinct, arg, slot) in &aggs {
                    let mut vals = Vec::new();
                    for &m in &members {
                        let s = Scope {
                            cols: &t.cols,
                            row: &t.rows[m],
                            aggs: None,
                        };
                        let v = match arg {
                            Some(a) => eval(self.g, a, &s)?,
                            None => Val::Bool(true),
                        };
                        if v != Val::Null {
                            vals.push(v);
                        }
                    }
                    if *distinct {
                        let mut seen = std::collections::HashSet::new();
                        vals.retain(|v| {
                            let mut k = String::new();
                            v.group_key(&mut k);
                            seen.insert(k)
                        });
                    }
                    slots[*slot] = aggregate(*func, vals)?;
                }
                let first = members
                    .first()
                    .map(|&m| t.rows[m].clone())
                    .unwrap_or_else(|| empty.clone());
                let s = Scope {
                    cols: &t.cols,
                    row: &first,
                    aggs: Some(&slots),
                };
                let vals = items
                    .iter()
                    .map(|(e, _)| eval(self.g, e, &s))
                    .collect::<Result<Vec<_>, _>>()?;
                out.push((vals, first, slots));
            }
        }
        if proj.distinct {
            let mut seen = std::collections::HashSet::new();
            out.retain(|(v, _, _)| seen.insert(row_key(v)));
        }
        if !proj.order.is_empty() {
            // A RETURN alias wins over the variable it shadows (`RETURN
            // s.name AS s ORDER BY s` orders by the name): names are looked
            // up from the end.
            let mut cols = t.cols.clone();
            cols.extend(names.iter().cloned());
            let mut keyed = Vec::with_capacity(out.len());
            for (vals, src, slots) in out {
                let mut row = src.clone();
                row.extend(vals.iter().cloned());
                let mut k = Vec::new();
                for (e, _) in &proj.order {
                    // An ORDER BY expression that is a projected item is its column.
                    let v = match items.iter().position(|(ie, _)| ie == e) {
                        Some(i) => vals[i].clone(),
                        None => eval(
                            self.g,
                            e,
                            &Scope {
                                cols: &cols,
                                row: &row,
                                aggs: Some(&slots),
                            },
                        )?,
                    };
                    k.push(v);
                }
                keyed.push((k, vals));
            }
            keyed.sort_by(|a, b| {
                for (i, (_, desc)) in proj.order.iter().enumerate() {
                    let o = a.0[i].order(&b.0[i]);
                    let o = if *desc { o.reverse() } else { o };
                    if o.is_ne() {
                        return o;
                    }
                }
                std::cmp::Ordering::Equal
            });
            out = keyed
                .into_iter()
                .map(|(_, v)| (v, Vec::new(), Vec::new()))
                .collect();
        }
        let count = |e: &Option<Ex>| -> Result<Option<usize>, CypherError> {
            match e {
                None => Ok(None),
                Some(e) => match eval(
                    self.g,
                    e,
                    &Scope {
                        cols: &[],
                        row: &[],
                        aggs: None,
                    },
                )? {
                    Val::Int(i) if i >= 0 => Ok(Some(i as usize)),
                    other => Err(CypherError::Runtime(format!(
                        "SKIP and LIMIT need a whole number, not {}",
                        other.display(self.g)
                    ))),
                },
            }
        };
        let skip = count(&proj.skip)?.unwrap_or(0);
        let limit = count(&proj.limit)?.unwrap_or(usize::MAX);
        let rows = out
            .into_iter()
            .skip(skip)
            .take(limit)
            .map(|(v, _, _)| v)
            .collect();
        Ok(Table { cols: names, rows })
    }
}

fn aggregate(func: Agg, vals: Vec<Val>) -> Result<Val, CypherError> {
    Ok(match func {
        Agg::Count => Val::Int(vals.len() as i64),
        Agg::Collect => Val::List(vals),
        Agg::Sum => {
            if vals.iter().all(|v| matches!(v, Val::Int(_))) {
                let mut s = 0i64;
                for v in &vals {
                    if let Val::Int(i) = v {
                        s = s.checked_add(*i).ok_or_else(|| {
                            super::eval::overflow(format_args!("sum(): {s} + {i}"))
                        })?;
                    }
                }
                Val::Int(s)
            } else {
                let mut s = 0.0;
                for v in &vals {
                    s += v.as_f64().ok_or_else(|| {
                        CypherError::Runtime("sum of a value that is not a number".into())
                    })?;
                }
                Val::Float(s)
            }
        }
        Agg::Avg => {
            if vals.is_empty() {
                Val::Null
            } else {
                let mut s = 0.0;
                for v in &vals {
                    s += v.as_f64().ok_or_else(|| {
                        CypherError::Runtime("avg of a value that is not a number".into())
                    })?;
                }
                Val::Float(s / vals.len() as f64)
            }
        }
        Agg::Min => vals
            .into_iter()
            .min_by(|a, b| a.order(b))
            .unwrap_or(Val::Null),
        Agg::Max => vals
            .into_iter()
            .max_by(|a, b| a.order(b))
            .unwrap_or(Val::Null),
    })
}
