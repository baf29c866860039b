//! From the `open-cypher` syntax tree to the executor's [`Plan`].

use super::plan::*;
use super::value::Val;
use super::CypherError;
use open_cypher::ast::{
    self, BinaryOperator, ClauseKind, ExprKind, IsPredicate, LabelExpressionKind, LiteralKind,
    PathFactorKind, ProjectionItemKind, QuantifierKind, QueryKind, RelationshipDirection,
    SetQuantifier, SortDirection, StatementKind, UnaryOperator, UnionOperator,
};

/// Longest variable-length relationship a pattern may ask for.
pub const MAX_HOPS: usize = 4;

pub struct Compiler<'s> {
    src: &'s str,
    slots: usize,
    history: bool,
}

fn unsupported(src: &str, at: usize, what: &str) -> CypherError {
    let (line, col) = super::line_col(src, at);
    CypherError::Unsupported {
        what: what.to_string(),
        line,
        col,
    }
}

pub fn compile(src: &str) -> Result<Plan, CypherError> {
    // Before the parser builds a tree that is too deep to walk or to drop.
    super::bounds::check(src)?;
    let parsed = open_cypher::parse(src).map_err(|e| {
        let d = &e.diagnostics()[0];
        let (line, col) = super::line_col(src, d.primary_span.start);
        CypherError::Syntax {
            line,
            col,
            message: d.message.clone(),
            report: e.render(src),
        }
    })?;
    let Some(stmt) = parsed.program.statements.first() else {
        return Err(CypherError::Syntax {
            line: 1,
            col: 1,
            message: "the query is empty".into(),
            report: String::new(),
        });
    };
    let StatementKind::Query(q) = &stmt.kind else {
        return Err(unsupported(src, stmt.span.start, "this statement"));
    };
    if q.mode.is_some() {
        return Err(unsupported(src, stmt.span.start, "EXPLAIN and PROFILE"));
    }
    let QueryKind::Regular(r) = &q.query.kind else {
        return Err(unsupported(src, q.query.span.start, "this query form"));
    };
    let mut c = Compiler {
        src,
        slots: 0,
        history: false,
    };
    let mut branches = vec![c.single(&r.head)?];
    let mut union_all = false;
    for u in &r.unions {
        union_all |= matches!(u.operator.kind, UnionOperator::All);
        branches.push(c.single(&u.query)?);
    }
    Ok(Plan {
        branches,
        union_all,
        history: c.history,
    })
}

