//! Checks a plan against the schema before it runs: labels, relationship
//! types, properties and variables, each named with its position, so that a
//! model's mistake comes back as an error it can correct rather than as an
//! empty result.

use super::plan::*;
use super::{line_col, CypherError};
use crate::memory::graph::schema::{Schema, FACT_PROPERTIES};
use std::collections::BTreeSet;

#[derive(Debug, Clone)]
enum Kind {
    Node(Vec<String>),
    Rel(Vec<String>),
    Other,
}

pub struct Validator<'a> {
    pub src: &'a str,
    pub schema: &'a Schema,
    /// Labels that exist in the graph but not in the schema (custom ones).
    pub custom: &'a BTreeSet<String>,
}

impl Validator<'_> {
    fn unknown(&self, kind: &str, name: &str, at: usize, known: Vec<String>) -> CypherError {
        let (line, col) = line_col(self.src, at);
        CypherError::Unknown {
            kind: kind.to_string(),
            name: name.to_string(),
            line,
            col,
            known: known.join(", "),
        }
    }

    fn node_props(&self, labels: &[String]) -> Option<BTreeSet<String>> {
        let mut s: BTreeSet<String> = ["name", "key", "custom"]
            .iter()
            .map(|x| x.to_string())
            .collect();
        let defs: Vec<_> = if labels.is_empty() {
            self.schema.labels.iter().collect()
        } else {
            let mut v = Vec::new();
            for l in labels {
                match self.schema.label(l) {
                    Some(d) => v.push(d),
                    // Custom labels carry whatever the extractor gave them.
                    None => return None,
                }
            }
            v
        };
        for d in defs {
            s.extend(d.properties.keys().cloned());
        }
        Some(s)
    }

    fn rel_props(&self, types: &[String]) -> BTreeSet<String> {
        let mut s: BTreeSet<String> = FACT_PROPERTIES.iter().map(|(n, _)| n.to_string()).collect();
        let defs: Vec<_> = if types.is_empty() {
            self.schema.relations.iter().collect()
        } else {
            types
                .iter()
                .filter_map(|t| self.schema.relation(t))
                .collect()
        };
        for d in defs {
            s.extend(d.properties.keys().cloned());
        }
        s
    }

    pub fn check(&self, plan: &Plan) -> Result<(), CypherError> {
        for b in &plan.branches {
            self.branch(b)?;
        }
        Ok(())
    }

    fn branch(&self, clauses: &[Clause]) -> Result<(), CypherError> {
        let mut scope: Vec<(String, Kind)> = Vec::new();
        for c in clauses {
            match c {
                Clause::Match {
                    patterns, filter, ..
                } => {
                    for p in patterns {
                        self.path(p, &mut scope)?;
                    }
                    if let Some(f) = filter {
                        self.expr(f, &scope)?;
                    }
                }
                Clause::Unwind { list, var } => {
                    self.expr(list, &scope)?;
                    scope.push((var.clone(), Kind::Other));
                }
                Clause::With { proj, filter } => {
                    scope = self.projection(proj, scope)?;
                    if let Some(f) = filter {
                        self.expr(f, &scope)?;
                    }
                }
                Clause::Return(proj) => {
                    self.projection(proj, scope.clone())?;
                }
            }
        }
        Ok(())
    }

    fn projection(
        &self,
        proj: &Projection,
        scope: Vec<(String, Kind)>,
    ) -> Result<Vec<(String, Kind)>, CypherError> {
        let mut next = if proj.star { scope.clone() } else { Vec::new() };
        for (e, name) in &proj.items {
            self.expr(e, &scope)?;
            let kind = match e {
                Ex::Var(v, _) => scope
                    .iter()
                    .rev()
                    .find(|(n, _)| n == v)
                    .map(|(_, k)| k.clone())
                    .unwrap_or(Kind::Other),
                _ => Kind::Other,
            };
            next.push((name.clone(), kind));
        }
        // ORDER BY sees the projected names and, without aggregation, the old ones.
        let mut order_scope = next.clone();
        order_scope.extend(scope.iter().cloned());
        for (e, _) in &proj.order {
            self.expr(e, &order_scope)?;
        }
        Ok(next)
    }

    fn labels(&self, labels: &[(String, usize)]) -> Result<Vec<String>, CypherError> {
        for (l, at) in labels {
            if self.schema.label(l).is_none() && !self.custom.contains(l) {
                let mut known: Vec<String> =
                    self.schema.labels.iter().map(|d| d.name.clone()).collect();
                known.extend(self.custom.iter().cloned());
                return Err(self.unknown("label", l, *at, known));
            }
        }
        Ok(labels.iter().map(|(l, _)| l.clone()).collect())
    }

    fn bind(&self, scope: &mut Vec<(String, Kind)>, var: &Option<String>, kind: Kind) {
        if let Some(v) = var {
            if !scope.iter().any(|(n, _)| n == v) {
                scope.push((v.clone(), kind));
            }
        }
    }

    fn node(&self, n: &NodePat, scope: &mut Vec<(String, Kind)>) -> Result<(), CypherError> {
        let mut labels = self.labels(&n.labels)?;
        if labels.is_empty() {
            if let Some(Kind::Node(l)) = n
                .var
                .as_ref()
                .and_then(|v| scope.iter().find(|(x, _)| x == v))
                .map(|(_, k)| k)
            {
                labels = l.clone();
            }
        }
        if let Some(allowed) = self.node_props(&labels) {
            for (k, _, at) in &n.props {
                if !allowed.contains(k) {
                    return Err(self.unknown(
                        "property",
                        k,
                        *at,
                        allowed.iter().cloned().collect(),
                    ));
                }
            }
        }
        for (_, e, _) in &n.props {
            self.expr(e, scope)?;
        }
        self.bind(scope, &n.var, Kind::Node(labels));
        Ok(())
    }

    fn path(&self, p: &PathPat, scope: &mut Vec<(String, Kind)>) -> Result<(), CypherError> {
        self.node(&p.start, scope)?;
        for (r, n) in &p.steps {
            for (t, at) in &r.types {
                if self.schema.relation(t).is_none() {
                    let known = self
                        .schema
                        .relations
                        .iter()
                        .map(|d| d.rel_type.clone())
                        .collect();
                    return Err(self.unknown("relationship type", t, *at, known));
                }
            }
            let types: Vec<String> = r.types.iter().map(|(t, _)| t.clone()).collect();
            let allowed = self.rel_props(&types);
            for (k, e, at) in &r.props {
                if !allowed.contains(k) {
                    return Err(self.unknown(
                        "property",
                        k,
                        *at,
                        allowed.iter().cloned().collect(),
                    ));
                }
                self.expr(e, scope)?;
            }
            let kind = if r.min == 1 && r.max == 1 {
                Kind::Rel(types)
            } else {
                Kind::Other
            };
            self.bind(scope, &r.var, kind);
            self.node(n, scope)?;
        }
        self.bind(scope, &p.var, Kind::Other);
        Ok(())
    }

    fn expr(&self, e: &Ex, scope: &[(String, Kind)]) -> Result<(), CypherError> {
        let mut err = None;
        self.walk(e, scope, &mut err);
        match err {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn walk(&self, e: &Ex, scope: &[(String, Kind)], err: &mut Option<CypherError>) {
        if err.is_some() {
            return;
        }
        match e {
            Ex::Var(v, at) => {
                if !scope.iter().any(|(n, _)| n == v) {
                    let known = scope.iter().map(|(n, _)| n.clone()).collect();
                    *err = Some(self.unknown("variable", v, *at, known));
                }
            }
            Ex::Prop(base, key, at) => {
                if let Ex::Var(v, _) = base.as_ref() {
                    match scope.iter().rev().find(|(n, _)| n == v).map(|(_, k)| k) {
                        Some(Kind::Node(labels)) => {
                            if let Some(allowed) = self.node_props(labels) {
                                if !allowed.contains(key) {
                                    *err = Some(self.unknown(
                                        "property",
                                        key,
                                        *at,
                                        allowed.into_iter().collect(),
                                    ));
                                    return;
                                }
                            }
                        }
                        Some(Kind::Rel(types)) => {
                            let allowed = self.rel_props(types);
                            if !allowed.contains(key) {
                                *err = Some(self.unknown(
                                    "property",
                                    key,
                                    *at,
                                    allowed.into_iter().collect(),
                                ));
                                return;
                            }
                        }
                        _ => {}
                    }
                }
                self.walk(base, scope, err);
            }
            Ex::Func(name, args, at) => {
                if !super::funcs::NAMES.contains(&name.as_str()) && name != "exists" {
                    let known = super::funcs::NAMES.iter().map(|s| s.to_string()).collect();
                    *err = Some(self.unknown("function", name, *at, known));
                    return;
                }
                for a in args {
                    self.walk(a, scope, err);
                }
            }
            Ex::HasLabel(x, labels) => {
                for l in labels {
                    if self.schema.label(l).is_none()
                        && self.schema.relation(l).is_none()
                        && !self.custom.contains(l)
                    {
                        *err = Some(self.unknown("label", l, 0, Vec::new()));
                        return;
                    }
                }
                self.walk(x, scope, err);
            }
            Ex::Comprehension {
                var,
                list,
                pred,
                proj,
            } => {
                self.walk(list, scope, err);
                let mut inner = scope.to_vec();
                inner.push((var.clone(), Kind::Other));
                if let Some(p) = pred {
                    self.walk(p, &inner, err);
                }
                if let Some(p) = proj {
                    self.walk(p, &inner, err);
                }
            }
            Ex::Lit(_) => {}
            Ex::List(v) => v.iter().for_each(|x| self.walk(x, scope, err)),
            Ex::Map(m) => m.iter().for_each(|(_, x)| self.walk(x, scope, err)),
            Ex::Not(x) | Ex::Neg(x) | Ex::IsNull(x, _) => self.walk(x, scope, err),
            Ex::Bin(_, a, b) | Ex::Index(a, b) => {
                self.walk(a, scope, err);
                self.walk(b, scope, err);
            }
            Ex::Agg { arg, .. } => {
                if let Some(a) = arg {
                    self.walk(a, scope, err);
                }
            }
            Ex::Case {
                operand,
                arms,
                default,
            } => {
                if let Some(o) = operand {
                    self.walk(o, scope, err);
                }
                for (w, t) in arms {
                    self.walk(w, scope, err);
                    self.walk(t, scope, err);
                }
                if let Some(d) = default {
                    self.walk(d, scope, err);
                }
            }
        }
    }
}
