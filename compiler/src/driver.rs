//! The compile driver: loads the root file and, transitively, what it imports (each file once,
//! however many routes lead to it; cycles and missing files reported at the import that
//! names them), parses each, and runs [`crate::sema`] over the whole when loading and parsing
//! found no errors. Files come through a [`FileLoader`], so tests and embedders can compile
//! from memory.

use std::cell::RefCell;
use std::collections::HashMap;
use std::io;
use std::path::{Component, Path, PathBuf};

use crate::diag::{Code, Diagnostic, Diagnostics};
use crate::ir::Module;
use crate::sema::{self, Limits, ParsedFile, ParsedProgram};
use crate::span::{FileId, SourceFile, SourceMap, Span};
use crate::syntax::ast;

/// Reads source files.
pub trait FileLoader {
    /// The canonical form of `path`: the same for every route to one file. An error when the
    /// file does not exist.
    fn canonicalize(&self, path: &Path) -> io::Result<PathBuf>;
    /// The bytes of the file at a canonical path.
    fn read(&self, path: &Path) -> io::Result<Vec<u8>>;
}

/// Files from the file system.
#[derive(Debug, Clone, Copy, Default)]
pub struct FsLoader;

impl FileLoader for FsLoader {
    fn canonicalize(&self, path: &Path) -> io::Result<PathBuf> {
        std::fs::canonicalize(path)
    }

    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        std::fs::read(path)
    }
}

/// Files from memory, by path (for tests and embedders). Paths are normalized lexically
/// (`a/./b/../c` is `a/c`); every read is recorded.
#[derive(Debug, Default)]
pub struct MemoryLoader {
    files: HashMap<PathBuf, Vec<u8>>,
    reads: RefCell<Vec<PathBuf>>,
}

impl MemoryLoader {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds (or replaces) a file.
    pub fn insert(&mut self, path: impl AsRef<Path>, bytes: impl Into<Vec<u8>>) -> &mut Self {
        self.files.insert(normalize(path.as_ref()), bytes.into());
        self
    }

    /// Every path read so far, in order.
    pub fn reads(&self) -> Vec<PathBuf> {
        self.reads.borrow().clone()
    }
}

impl FileLoader for MemoryLoader {
    fn canonicalize(&self, path: &Path) -> io::Result<PathBuf> {
        let path = normalize(path);
        if self.files.contains_key(&path) {
            Ok(path)
        } else {
            Err(io::Error::new(io::ErrorKind::NotFound, "no such file"))
        }
    }

    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        self.reads.borrow_mut().push(path.to_path_buf());
        self.files
            .get(&normalize(path))
            .cloned()
            .ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "no such file"))
    }
}

/// `path` with `.` dropped and `..` applied lexically; leading `..` kept (`../../a` stays
/// so, where popping them would shorten it). Scene files resolve their paths with it too.
pub fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                let ends_in_parent =
                    matches!(out.components().next_back(), Some(Component::ParentDir));
                if ends_in_parent || !out.pop() {
                    out.push("..");
                }
            }
            other => out.push(other.as_os_str()),
        }
    }
    out
}

/// The parser's entry point: bytes of one file to its AST (`None` when nothing usable was
/// parsed) and the lexical and syntax diagnostics.
pub type ParseFn = fn(FileId, &[u8]) -> (Option<ast::File>, Diagnostics);

/// The result of compiling one root file.
#[derive(Debug)]
pub struct Compilation {
    /// Every file loaded (the root first), for rendering diagnostics.
    pub sources: SourceMap,
    /// The checked surfaces of the root file; `Some` exactly when there are no errors.
    pub module: Option<Module>,
    pub diagnostics: Diagnostics,
}

impl Compilation {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.has_errors()
    }
}

/// Compiles with a given loader, parser and limits.
pub struct Compiler<L: FileLoader> {
    pub loader: L,
    pub parse: ParseFn,
    pub limits: Limits,
}

/// Compiles the file at `path` from the file system.
pub fn compile_path(path: impl AsRef<Path>) -> Compilation {
    Compiler::new(FsLoader).compile_path(path.as_ref())
}

/// Compiles source text held in memory; its imports resolve relative to the current
/// directory.
pub fn compile_source(name: &str, text: &str) -> Compilation {
    let base = std::env::current_dir().unwrap_or_default();
    Compiler::new(FsLoader).compile_source_in(name, text, &base)
}