impl Compiler<'_> {
    fn err(&self, at: usize, what: &str) -> CypherError {
        unsupported(self.src, at, what)
    }

    fn single(&mut self, q: &ast::SingleQuery) -> Result<Vec<Clause>, CypherError> {
        let mut out = Vec::new();
        for cl in &q.kind.clauses {
            let at = cl.span.start;
            let write = |name: &str| {
                let (line, col) = super::line_col(self.src, at);
                Err(CypherError::Write {
                    clause: name.to_string(),
                    line,
                    col,
                })
            };
            match &cl.kind {
                ClauseKind::Match(m) => {
                    if m.mode.is_some() || !m.hints.is_empty() {
                        return Err(self.err(at, "path modes and hints"));
                    }
                    let patterns = m
                        .pattern
                        .parts
                        .iter()
                        .map(|p| self.path(p))
                        .collect::<Result<_, _>>()?;
                    let filter = m.where_clause.as_ref().map(|w| self.expr(w)).transpose()?;
                    out.push(Clause::Match {
                        optional: m.optional,
                        patterns,
                        filter,
                    });
                }
                ClauseKind::Unwind(u) => out.push(Clause::Unwind {
                    list: self.expr(&u.expression)?,
                    var: u.variable.kind.text.clone(),
                }),
                ClauseKind::With(w) => {
                    self.slots = 0;
                    let proj = self.projection(&w.projection)?;
                    let filter = w.where_clause.as_ref().map(|e| self.expr(e)).transpose()?;
                    out.push(Clause::With { proj, filter });
                }
                ClauseKind::Return(r) => {
                    self.slots = 0;
                    out.push(Clause::Return(self.projection(&r.projection)?));
                }
                ClauseKind::Create(_) => return write("CREATE"),
                ClauseKind::Insert(_) => return write("INSERT"),
                ClauseKind::Merge(_) => return write("MERGE"),
                ClauseKind::Delete(_) => return write("DELETE"),
                ClauseKind::Set(_) => return write("SET"),
                ClauseKind::Remove(_) => return write("REMOVE"),
                ClauseKind::Foreach(_) => return write("FOREACH"),
                ClauseKind::LoadCsv(_) => return write("LOAD CSV"),
                ClauseKind::Call(_) => return write("CALL"),
                _ => return Err(self.err(at, "this clause")),
            }
        }
        if !matches!(out.last(), Some(Clause::Return(_))) {
            return Err(self.err(q.span.end, "a query that does not end with RETURN"));
        }
        Ok(out)
    }

    fn projection(&mut self, p: &ast::ProjectionClause) -> Result<Projection, CypherError> {
        let mut items = Vec::new();
        let mut star = false;
        for it in &p.items {
            match &it.kind {
                ProjectionItemKind::Wildcard => star = true,
                ProjectionItemKind::Expression { expression, alias } => {
                    let name = match alias {
                        Some(a) => a.kind.text.clone(),
                        None => it.span.text(self.src).unwrap_or("?").trim().to_string(),
                    };
                    items.push((self.expr(expression)?, name));
                }
                _ => return Err(self.err(it.span.start, "this projection item")),
            }
        }
        let order = match &p.order_by {
            Some(o) => o
                .items
                .iter()
                .map(|s| {
                    let desc = matches!(
                        s.direction.as_ref().map(|d| d.kind),
                        Some(SortDirection::Descending)
                    );
                    Ok((self.expr(&s.expression)?, desc))
                })
                .collect::<Result<_, CypherError>>()?,
            None => Vec::new(),
        };
        Ok(Projection {
            distinct: matches!(
                p.quantifier.as_ref().map(|q| q.kind),
                Some(SetQuantifier::Distinct)
            ),
            star,
            items,
            order,
            skip: p
                .skip
                .as_ref()
                .or(p.offset.as_ref())
                .map(|e| self.expr(e))
                .transpose()?,
            limit: p.limit.as_ref().map(|e| self.expr(e)).transpose()?,
        })
    }

    fn props(
        &mut self,
        e: &Option<Box<ast::Expr>>,
    ) -> Result<Vec<(String, Ex, usize)>, CypherError> {
        match e.as_deref() {
            None => Ok(Vec::new()),
            Some(ast::Node {
                kind: ExprKind::Map(entries),
                ..
            }) => entries
                .iter()
                .map(|m| {
                    Ok((
                        m.key.kind.text.clone(),
                        self.expr(&m.value)?,
                        m.key.span.start,
                    ))
                })
                .collect(),
            Some(other) => Err(self.err(other.span.start, "property maps other than {key: value}")),
        }
    }

    fn labels(
        &self,
        l: &Option<ast::LabelExpression>,
        any_ok: bool,
    ) -> Result<Vec<(String, usize)>, CypherError> {
        let Some(l) = l else {
            return Ok(Vec::new());
        };
        let mut out = Vec::new();
        self.label_names(l, any_ok, &mut out)?;
        Ok(out)
    }

    fn label_names(
        &self,
        l: &ast::LabelExpression,
        or_ok: bool,
        out: &mut Vec<(String, usize)>,
    ) -> Result<(), CypherError> {
        match &l.kind {
            LabelExpressionKind::Name(n) => out.push((n.kind.text.clone(), n.span.start)),
            LabelExpressionKind::And(v) if !or_ok => {
                for x in v {
                    self.label_names(x, or_ok, out)?;
                }
            }
            LabelExpressionKind::Or(v) if or_ok => {
                for x in v {
                    self.label_names(x, or_ok, out)?;
                }
            }
            LabelExpressionKind::Parenthesized(x) => self.label_names(x, or_ok, out)?,
            _ => return Err(self.err(l.span.start, "this label expression")),
        }
        Ok(())
    }

    fn node(&mut self, n: &ast::NodePattern, at: usize) -> Result<NodePat, CypherError> {
        if n.where_clause.is_some() {
            return Err(self.err(at, "WHERE inside a node pattern"));
        }
        Ok(NodePat {
            var: n.variable.as_ref().map(|v| v.kind.text.clone()),
            labels: self.labels(&n.labels, false)?,
            props: self.props(&n.properties)?,
        })
    }

    fn path(&mut self, p: &ast::PatternPart) -> Result<PathPat, CypherError> {
        if p.kind.selector.is_some() {
            return Err(self.err(p.span.start, "path selectors"));
        }
        let factors = &p.kind.path.kind.factors;
        let mut it = factors.iter();
        let start = match it.next().map(|f| (&f.kind, f.span.start)) {
            Some((PathFactorKind::Node(n), at)) => self.node(n, at)?,
            _ => return Err(self.err(p.span.start, "a pattern that does not start with a node")),
        };
        let mut steps = Vec::new();
        while let Some(f) = it.next() {
            let PathFactorKind::Relationship(r) = &f.kind else {
                return Err(self.err(f.span.start, "this pattern element"));
            };
            let Some(nf) = it.next() else {
                return Err(self.err(f.span.end, "a relationship without a node after it"));
            };
            let PathFactorKind::Node(n) = &nf.kind else {
                return Err(self.err(nf.span.start, "this pattern element"));
            };
            if r.where_clause.is_some() || r.graph_quantifier.is_some() {
                return Err(self.err(
                    f.span.start,
                    "WHERE and quantifiers inside a relationship pattern",
                ));
            }
            let (min, max) = match r.legacy_quantifier.as_ref().map(|q| &q.kind) {
                None => (1, 1),
                Some(QuantifierKind::ZeroOrMore) => (0, MAX_HOPS),
                Some(QuantifierKind::OneOrMore) => (1, MAX_HOPS),
                Some(QuantifierKind::Optional) => (0, 1),
                Some(QuantifierKind::Fixed(n)) => {
                    let n = n.parse().unwrap_or(usize::MAX);
                    (n, n)
                }
                Some(QuantifierKind::Range { lower, upper }) => (
                    lower
                        .as_deref()
                        .map(|l| l.parse().unwrap_or(usize::MAX))
                        .unwrap_or(1),
                    upper
                        .as_deref()
                        .map(|u| u.parse().unwrap_or(usize::MAX))
                        .unwrap_or(MAX_HOPS),
                ),
                Some(_) => return Err(self.err(f.span.start, "this quantifier")),
            };
            if max > MAX_HOPS || min > max {
                return Err(self.err(
                    f.span.start,
                    &format!("variable-length patterns longer than {MAX_HOPS} hops"),
                ));
            }
            let dir = match r.direction.kind {
                RelationshipDirection::Right => Dir::Out,
                RelationshipDirection::Left => Dir::In,
                _ => Dir::Either,
            };
            steps.push((
                RelPat {
                    var: r.variable.as_ref().map(|v| v.kind.text.clone()),
                    types: self.labels(&r.labels, true)?,
                    dir,
                    props: self.props(&r.properties)?,
                    min,
                    max,
                },
                self.node(n, nf.span.start)?,
            ));
        }
        Ok(PathPat {
            var: p.kind.binding.as_ref().map(|b| b.kind.text.clone()),
            start,
            steps,
        })
    }

    fn boxed(&mut self, e: &ast::Expr) -> Result<Box<Ex>, CypherError> {
        Ok(Box::new(self.expr(e)?))
    }

    pub fn expr(&mut self, e: &ast::Expr) -> Result<Ex, CypherError> {
        let at = e.span.start;
        Ok(match &e.kind {
            ExprKind::Literal(l) => Ex::Lit(match &l.kind {
                LiteralKind::Null => Val::Null,
                LiteralKind::Boolean(b) => Val::Bool(*b),
                LiteralKind::Integer(i) => {
                    let t = i.text.replace('_', "");
                    let v = if let Some(h) = t.strip_prefix("0x") {
                        i64::from_str_radix(h, 16).ok()
                    } else if let Some(o) = t.strip_prefix("0o") {
                        i64::from_str_radix(o, 8).ok()
                    } else {
                        t.parse().ok()
                    };
                    Val::Int(v.ok_or_else(|| self.err(at, "this integer"))?)
                }
                LiteralKind::Float(f) => {
                    Val::Float(f.text.parse().map_err(|_| self.err(at, "this number"))?)
                }
                LiteralKind::String(s) => Val::Str(s.value.clone()),
                _ => return Err(self.err(at, "this literal")),
            }),
            ExprKind::Variable(v) => Ex::Var(v.kind.text.clone(), at),
            ExprKind::Parameter(_) => {
                return Err(self.err(at, "parameters (write the value into the query)"))
            }
            ExprKind::List(v) => {
                Ex::List(v.iter().map(|x| self.expr(x)).collect::<Result<_, _>>()?)
            }
            ExprKind::Map(m) => Ex::Map(
                m.iter()
                    .map(|x| Ok((x.key.kind.text.clone(), self.expr(&x.value)?)))
                    .collect::<Result<_, CypherError>>()?,
            ),
            ExprKind::Unary { operator, operand } => match operator.kind {
                UnaryOperator::Plus => self.expr(operand)?,
                UnaryOperator::Minus => Ex::Neg(self.boxed(operand)?),
                UnaryOperator::Not => Ex::Not(self.boxed(operand)?),
                _ => return Err(self.err(at, "this operator")),
            },
            ExprKind::Binary {
                left,
                operator,
                right,
            } => {
                let op =
                    match operator.kind {
                        BinaryOperator::Or => BinOp::Or,
                        BinaryOperator::Xor => BinOp::Xor,
                        BinaryOperator::And => BinOp::And,
                        BinaryOperator::Equal => BinOp::Eq,
                        BinaryOperator::NotEqual => BinOp::Ne,
                        BinaryOperator::Less => BinOp::Lt,
                        BinaryOperator::LessEqual => BinOp::Le,
                        BinaryOperator::Greater => BinOp::Gt,
                        BinaryOperator::GreaterEqual => BinOp::Ge,
                        BinaryOperator::In => BinOp::In,
                        BinaryOperator::StartsWith => BinOp::StartsWith,
                        BinaryOperator::EndsWith => BinOp::EndsWith,
                        BinaryOperator::Contains => BinOp::Contains,
                        BinaryOperator::Add | BinaryOperator::Concat => BinOp::Add,
                        BinaryOperator::Subtract => BinOp::Sub,
                        BinaryOperator::Multiply => BinOp::Mul,
                        BinaryOperator::Divide => BinOp::Div,
                        BinaryOperator::Remainder => BinOp::Mod,
                        BinaryOperator::Power => BinOp::Pow,
                        _ => return Err(self.err(
                            operator.span.start,
                            "this operator (regular expressions are not supported; use CONTAINS)",
                        )),
                    };
                Ex::Bin(op, self.boxed(left)?, self.boxed(right)?)
            }
            ExprKind::Is {
                expression,
                negated,
                predicate,
            } => match predicate {
                IsPredicate::Null => Ex::IsNull(self.boxed(expression)?, *negated),
                IsPredicate::Label(l) => {
                    let names = self
                        .labels(&Some(l.clone()), true)?
                        .into_iter()
                        .map(|x| x.0)
                        .collect();
                    let e = Ex::HasLabel(self.boxed(expression)?, names);
                    if *negated {
                        Ex::Not(Box::new(e))
                    } else {
                        e
                    }
                }
                _ => return Err(self.err(at, "this IS predicate")),
            },
            ExprKind::Property { expression, key } => {
                if matches!(key.kind.text.as_str(), "valid" | "ended_in") {
                    self.history = true;
                }
                Ex::Prop(
                    self.boxed(expression)?,
                    key.kind.text.clone(),
                    key.span.start,
                )
            }
            ExprKind::Index { expression, index } => {
                Ex::Index(self.boxed(expression)?, self.boxed(index)?)
            }
            ExprKind::Function(f) => {
                let name: Vec<String> = f
                    .name
                    .parts
                    .iter()
                    .map(|p| p.kind.text.to_lowercase())
                    .collect();
                let name = name.join(".");
                let distinct = matches!(
                    f.quantifier.as_ref().map(|q| q.kind),
                    Some(SetQuantifier::Distinct)
                );
                let agg = match name.as_str() {
                    "count" => Some(Agg::Count),
                    "collect" => Some(Agg::Collect),
                    "sum" => Some(Agg::Sum),
                    "avg" => Some(Agg::Avg),
                    "min" => Some(Agg::Min),
                    "max" => Some(Agg::Max),
                    _ => None,
                };
                match agg {
                    Some(func) => {
                        let arg = match f.arguments.as_slice() {
                            [a] if matches!(a.kind, ExprKind::Wildcard) && func == Agg::Count => {
                                None
                            }
                            [a] => Some(self.boxed(a)?),
                            _ => {
                                return Err(
                                    self.err(at, &format!("{name} with other than one argument"))
                                )
                            }
                        };
                        let slot = self.slots;
                        self.slots += 1;
                        Ex::Agg {
                            func,
                            distinct,
                            arg,
                            slot,
                        }
                    }
                    None => Ex::Func(
                        name,
                        f.arguments
                            .iter()
                            .map(|a| self.expr(a))
                            .collect::<Result<_, _>>()?,
                        at,
                    ),
                }
            }
            ExprKind::Case(c) => {
                let operand = c.operand.as_ref().map(|o| self.boxed(o)).transpose()?;
                let mut arms = Vec::new();
                for alt in &c.alternatives {
                    let then = self.expr(&alt.then)?;
                    for w in &alt.when {
                        arms.push((self.expr(w)?, then.clone()));
                    }
                }
                let default = c
                    .else_expression
                    .as_ref()
                    .map(|d| self.boxed(d))
                    .transpose()?;
                Ex::Case {
                    operand,
                    arms,
                    default,
                }
            }
            ExprKind::ListComprehension(l) => Ex::Comprehension {
                var: l.variable.kind.text.clone(),
                list: self.boxed(&l.list)?,
                pred: l.predicate.as_ref().map(|p| self.boxed(p)).transpose()?,
                proj: l.projection.as_ref().map(|p| self.boxed(p)).transpose()?,
            },
            ExprKind::Parenthesized(inner) => self.expr(inner)?,
            ExprKind::Pattern(_) | ExprKind::Subquery(_) | ExprKind::PatternComprehension(_) => {
                return Err(self.err(
                    at,
                    "patterns inside expressions (use another MATCH or OPTIONAL MATCH)",
                ))
            }
            _ => return Err(self.err(at, "this expression")),
        })
    }
}
