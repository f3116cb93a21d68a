//! The front end's first stage: source text → tokens (logos) → AST (lalrpop), with a byte
//! span on every token and node and a coded diagnostic for every lexical or syntax error.

pub mod ast;
