//! Running a plan: pattern matching over the graph's adjacency lists, clause
//! by clause; projections (grouping, sorting, paging) are in `project.rs`.

use super::eval::{eval, loose, Scope};
use super::plan::*;
use super::value::Val;
use super::CypherError;
use crate::memory::graph::model::Graph;
use std::time::Instant;

pub struct Limits {
    pub deadline: Instant,
    pub time_limit_ms: u64,
    pub max_rows: usize,
}

pub struct Table {
    pub cols: Vec<String>,
    pub rows: Vec<Vec<Val>>,
}

pub(super) struct Exec<'g> {
    pub(super) g: &'g Graph,
    /// The WHERE of the MATCH being matched, tested at each complete match
    /// so that rejected rows are never stored.
    leaf: Option<Ex>,
    history: bool,
    limits: &'g Limits,
    ticks: usize,
}

pub fn run(g: &Graph, plan: &Plan, history: bool, limits: &Limits) -> Result<Table, CypherError> {
    let mut ex = Exec {
        g,
        leaf: None,
        history: history || plan.history,
        limits,
        ticks: 0,
    };
    let mut out: Option<Table> = None;
    for branch in &plan.branches {
        let t = ex.branch(branch)?;
        out = Some(match out {
            None => t,
            Some(mut acc) => {
                if acc.cols != t.cols {
                    return Err(CypherError::Runtime(format!(
                        "UNION branches return different columns: {:?} and {:?}",
                        acc.cols, t.cols
                    )));
                }
                acc.rows.extend(t.rows);
                acc
            }
        });
    }
    let mut out = out.expect("a plan has a branch");
    if plan.branches.len() > 1 && !plan.union_all {
        out.rows = dedupe(out.rows);
    }
    Ok(out)
}

pub(super) fn row_key(row: &[Val]) -> String {
    let mut k = String::new();
    for v in row {
        v.group_key(&mut k);
        k.push('|');
    }
    k
}

fn dedupe(rows: Vec<Vec<Val>>) -> Vec<Vec<Val>> {
    let mut seen = std::collections::HashSet::new();
    rows.into_iter()
        .filter(|r| seen.insert(row_key(r)))
        .collect()
}

impl<'g> Exec<'g> {
    pub(super) fn ev(&self, e: &Ex, cols: &[String], row: &[Val]) -> Result<Val, CypherError> {
        eval(
            self.g,
            e,
            &Scope {
                cols,
                row,
                aggs: None,
            },
        )
    }

    pub(super) fn tick(&mut self) -> Result<(), CypherError> {
        self.ticks += 1;
        if self.ticks.is_multiple_of(4096) && Instant::now() > self.limits.deadline {
            return Err(CypherError::Timeout(self.limits.time_limit_ms));
        }
        Ok(())
    }

    fn branch(&mut self, clauses: &[Clause]) -> Result<Table, CypherError> {
        let mut t = Table {
            cols: Vec::new(),
            rows: vec![Vec::new()],
        };
        for c in clauses {
            let started = Instant::now();
            t = match c {
                Clause::Match {
                    optional,
                    patterns,
                    filter,
                } => self.matches(t, *optional, patterns, filter.as_ref())?,
                Clause::Unwind { list, var } => {
                    let mut cols = t.cols.clone();
                    cols.push(var.clone());
                    let mut rows = Vec::new();
                    for r in &t.rows {
                        let v = self.ev(list, &t.cols, r)?;
                        let items = match v {
                            Val::List(l) => l,
                            Val::Null => Vec::new(),
                            other => vec![other],
                        };
                        for it in items {
                            let mut nr = r.clone();
                            nr.push(it);
                            rows.push(nr);
                        }
                    }
                    Table { cols, rows }
                }
                Clause::With { proj, filter } => {
                    let mut t = self.project(t, proj)?;
                    if let Some(f) = filter {
                        let cols = t.cols.clone();
                        t.rows
                            .retain(|r| matches!(self.ev(f, &cols, r), Ok(Val::Bool(true))));
                    }
                    t
                }
                Clause::Return(proj) => self.project(t, proj)?,
            };
            tracing::trace!(
                ticks = self.ticks,
                rows = t.rows.len(),
                ms = started.elapsed().as_secs_f64() * 1000.0,
                "clause"
            );
            if t.rows.len() > self.limits.max_rows {
                return Err(CypherError::TooManyRows(self.limits.max_rows));
            }
        }
        Ok(t)
    }

