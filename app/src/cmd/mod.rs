//! One module per `tutor` command, named after it. Commands build what they
//! run through `crate::wiring` and never import each other, except
//! `session`, which hands a live session to `interactive`.

pub mod ask;
pub mod eval;
pub mod face;
pub mod forget;
pub mod graph;
pub mod interactive;
pub mod listen;
pub mod memory;
pub mod models;
pub mod pose;
pub mod poses;
pub mod say;
pub mod session;