impl<L: FileLoader> Compiler<L> {
    /// A compiler with the language's parser and the default limits.
    pub fn new(loader: L) -> Self {
        Self::with_parser(loader, crate::syntax::parse)
    }

    pub fn with_parser(loader: L, parse: ParseFn) -> Self {
        Compiler {
            loader,
            parse,
            limits: Limits::default(),
        }
    }

    /// Compiles the file at `path` (as the user named it).
    pub fn compile_path(&self, path: &Path) -> Compilation {
        self.compile_path_into(path, SourceMap::new())
    }

    /// Compiles the file at `path` with its files appended to `sources`, whose files keep
    /// their ids: diagnostics of an enclosing document (a scene file) and of the shader then
    /// render from one map. The root file is the first one added.
    pub fn compile_path_into(&self, path: &Path, sources: SourceMap) -> Compilation {
        let name = path.display().to_string();
        let mut load = Loading::new(self, sources);
        let canonical = self.loader.canonicalize(path);
        let bytes = canonical
            .as_ref()
            .map_err(|e| io::Error::new(e.kind(), e.to_string()))
            .and_then(|p| self.loader.read(p));
        match (canonical, bytes) {
            (Ok(canonical), Ok(bytes)) => {
                let dir = canonical
                    .parent()
                    .map(Path::to_path_buf)
                    .unwrap_or_default();
                load.load(name, Some(canonical), dir, &bytes);
            }
            (_, Err(e)) => {
                let id = load.sources.add(SourceFile::new(name.clone(), None, ""));
                load.diags.push(Diagnostic::new(
                    Code::ImportNotFound,
                    Span::new(id, 0, 0),
                    format!("cannot read `{name}`: {e}"),
                ));
            }
            (Err(_), Ok(_)) => unreachable!("read needs a canonical path"),
        }
        load.finish()
    }

    /// Compiles a root file whose bytes the caller has read (standard input, a named pipe,
    /// a file read once); `canonical` is its path on disk when it has one, and its imports
    /// are looked up relative to `base_dir`. Bytes that are not UTF-8 are reported (E0001).
    pub fn compile_bytes_in(
        &self,
        name: &str,
        canonical: Option<PathBuf>,
        base_dir: &Path,
        bytes: &[u8],
    ) -> Compilation {
        let mut load = Loading::new(self, SourceMap::new());
        load.load(name.to_string(), canonical, base_dir.to_path_buf(), bytes);
        load.finish()
    }

    /// Compiles source text held in memory; its imports are looked up relative to `base_dir`.
    pub fn compile_source_in(&self, name: &str, text: &str, base_dir: &Path) -> Compilation {
        self.compile_source_into(name, text, base_dir, SourceMap::new())
    }

    /// [`Compiler::compile_source_in`] with its files appended to `sources` (see
    /// [`Compiler::compile_path_into`]).
    pub fn compile_source_into(
        &self,
        name: &str,
        text: &str,
        base_dir: &Path,
        sources: SourceMap,
    ) -> Compilation {
        let mut load = Loading::new(self, sources);
        load.load(
            name.to_string(),
            None,
            base_dir.to_path_buf(),
            text.as_bytes(),
        );
        load.finish()
    }
}

/// The state of loading one compilation's files.
struct Loading<'c, L: FileLoader> {
    compiler: &'c Compiler<L>,
    sources: SourceMap,
    diags: Diagnostics,
    files: Vec<ParsedFile>,
    /// The directory each file's imports are relative to.
    dirs: Vec<PathBuf>,
    by_path: HashMap<PathBuf, usize>,
    /// The files being loaded, root first: an import of one of them closes a cycle.
    stack: Vec<usize>,
}

impl<'c, L: FileLoader> Loading<'c, L> {
    fn new(compiler: &'c Compiler<L>, sources: SourceMap) -> Self {
        Loading {
            compiler,
            sources,
            diags: Diagnostics::new(),
            files: Vec::new(),
            dirs: Vec::new(),
            by_path: HashMap::new(),
            stack: Vec::new(),
        }
    }