    fn matches(
        &mut self,
        t: Table,
        optional: bool,
        pats: &[PathPat],
        filter: Option<&Ex>,
    ) -> Result<Table, CypherError> {
        let mut cols = t.cols.clone();
        let mut add = |v: &Option<String>| {
            if let Some(v) = v {
                if !cols.contains(v) {
                    cols.push(v.clone());
                }
            }
        };
        for p in pats {
            add(&p.var);
            add(&p.start.var);
            for (r, n) in &p.steps {
                add(&r.var);
                add(&n.var);
            }
        }
        let mut rows = Vec::new();
        for r in &t.rows {
            let mut base = r.clone();
            base.resize(cols.len(), Val::Null);
            let mut found = vec![base.clone()];
            for (pi, p) in pats.iter().enumerate() {
                // Every variable is bound once the last pattern matched.
                self.leaf = if pi + 1 == pats.len() {
                    filter.cloned()
                } else {
                    None
                };
                let mut next = Vec::new();
                for row in found {
                    self.path(p, &cols, row, &mut next)?;
                    if next.len() > self.limits.max_rows {
                        return Err(CypherError::TooManyRows(self.limits.max_rows));
                    }
                }
                found = next;
            }
            self.leaf = None;
            if found.is_empty() && optional {
                rows.push(base);
            } else {
                rows.extend(found);
            }
            if rows.len() > self.limits.max_rows {
                return Err(CypherError::TooManyRows(self.limits.max_rows));
            }
        }
        Ok(Table { cols, rows })
    }

    fn slot(cols: &[String], v: &Option<String>) -> Option<usize> {
        v.as_ref().map(|v| {
            cols.iter()
                .position(|c| c == v)
                .expect("pattern variables have columns")
        })
    }

    fn node_ok(
        &self,
        n: usize,
        pat: &NodePat,
        cols: &[String],
        row: &[Val],
    ) -> Result<bool, CypherError> {
        let node = &self.g.nodes[n];
        if !pat.labels.iter().all(|(l, _)| *l == node.label) {
            return Ok(false);
        }
        for (k, e, _) in &pat.props {
            let want = self.ev(e, cols, row)?;
            let have = node.props.get(k).map(Val::from_json).unwrap_or(Val::Null);
            let eq = match (&have, &want) {
                // A name matches as the store resolves it: case, plurals and
                // a pose's other names do not matter.
                (Val::Str(_), Val::Str(b)) if k == "name" => {
                    resolver().key(&node.label, b) == node.key() || loose(node.name()) == loose(b)
                }
                _ => have.equals(&want) == Some(true),
            };
            if !eq {
                return Ok(false);
            }
        }
        Ok(true)
    }

    fn rel_ok(
        &self,
        r: usize,
        pat: &RelPat,
        cols: &[String],
        row: &[Val],
    ) -> Result<bool, CypherError> {
        let rel = &self.g.rels[r];
        if !self.history && !rel.valid() {
            return Ok(false);
        }
        if !pat.types.is_empty()
            && !pat
                .types
                .iter()
                .any(|(t, _)| self.g.type_id(t) == Some(rel.tid))
        {
            return Ok(false);
        }
        self.rel_props_ok(r, pat, cols, row)
    }

    fn rel_props_ok(
        &self,
        r: usize,
        pat: &RelPat,
        cols: &[String],
        row: &[Val],
    ) -> Result<bool, CypherError> {
        let rel = &self.g.rels[r];
        for (k, e, _) in &pat.props {
            let want = self.ev(e, cols, row)?;
            let have = rel.props.get(k).map(Val::from_json).unwrap_or(Val::Null);
            if have.equals(&want) != Some(true) {
                return Ok(false);
            }
        }
        Ok(true)
    }

    /// Candidate start nodes for a node pattern.
    fn starts(&self, pat: &NodePat, cols: &[String], row: &[Val]) -> Vec<usize> {
        if let Some(i) = Self::slot(cols, &pat.var) {
            match row[i] {
                Val::Node(n) => return vec![n],
                Val::Null => {}
                _ => return Vec::new(),
            }
        }
        if let (Some((l, _)), Some((_, Ex::Lit(Val::Str(name)), _))) = (
            pat.labels.first(),
            pat.props.iter().find(|(k, _, _)| k == "name"),
        ) {
            return self
                .g
                .find(l, &resolver().key(l, name))
                .into_iter()
                .collect();
        }
        match pat.labels.first() {
            Some((l, _)) => self.g.with_label(l).to_vec(),
            None => (0..self.g.nodes.len()).collect(),
        }
    }

