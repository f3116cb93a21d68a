//! The item tables: which functions, constants and surfaces each file defines and sees. A
//! file sees its own items and those of the files it imports directly (not re-exported
//! further). Two definitions of one name in a file are an error there (E0201); two visible
//! items of one name from different files are an error where the name is used (E0202, see
//! [`Items::ambiguity`]).

use std::collections::HashMap;

use super::{ParsedProgram, names};
use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::span::Span;
use crate::syntax::ast;

/// An item: the file (index into [`ParsedProgram::files`]) and its position in that file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ItemId {
    pub file: usize,
    pub index: usize,
}

/// What an item is.
#[derive(Debug, Clone, Copy)]
pub enum ItemKind<'p> {
    Function(&'p ast::Function),
    Const(&'p ast::Const),
    Surface(&'p ast::Surface),
}

impl ItemKind<'_> {
    pub fn describe(&self) -> &'static str {
        match self {
            ItemKind::Function(_) => "a function",
            ItemKind::Const(_) => "a constant",
            ItemKind::Surface(_) => "a surface",
        }
    }
}

pub struct Items<'p> {
    program: &'p ParsedProgram,
    /// Per file: every visible name and the distinct items that define it.
    visible: Vec<HashMap<&'p str, Vec<ItemId>>>,
}

impl<'p> Items<'p> {
    pub fn build(program: &'p ParsedProgram, diags: &mut Diagnostics) -> Self {
        let own: Vec<HashMap<&'p str, ItemId>> = program
            .files
            .iter()
            .enumerate()
            .map(|(file, f)| own_items(file, &f.ast, diags))
            .collect();
        let visible = program
            .files
            .iter()
            .enumerate()
            .map(|(file, f)| {
                let mut seen: HashMap<&'p str, Vec<ItemId>> = HashMap::new();
                for source in std::iter::once(file).chain(f.imports.iter().copied()) {
                    for (&name, &id) in &own[source] {
                        let ids = seen.entry(name).or_default();
                        if !ids.contains(&id) {
                            ids.push(id);
                        }
                    }
                }
                for ids in seen.values_mut() {
                    ids.sort();
                }
                seen
            })
            .collect();
        Items { program, visible }
    }

    pub fn get(&self, id: ItemId) -> ItemKind<'p> {
        match &self.program.files[id.file].ast.items[id.index] {
            ast::Item::Function(f) => ItemKind::Function(f),
            ast::Item::Const(c) => ItemKind::Const(c),
            ast::Item::Surface(s) => ItemKind::Surface(s),
            ast::Item::Import(_) => unreachable!("imports are not in the item tables"),
        }
    }

    pub fn name(&self, id: ItemId) -> &'p ast::Ident {
        match self.get(id) {
            ItemKind::Function(f) => &f.name,
            ItemKind::Const(c) => &c.name,
            ItemKind::Surface(s) => &s.name,
        }
    }

    /// The items of this name visible in `file`.
    pub fn lookup(&self, file: usize, name: &str) -> &[ItemId] {
        self.visible[file].get(name).map_or(&[], Vec::as_slice)
    }

    /// Every name visible in `file` (for suggestions).
    pub fn visible_names(&self, file: usize) -> impl Iterator<Item = &'p str> + '_ {
        self.visible[file].keys().copied()
    }

    /// The E0202 for a use of `name` at `span` that more than one item defines.
    pub fn ambiguity(&self, name: &str, span: Span, ids: &[ItemId]) -> Diagnostic {
        let files: Vec<String> = ids
            .iter()
            .map(|id| format!("`{}`", self.program.files[id.file].name))
            .collect();
        let mut d = Diagnostic::new(
            Code::AmbiguousName,
            span,
            format!("`{name}` is defined in {}", join_and(&files)),
        )
        .with_label("which one is meant is ambiguous")
        .with_note("rename one of the definitions");
        for id in ids {
            d = d.with_secondary(
                self.name(*id).span,
                format!("{} `{name}` is defined here", self.get(*id).describe()),
            );
        }
        d
    }
}

fn own_items<'p>(
    file: usize,
    ast: &'p ast::File,
    diags: &mut Diagnostics,
) -> HashMap<&'p str, ItemId> {
    let mut own: HashMap<&'p str, ItemId> = HashMap::new();
    let mut first_spans: HashMap<&'p str, Span> = HashMap::new();
    for (index, item) in ast.items.iter().enumerate() {
        let (ident, what) = match item {
            ast::Item::Function(f) => (&f.name, "function"),
            ast::Item::Const(c) => (&c.name, "constant"),
            ast::Item::Surface(s) => (&s.name, "surface"),
            ast::Item::Import(_) => continue,
        };
        if let Some(d) = names::shadowing(ident, what) {
            diags.push(d);
            continue;
        }
        if let Some(&first) = first_spans.get(ident.name.as_str()) {
            diags.push(
                Diagnostic::new(
                    Code::DuplicateDefinition,
                    ident.span,
                    format!("`{}` is defined twice in this file", ident.name),
                )
                .with_label("defined again here")
                .with_secondary(first, "first defined here"),
            );
            continue;
        }
        first_spans.insert(&ident.name, ident.span);
        own.insert(&ident.name, ItemId { file, index });
    }
    own
}

/// `a`, `a and b`, `a, b and c`.
pub fn join_and(parts: &[String]) -> String {
    match parts {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}
