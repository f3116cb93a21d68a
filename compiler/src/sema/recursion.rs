//! Recursion detection. Every call is inlined, so a function that calls itself, directly or
//! through others, can never be compiled: the call graph (each `fn` to the functions its body
//! calls, resolved in its own file) must be acyclic. Each cycle is reported once (E0501), at
//! the call that closes it, naming the chain (`` `f` calls `g` calls `f` ``).

use std::collections::HashSet;

use super::ParsedProgram;
use super::items::{ItemId, ItemKind, Items};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::span::Span;
use crate::syntax::ast::{self, Block, Expr, ExprKind, StmtKind};

/// The functions that lie on a cycle of the call graph (reported here).
pub fn find_recursion(
    program: &ParsedProgram,
    items: &Items,
    diags: &mut Diagnostics,
) -> HashSet<ItemId> {
    let mut functions = Vec::new();
    for (file, f) in program.files.iter().enumerate() {
        for (index, item) in f.ast.items.iter().enumerate() {
            if let ast::Item::Function(func) = item {
                let id = ItemId { file, index };
                // Only the definition the tables kept (not a duplicate) is a node.
                if items.lookup(file, &func.name.name).contains(&id) {
                    functions.push((id, func));
                }
            }
        }
    }
    let callees = |id: ItemId, func: &ast::Function| {
        let mut calls = Vec::new();
        block_calls(&func.body, &mut calls);
        calls
            .into_iter()
            .filter_map(|(name, span)| match items.lookup(id.file, name) {
                [callee] if matches!(items.get(*callee), ItemKind::Function(_)) => {
                    Some((*callee, span))
                }
                _ => None,
            })
            .collect::<Vec<_>>()
    };
    let graph: Vec<(ItemId, Vec<(ItemId, Span)>)> = functions
        .iter()
        .map(|(id, func)| (*id, callees(*id, func)))
        .collect();

    let mut search = Search {
        graph: &graph,
        items,
        state: vec![State::New; graph.len()],
        stack: Vec::new(),
        recursive: HashSet::new(),
        diags,
    };
    for node in 0..graph.len() {
        search.visit(node);
    }
    search.recursive
}

#[derive(Clone, Copy, PartialEq)]
enum State {
    New,
    OnStack,
    Done,
}

struct Search<'a, 'p> {
    graph: &'a [(ItemId, Vec<(ItemId, Span)>)],
    items: &'a Items<'p>,
    state: Vec<State>,
    stack: Vec<usize>,
    recursive: HashSet<ItemId>,
    diags: &'a mut Diagnostics,
}

impl Search<'_, '_> {
    fn node_of(&self, id: ItemId) -> Option<usize> {
        self.graph.iter().position(|(n, _)| *n == id)
    }

    fn visit(&mut self, node: usize) {
        if self.state[node] != State::New {
            return;
        }
        self.state[node] = State::OnStack;
        self.stack.push(node);
        for &(callee, span) in &self.graph[node].1 {
            let Some(next) = self.node_of(callee) else {
                continue;
            };
            match self.state[next] {
                State::New => self.visit(next),
                State::OnStack => self.report(next, span),
                State::Done => {}
            }
        }
        self.stack.pop();
        self.state[node] = State::Done;
    }

    /// The call at `span` (in the function on top of the stack) closes a cycle back to `to`.
    fn report(&mut self, to: usize, span: Span) {
        let start = self.stack.iter().position(|&n| n == to).unwrap_or(0);
        let cycle: Vec<usize> = self.stack[start..].to_vec();
        let mut chain: Vec<String> = cycle
            .iter()
            .map(|&n| format!("`{}`", self.items.name(self.graph[n].0).name))
            .collect();
        chain.push(format!("`{}`", self.items.name(self.graph[to].0).name));
        for &n in &cycle {
            self.recursive.insert(self.graph[n].0);
        }
        let mut d = Diagnostic::new(
            Code::Recursion,
            span,
            format!("recursion: {}", chain.join(" calls ")),
        )
        .with_label("this call closes the cycle")
        .with_note("every function is inlined, so none may call itself, directly or not");
        for &n in &cycle {
            let name = self.items.name(self.graph[n].0);
            d = d.with_secondary(name.span, format!("`{}` is defined here", name.name));
        }
        self.diags.push(d);
    }
}

fn block_calls<'a>(block: &'a Block, out: &mut Vec<(&'a str, Span)>) {
    for stmt in &block.stmts {
        match &stmt.kind {
            StmtKind::Let { value, .. }
            | StmtKind::Var { value, .. }
            | StmtKind::Assign { value, .. }
            | StmtKind::Return { value } => expr_calls(value, out),
            StmtKind::If {
                cond,
                then,
                otherwise,
            } => {
                expr_calls(cond, out);
                block_calls(then, out);
                if let Some(b) = otherwise {
                    block_calls(b, out);
                }
            }
            StmtKind::For {
                start, end, body, ..
            } => {
                expr_calls(start, out);
                expr_calls(end, out);
                block_calls(body, out);
            }
            StmtKind::Block(b) => block_calls(b, out),
        }
    }
}

fn expr_calls<'a>(expr: &'a Expr, out: &mut Vec<(&'a str, Span)>) {
    match &expr.kind {
        ExprKind::Int(_) | ExprKind::Float(_) | ExprKind::Bool(_) | ExprKind::Name(_) => {}
        ExprKind::Construct { args, .. } => args.iter().for_each(|a| expr_calls(a, out)),
        ExprKind::Call { callee, args } => {
            out.push((&callee.name, expr.span));
            args.iter().for_each(|a| expr_calls(a, out));
        }
        ExprKind::Swizzle { base, .. } => expr_calls(base, out),
        ExprKind::Unary { operand, .. } => expr_calls(operand, out),
        ExprKind::Binary { lhs, rhs, .. } => {
            expr_calls(lhs, out);
            expr_calls(rhs, out);
        }
        ExprKind::Paren(inner) => expr_calls(inner, out),
    }
}