    /// How many start nodes a node pattern would try (smaller is better).
    fn cost(&self, pat: &NodePat, cols: &[String], row: &[Val]) -> usize {
        if let Some(i) = Self::slot(cols, &pat.var) {
            if row[i] != Val::Null {
                return 0;
            }
        }
        let named = pat
            .props
            .iter()
            .any(|(k, e, _)| k == "name" && matches!(e, Ex::Lit(Val::Str(_))));
        match pat.labels.first() {
            Some(_) if named => 1,
            Some((l, _)) => self.g.with_label(l).len(),
            None => self.g.nodes.len(),
        }
    }

    fn path(
        &mut self,
        p: &PathPat,
        cols: &[String],
        row: Vec<Val>,
        out: &mut Vec<Vec<Val>>,
    ) -> Result<(), CypherError> {
        // Start from the cheaper end: `(p:Person)-->(s:Sport {name: 'x'})`
        // walks back from the one sport instead of from every person.
        if p.var.is_none() && !p.steps.is_empty() {
            let end = &p.steps.last().expect("not empty").1;
            if self.cost(end, cols, &row) < self.cost(&p.start, cols, &row) {
                let rev = reverse(p);
                return self.path_from_start(&rev, cols, row, out);
            }
        }
        self.path_from_start(p, cols, row, out)
    }

    fn path_from_start(
        &mut self,
        p: &PathPat,
        cols: &[String],
        row: Vec<Val>,
        out: &mut Vec<Vec<Val>>,
    ) -> Result<(), CypherError> {
        for n in self.starts(&p.start, cols, &row) {
            self.tick()?;
            if !self.node_ok(n, &p.start, cols, &row)? {
                continue;
            }
            let mut r = row.clone();
            if let Some(i) = Self::slot(cols, &p.start.var) {
                r[i] = Val::Node(n);
            }
            let mut used = Vec::new();
            self.step(p, 0, n, cols, r, &mut used, out)?;
        }
        Ok(())
    }