    /// Adds, parses and (recursively) imports one file; returns its index.
    fn load(&mut self, name: String, path: Option<PathBuf>, dir: PathBuf, bytes: &[u8]) -> usize {
        let text = String::from_utf8_lossy(bytes).into_owned();
        let id = self
            .sources
            .add(SourceFile::new(name.clone(), path.clone(), text));
        let (ast, parse_diags) = (self.compiler.parse)(id, bytes);
        self.diags.extend(parse_diags);
        let index = self.files.len();
        self.files.push(ParsedFile {
            id,
            name,
            ast: ast.unwrap_or(ast::File { items: Vec::new() }),
            imports: Vec::new(),
        });
        self.dirs.push(dir);
        if let Some(p) = path {
            self.by_path.insert(p, index);
        }
        self.stack.push(index);
        let imports: Vec<ast::Import> = self.files[index]
            .ast
            .items
            .iter()
            .filter_map(|item| match item {
                ast::Item::Import(i) => Some(i.clone()),
                _ => None,
            })
            .collect();
        for import in imports {
            if let Some(target) = self.import(index, &import)
                && !self.files[index].imports.contains(&target)
            {
                self.files[index].imports.push(target);
            }
        }
        self.stack.pop();
        index
    }

    /// Resolves and loads the file `import` (in file `from`) names.
    fn import(&mut self, from: usize, import: &ast::Import) -> Option<usize> {
        let target = self.dirs[from].join(&import.path);
        let display = display_name(&self.files[from].name, &import.path);
        let canonical = match self.compiler.loader.canonicalize(&target) {
            Ok(p) => p,
            Err(e) => {
                self.diags
                    .push(not_found(import, &display, &self.files[from].name, &e));
                return None;
            }
        };
        if let Some(&index) = self.by_path.get(&canonical) {
            if let Some(pos) = self.stack.iter().position(|&f| f == index) {
                let mut chain: Vec<String> = self.stack[pos..]
                    .iter()
                    .map(|&f| format!("`{}`", self.files[f].name))
                    .collect();
                chain.push(format!("`{}`", self.files[index].name));
                self.diags.push(
                    Diagnostic::new(
                        Code::ImportCycle,
                        import.path_span,
                        format!("import cycle: {}", chain.join(" imports ")),
                    )
                    .with_label("this import closes the cycle")
                    .with_note(
                        "files may not import each other; move what both need into a third file",
                    ),
                );
                return None;
            }
            return Some(index);
        }
        let bytes = match self.compiler.loader.read(&canonical) {
            Ok(b) => b,
            Err(e) => {
                self.diags
                    .push(not_found(import, &display, &self.files[from].name, &e));
                return None;
            }
        };
        let dir = canonical
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let before = self.diags.iter().count();
        let index = self.load(display, Some(canonical), dir, &bytes);
        if std::str::from_utf8(&bytes).is_err() {
            self.label_encoding_errors(before, import);
        }
        Some(index)
    }

    /// Points the encoding errors of a just-loaded file back at the import that loaded it.
    fn label_encoding_errors(&mut self, first: usize, import: &ast::Import) {
        let all = std::mem::take(&mut self.diags).into_vec();
        for (i, mut d) in all.into_iter().enumerate() {
            if i >= first && d.code == Code::NotUtf8 {
                d = d.with_secondary(import.path_span, "imported here");
            }
            self.diags.push(d);
        }
    }

    fn finish(self) -> Compilation {
        let Loading {
            compiler,
            sources,
            mut diags,
            files,
            ..
        } = self;
        if diags.has_errors() || files.is_empty() {
            return Compilation {
                sources,
                module: None,
                diagnostics: diags,
            };
        }
        let program = ParsedProgram { files, root: 0 };
        let (module, sema_diags) = sema::analyze_with(&program, &compiler.limits);
        diags.extend(sema_diags);
        let module = (!diags.has_errors()).then_some(module);
        Compilation {
            sources,
            module,
            diagnostics: diags,
        }
    }
}

/// How diagnostics name an imported file: its path relative to the importer's name.
fn display_name(importer: &str, path: &str) -> String {
    let dir = Path::new(importer).parent().unwrap_or(Path::new(""));
    normalize(&dir.join(path)).display().to_string()
}

fn not_found(import: &ast::Import, display: &str, importer: &str, e: &io::Error) -> Diagnostic {
    let reason = match e.kind() {
        io::ErrorKind::NotFound => "no such file".to_string(),
        _ => e.to_string(),
    };
    Diagnostic::new(
        Code::ImportNotFound,
        import.path_span,
        format!("cannot import `{display}`: {reason}"),
    )
    .with_label("imported here")
    .with_note(format!(
        "an import's path is relative to the importing file, `{importer}`"
    ))
}
