//! Limits on a query's size and nesting, checked on its tokens before it is
//! parsed. The `open-cypher` parser is table-driven and does not recurse,
//! but the tree it builds does: dropping it, compiling it, validating it and
//! evaluating it each take one stack frame (or several) per level, so a query
//! of 20,000 chained `+ 1` overflowed the stack. The tokens are read with
//! the same lexer as the parser's, so strings and comments do not count.

use super::CypherError;
use open_cypher::{Keyword, TokenKind};

/// Longest query accepted, in bytes. Queries written by people and by the
/// model are well under 2 KiB; 64 KiB leaves room for long `IN [...]` lists
/// while keeping what one query can make the lexer and parser do small.
pub const MAX_QUERY_BYTES: usize = 64 * 1024;

/// Deepest nesting a query may have, counting every operator in a chain and
/// every bracket (so an overestimate of the tree's depth). 200 levels run in
/// a 2 MiB thread stack even in a debug build (a test proves it), and a real
/// query's chain of conditions is a few tens at most.
pub const MAX_EXPR_DEPTH: usize = 200;

#[derive(Clone, Copy, PartialEq)]
enum Open {
    Paren,
    Bracket,
    Brace,
    Case,
}

struct Level {
    open: Option<Open>,
    /// Depth of the enclosing expression where this bracket opened.
    base: usize,
    /// Operators since the last separator at this level.
    ops: usize,
}

/// Refuses a query longer than [`MAX_QUERY_BYTES`] or nested deeper than
/// [`MAX_EXPR_DEPTH`], naming where it goes too deep.
pub fn check(src: &str) -> Result<(), CypherError> {
    if src.len() > MAX_QUERY_BYTES {
        return Err(CypherError::TooLong {
            bytes: src.len(),
            max: MAX_QUERY_BYTES,
        });
    }
    let lexed = open_cypher::lex(src);
    let mut stack = vec![Level {
        open: None,
        base: 0,
        ops: 0,
    }];
    let mut after_dot = false;
    // Whether the last token ended an operand: a clause keyword is a
    // separator only there (`RETURN order + order` uses it as a name).
    let mut after_operand = false;
    for t in lexed.tokens.iter().filter(|t| !t.is_trivia()) {
        // `n.end`, `n.case`: a keyword after a dot is a property name.
        let kind = match t.kind {
            TokenKind::Keyword(_) if after_dot => TokenKind::Identifier,
            k => k,
        };
        after_dot = kind == TokenKind::Dot;
        let top = stack.last_mut().expect("the outermost level stays");
        let role = role(kind, after_operand, top.open);
        after_operand = matches!(role, Role::Operand | Role::Close);
        match role {
            Role::Open(open) => {
                let base = top.base + top.ops + 1;
                stack.push(Level {
                    open: Some(open),
                    base,
                    ops: 0,
                });
            }
            Role::Close => {
                stack.pop();
                // `f(x)[0].a`: what follows a bracket nests on it.
                stack.last_mut().expect("the outermost level stays").ops += 1;
            }
            Role::Separator => top.ops = 0,
            Role::Operator => top.ops += 1,
            Role::Operand => {}
        }
        let top = stack.last().expect("the outermost level stays");
        let depth = top.base + top.ops;
        if depth > MAX_EXPR_DEPTH {
            let (line, col) = super::line_col(src, t.span.start);
            return Err(CypherError::TooDeep {
                line,
                col,
                max: MAX_EXPR_DEPTH,
            });
        }
    }
    Ok(())
}

#[derive(Clone, Copy)]
enum Role {
    Open(Open),
    /// Closes the innermost open bracket (only a matching closer does: one
    /// that does not match is the parser's to report, and popping on it
    /// could only make the estimate smaller).
    Close,
    Separator,
    Operator,
    Operand,
}

fn role(k: TokenKind, after_operand: bool, innermost: Option<Open>) -> Role {
    use Keyword::*;
    let closes = |o: Open| {
        if innermost == Some(o) {
            Role::Close
        } else {
            Role::Operand
        }
    };
    match k {
        TokenKind::LeftParen => Role::Open(Open::Paren),
        TokenKind::LeftBracket => Role::Open(Open::Bracket),
        TokenKind::LeftBrace => Role::Open(Open::Brace),
        TokenKind::Keyword(Case) => Role::Open(Open::Case),
        TokenKind::RightParen => closes(Open::Paren),
        TokenKind::RightBracket => closes(Open::Bracket),
        TokenKind::RightBrace => closes(Open::Brace),
        TokenKind::Keyword(End) => closes(Open::Case),
        TokenKind::Comma | TokenKind::Semicolon | TokenKind::Pipe => Role::Separator,
        TokenKind::Keyword(
            Match | Optional | Where | With | Return | Unwind | Order | By | Skip | Limit | Union
            | As | When | Then | Else,
        ) if after_operand => Role::Separator,
        k if operator(k) => Role::Operator,
        _ => Role::Operand,
    }
}

/// Tokens that put one more level in the tree: operators, property access,
/// and the arrows of a pattern.
fn operator(k: TokenKind) -> bool {
    use TokenKind::*;
    match k {
        Plus | Minus | Star | Slash | Percent | Caret | Bang | Equal | NotEqual | Less
        | LessEqual | Greater | GreaterEqual | RegexMatch | Dot | DoublePipe | LeftArrow
        | RightArrow => true,
        Keyword(kw) => matches!(
            kw,
            open_cypher::Keyword::And
                | open_cypher::Keyword::Or
                | open_cypher::Keyword::Xor
                | open_cypher::Keyword::Not
                | open_cypher::Keyword::In
                | open_cypher::Keyword::Is
                | open_cypher::Keyword::Starts
                | open_cypher::Keyword::Ends
                | open_cypher::Keyword::Contains
        ),
        _ => false,
    }
}