    /// Neighbours of `n` through one relationship allowed by `pat`.
    fn hops(&self, n: usize, pat: &RelPat) -> Vec<(usize, usize)> {
        let mut v = Vec::new();
        if pat.dir != Dir::In {
            v.extend(self.g.outgoing(n).iter().map(|&r| (r, self.g.rels[r].to)));
        }
        if pat.dir != Dir::Out {
            v.extend(self.g.incoming(n).iter().map(|&r| (r, self.g.rels[r].from)));
        }
        v
    }

    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        p: &PathPat,
        i: usize,
        at: usize,
        cols: &[String],
        row: Vec<Val>,
        used: &mut Vec<usize>,
        out: &mut Vec<Vec<Val>>,
    ) -> Result<(), CypherError> {
        let Some((rp, np)) = p.steps.get(i) else {
            let mut row = row;
            if let Some(pi) = Self::slot(cols, &p.var) {
                row[pi] = Val::List(used.iter().map(|&r| Val::Rel(r)).collect());
            }
            if let Some(f) = &self.leaf {
                if self.ev(f, cols, &row)? != Val::Bool(true) {
                    return Ok(());
                }
            }
            out.push(row);
            return Ok(());
        };
        if rp.min == 1 && rp.max == 1 {
            return self.single_hop(p, i, at, cols, row, used, out);
        }
        // Walks of rp.min..=rp.max relationships, each distinct in the match.
        let mut frontier: Vec<(usize, Vec<usize>)> = vec![(at, Vec::new())];
        for depth in 0..=rp.max {
            if depth >= rp.min {
                for (end, rels) in &frontier {
                    self.tick()?;
                    if !self.end_ok(*end, np, cols, &row)? {
                        continue;
                    }
                    let mut r = row.clone();
                    if let Some(ri) = Self::slot(cols, &rp.var) {
                        let v = if rp.min == 1 && rp.max == 1 {
                            Val::Rel(rels[0])
                        } else {
                            Val::List(rels.iter().map(|&x| Val::Rel(x)).collect())
                        };
                        if r[ri] != Val::Null && r[ri] != v {
                            continue;
                        }
                        r[ri] = v;
                    }
                    if let Some(ni) = Self::slot(cols, &np.var) {
                        r[ni] = Val::Node(*end);
                    }
                    let before = used.len();
                    used.extend(rels);
                    self.step(p, i + 1, *end, cols, r, used, out)?;
                    used.truncate(before);
                }
            }
            if depth == rp.max {
                break;
            }
            let mut next = Vec::new();
            for (n, rels) in &frontier {
                for (r, m) in self.hops(*n, rp) {
                    self.tick()?;
                    if used.contains(&r) || rels.contains(&r) || !self.rel_ok(r, rp, cols, &row)? {
                        continue;
                    }
                    let mut rr = rels.clone();
                    rr.push(r);
                    next.push((m, rr));
                }
            }
            if next.len() > self.limits.max_rows {
                return Err(CypherError::TooManyRows(self.limits.max_rows));
            }
            frontier = next;
        }
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn single_hop(
        &mut self,
        p: &PathPat,
        i: usize,
        at: usize,
        cols: &[String],
        row: Vec<Val>,
        used: &mut Vec<usize>,
        out: &mut Vec<Vec<Val>>,
    ) -> Result<(), CypherError> {
        let (rp, np) = &p.steps[i];
        let g = self.g;
        let outs = if rp.dir != Dir::In {
            g.out_adj(at)
        } else {
            &[]
        };
        let ins = if rp.dir != Dir::Out {
            g.in_adj(at)
        } else {
            &[]
        };
        let rv = Self::slot(cols, &rp.var);
        let nv = Self::slot(cols, &np.var);
        // Types as numbers once, not a string lookup per relationship.
        let tids: Vec<u16> = rp.types.iter().filter_map(|(t, _)| g.type_id(t)).collect();
        if !rp.types.is_empty() && tids.is_empty() {
            return Ok(());
        }
        for a in outs.iter().chain(ins) {
            self.tick()?;
            let (r, end) = (a.rel as usize, a.end as usize);
            if (!tids.is_empty() && !tids.contains(&a.tid)) || (!self.history && !g.rel_valid(r)) {
                continue;
            }
            if used.contains(&r)
                || (!rp.props.is_empty() && !self.rel_props_ok(r, rp, cols, &row)?)
                || !self.end_ok(end, np, cols, &row)?
            {
                continue;
            }
            if let Some(ri) = rv {
                if row[ri] != Val::Null && row[ri] != Val::Rel(r) {
                    continue;
                }
            }
            let mut nr = row.clone();
            if let Some(ri) = rv {
                nr[ri] = Val::Rel(r);
            }
            if let Some(ni) = nv {
                nr[ni] = Val::Node(end);
            }
            used.push(r);
            self.step(p, i + 1, end, cols, nr, used, out)?;
            used.pop();
        }
        Ok(())
    }

    fn end_ok(
        &self,
        n: usize,
        np: &NodePat,
        cols: &[String],
        row: &[Val],
    ) -> Result<bool, CypherError> {
        if let Some(i) = Self::slot(cols, &np.var) {
            match &row[i] {
                Val::Null => {}
                Val::Node(b) if *b == n => {}
                _ => return Ok(false),
            }
        }
        self.node_ok(n, np, cols, row)
    }
}

pub(crate) fn resolver() -> &'static crate::memory::graph::resolve::Resolver {
    static R: std::sync::OnceLock<crate::memory::graph::resolve::Resolver> =
        std::sync::OnceLock::new();
    R.get_or_init(|| {
        crate::memory::graph::resolve::Resolver::new(&crate::trainer::PoseLibrary::embedded())
    })
}

/// The same path read from its other end.
fn reverse(p: &PathPat) -> PathPat {
    let mut nodes: Vec<NodePat> = vec![p.start.clone()];
    let mut rels: Vec<RelPat> = Vec::new();
    for (r, n) in &p.steps {
        rels.push(r.clone());
        nodes.push(n.clone());
    }
    nodes.reverse();
    rels.reverse();
    let start = nodes.remove(0);
    let steps = rels
        .into_iter()
        .map(|mut r| {
            r.dir = match r.dir {
                Dir::Out => Dir::In,
                Dir::In => Dir::Out,
                Dir::Either => Dir::Either,
            };
            r
        })
        .zip(nodes)
        .collect();
    PathPat {
        var: None,
        start,
        steps,
    }
}
