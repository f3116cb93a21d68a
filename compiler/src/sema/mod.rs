//! Semantic analysis: AST → IR. Name resolution across imports, type checking with
//! broadcasting, uniform/varying inference, constant evaluation, inlining of every `fn`,
//! unrolling of every `for`, if-conversion of every `if`, and dead-code removal.
//!
//! The driver ([`crate::driver`]) loads and parses the files and hands sema a [`ParsedProgram`]:
//! every file with its direct imports resolved. [`analyze`] then
//!
//! 1. builds the item tables ([`items`]: duplicates, ambiguity, reserved names),
//! 2. finds recursion in the call graph ([`recursion`]), since every call is inlined,
//! 3. checks each body's paths statically ([`flow`]: missing returns, unreachable code),
//! 4. evaluates every `const` ([`consts`]), checks every `fn` body on its own (so that a
//!    function nobody calls is still checked), and lowers every surface ([`lower`]) into a
//!    straight-line IR, which [`crate::ir::dce`] then prunes to what the output depends on.
//!
//! Which surfaces are output: those of the root file. The surfaces of imported files are
//! checked (their errors are reported) but not part of the [`Module`]: an import contributes
//! functions and constants.

mod deriv;
mod emit;
mod flow;
mod fold;
mod items;
mod limits;
mod lower;
mod names;
mod params;
mod recursion;
mod val;

#[cfg(test)]
mod tests;

use crate::diag::Diagnostics;
use crate::ir::Module;
use crate::span::FileId;
use crate::syntax::ast;

pub use limits::Limits;

/// One parsed file of a compilation.
#[derive(Debug, Clone)]
pub struct ParsedFile {
    pub id: FileId,
    /// The name diagnostics use for it.
    pub name: String,
    pub ast: ast::File,
    /// Indices (into [`ParsedProgram::files`]) of the files it imports directly, each once.
    pub imports: Vec<usize>,
}

/// Every file of a compilation: the root and what it imports, transitively.
#[derive(Debug, Clone)]
pub struct ParsedProgram {
    pub files: Vec<ParsedFile>,
    /// Index of the file whose surfaces are compiled.
    pub root: usize,
}

impl ParsedProgram {
    /// A program of one file that imports nothing.
    pub fn single(id: FileId, name: impl Into<String>, ast: ast::File) -> ParsedProgram {
        ParsedProgram {
            files: vec![ParsedFile {
                id,
                name: name.into(),
                ast,
                imports: Vec::new(),
            }],
            root: 0,
        }
    }
}

/// Checks the program and lowers the root file's surfaces. The module holds the surfaces
/// that compiled without errors; the diagnostics say what is wrong with the others.
pub fn analyze(program: &ParsedProgram) -> (Module, Diagnostics) {
    analyze_with(program, &Limits::default())
}

/// [`analyze`] with explicit unrolling and size limits.
pub fn analyze_with(program: &ParsedProgram, limits: &Limits) -> (Module, Diagnostics) {
    let mut diags = Diagnostics::new();
    let items = items::Items::build(program, &mut diags);
    let recursive = recursion::find_recursion(program, &items, &mut diags);
    for file in &program.files {
        flow::check_file(&file.ast, &mut diags);
    }
    let mut lowerer = lower::Lowerer::new(items, recursive, limits.clone(), diags);
    let mut module = Module::default();
    for (index, file) in program.files.iter().enumerate() {
        for (item_index, item) in file.ast.items.iter().enumerate() {
            let id = items::ItemId {
                file: index,
                index: item_index,
            };
            match item {
                ast::Item::Const(_) => {
                    lowerer.const_value(id, None);
                }
                ast::Item::Function(f) => lowerer.check_function(index, f),
                ast::Item::Surface(s) => {
                    if let Some(surface) = lowerer.surface(index, s)
                        && index == program.root
                    {
                        module.surfaces.push(surface);
                    }
                }
                ast::Item::Import(_) => {}
            }
        }
    }
    (module, lowerer.finish())
}
