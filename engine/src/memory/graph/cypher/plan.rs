//! The subset of openCypher that the executor runs, compiled from the
//! `open-cypher` syntax tree. Compilation refuses write clauses and features
//! the executor does not have, naming them and their position, and the
//! validator checks every label, type and property against the schema.

use super::value::Val;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dir {
    Out,
    In,
    Either,
}

#[derive(Debug, Clone, PartialEq)]
pub struct NodePat {
    pub var: Option<String>,
    pub labels: Vec<(String, usize)>,
    pub props: Vec<(String, Ex, usize)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RelPat {
    pub var: Option<String>,
    pub types: Vec<(String, usize)>,
    pub dir: Dir,
    pub props: Vec<(String, Ex, usize)>,
    pub min: usize,
    pub max: usize,
}

#[derive(Debug, Clone, PartialEq)]
pub struct PathPat {
    pub var: Option<String>,
    pub start: NodePat,
    pub steps: Vec<(RelPat, NodePat)>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Projection {
    pub distinct: bool,
    pub star: bool,
    pub items: Vec<(Ex, String)>,
    pub order: Vec<(Ex, bool)>,
    pub skip: Option<Ex>,
    pub limit: Option<Ex>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Clause {
    Match {
        optional: bool,
        patterns: Vec<PathPat>,
        filter: Option<Ex>,
    },
    Unwind {
        list: Ex,
        var: String,
    },
    With {
        proj: Projection,
        filter: Option<Ex>,
    },
    Return(Projection),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BinOp {
    Or,
    Xor,
    And,
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
    In,
    StartsWith,
    EndsWith,
    Contains,
    Add,
    Sub,
    Mul,
    Div,
    Mod,
    Pow,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Agg {
    Count,
    Collect,
    Sum,
    Avg,
    Min,
    Max,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Ex {
    Lit(Val),
    Var(String, usize),
    Prop(Box<Ex>, String, usize),
    List(Vec<Ex>),
    Map(Vec<(String, Ex)>),
    Not(Box<Ex>),
    Neg(Box<Ex>),
    Bin(BinOp, Box<Ex>, Box<Ex>),
    IsNull(Box<Ex>, bool),
    HasLabel(Box<Ex>, Vec<String>),
    Func(String, Vec<Ex>, usize),
    /// Aggregate number `slot` of its projection.
    Agg {
        func: Agg,
        distinct: bool,
        arg: Option<Box<Ex>>,
        slot: usize,
    },
    Case {
        operand: Option<Box<Ex>>,
        arms: Vec<(Ex, Ex)>,
        default: Option<Box<Ex>>,
    },
    Index(Box<Ex>, Box<Ex>),
    /// `[x IN list WHERE pred | proj]`
    Comprehension {
        var: String,
        list: Box<Ex>,
        pred: Option<Box<Ex>>,
        proj: Option<Box<Ex>>,
    },
}

impl Ex {
    pub fn has_agg(&self) -> bool {
        let mut found = false;
        self.walk(&mut |e| found |= matches!(e, Ex::Agg { .. }));
        found
    }

    pub fn walk(&self, f: &mut dyn FnMut(&Ex)) {
        f(self);
        match self {
            Ex::Prop(e, ..) | Ex::Not(e) | Ex::Neg(e) | Ex::IsNull(e, _) | Ex::HasLabel(e, _) => {
                e.walk(f)
            }
            Ex::List(v) | Ex::Func(_, v, _) => v.iter().for_each(|e| e.walk(f)),
            Ex::Map(v) => v.iter().for_each(|(_, e)| e.walk(f)),
            Ex::Bin(_, a, b) | Ex::Index(a, b) => {
                a.walk(f);
                b.walk(f);
            }
            Ex::Agg { arg: Some(a), .. } => a.walk(f),
            Ex::Case {
                operand,
                arms,
                default,
            } => {
                if let Some(o) = operand {
                    o.walk(f);
                }
                for (w, t) in arms {
                    w.walk(f);
                    t.walk(f);
                }
                if let Some(d) = default {
                    d.walk(f);
                }
            }
            Ex::Comprehension {
                list, pred, proj, ..
            } => {
                list.walk(f);
                if let Some(p) = pred {
                    p.walk(f);
                }
                if let Some(p) = proj {
                    p.walk(f);
                }
            }
            _ => {}
        }
    }
}

/// A compiled query: one or more branches joined by UNION.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub branches: Vec<Vec<Clause>>,
    pub union_all: bool,
    /// The query mentions `valid` or `ended_in`: it asks for history, so
    /// facts that are no longer valid are not hidden.
    pub history: bool,
}
