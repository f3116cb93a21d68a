//! Checks of the code base's own standards: every Rust module opens with a `//!` doc saying
//! its role, and every source folder appears in its crate's module map (`src/README.md`).

use std::fs;
use std::path::{Path, PathBuf};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn every_module_opens_with_a_doc_comment() {
    let mut files = Vec::new();
    for krate in ["compiler/src", "runtime/src", "tests/src", "examples/src"] {
        let dir = workspace().join(krate);
        if dir.exists() {
            rust_files(&dir, &mut files);
        }
    }
    assert!(files.len() > 10, "found only {} files", files.len());
    let missing: Vec<_> = files
        .iter()
        .filter(|f| {
            let text = fs::read_to_string(f).unwrap();
            !text.trim_start().starts_with("//!")
        })
        .map(|f| f.strip_prefix(workspace()).unwrap().display().to_string())
        .collect();
    assert!(
        missing.is_empty(),
        "modules without a `//!` doc: {missing:?}"
    );
}

#[test]
fn every_source_folder_is_in_the_module_map() {
    for krate in ["compiler", "runtime"] {
        let src = workspace().join(krate).join("src");
        let map = fs::read_to_string(src.join("README.md"))
            .unwrap_or_else(|_| panic!("{krate}/src/README.md is missing"));
        let mut dirs = Vec::new();
        collect_dirs(&src, &src, &mut dirs);
        let missing: Vec<_> = dirs
            .iter()
            .filter(|d| !map.contains(&format!("`{d}/`")))
            .cloned()
            .collect();
        assert!(
            missing.is_empty(),
            "{krate}/src/README.md does not map {missing:?}"
        );
    }
}

fn collect_dirs(root: &Path, dir: &Path, out: &mut Vec<String>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            let rel = path.strip_prefix(root).unwrap().display().to_string();
            // Unit-test folders belong to the module they test.
            if !rel.ends_with("tests") {
                out.push(rel);
                collect_dirs(root, &path, out);
            }
        }
    }
}

/// No two files of a library import each other, directly or through others: each file's
/// dependencies form a tree a reader can follow to its leaves. A file's dependencies are the
/// `crate::`, `super::` and `self::` paths in its code (comments, strings and inline test
/// modules left out, `tests.rs` files too); a path names the deepest file it reaches. A
/// folder's `mod.rs` owns its children: its re-exports of them and its calls into them by
/// their bare names are not edges, while a child's use of its parent is.
#[test]
fn no_file_imports_itself_through_others() {
    for krate in ["compiler", "runtime"] {
        let src = workspace().join(krate).join("src");
        let graph = import_graph(&src);
        assert!(graph.len() > 10, "{krate}: only {} modules", graph.len());
        let cycles: Vec<Vec<String>> = strongly_connected(&graph)
            .into_iter()
            .filter(|c| c.len() > 1)
            .map(|c| {
                let mut names: Vec<String> = c.iter().map(|m| m.join("/")).collect();
                names.sort();
                names
            })
            .collect();
        assert!(cycles.is_empty(), "{krate}: import cycles {cycles:?}");
    }
}

#[test]
fn the_import_check_sees_a_cycle() {
    let dir = std::env::temp_dir().join(format!("ppsl-cycle-{}", std::process::id()));
    fs::create_dir_all(dir.join("a")).unwrap();
    fs::write(dir.join("lib.rs"), "//! x\npub mod a;\npub mod b;\n").unwrap();
    fs::write(dir.join("a/mod.rs"), "//! x\npub mod c;\npub use c::C;\n").unwrap();
    fs::write(
        dir.join("a/c.rs"),
        "//! x\nuse crate::b::B;\npub struct C;\n",
    )
    .unwrap();
    fs::write(
        dir.join("b.rs"),
        "//! x\n// crate::nothing\npub struct B(crate::a::C);\n",
    )
    .unwrap();
    let graph = import_graph(&dir);
    let cycles: Vec<_> = strongly_connected(&graph)
        .into_iter()
        .filter(|c| c.len() > 1)
        .collect();
    fs::remove_dir_all(&dir).unwrap();
    // `b` names `a::C`, which `a` re-exports from `a/c`: the cycle is `a/c` ↔ `b`.
    assert_eq!(cycles.len(), 1, "{graph:?}");
    let mut names: Vec<String> = cycles[0].iter().map(|m| m.join("/")).collect();
    names.sort();
    assert_eq!(names, ["a/c", "b"]);
}

type ModPath = Vec<String>;

fn module_path(rel: &Path) -> ModPath {
    let mut parts: Vec<String> = rel
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// Per module (file) of the crate rooted at `src`, the modules its code names.
fn import_graph(src: &Path) -> std::collections::BTreeMap<ModPath, Vec<ModPath>> {
    use std::collections::{BTreeMap, BTreeSet};
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let modules: BTreeMap<ModPath, PathBuf> = files
        .into_iter()
        .filter(|f| {
            let rel = f.strip_prefix(src).unwrap();
            !rel.ends_with("tests.rs") && !rel.components().any(|c| c.as_os_str() == "tests")
        })
        .map(|f| (module_path(f.strip_prefix(src).unwrap()), f))
        .collect();
    // Re-exports `pub use child::X` of a mod.rs: `parent::X` names the child's file.
    let mut reexports: BTreeMap<ModPath, ModPath> = BTreeMap::new();
    let mut texts = BTreeMap::new();
    for (m, f) in &modules {
        let text = code_only(&fs::read_to_string(f).unwrap());
        for (is_pub, tree) in use_trees(&text) {
            for path in expand_use(&tree) {
                let segs = segments(&path);
                if is_pub
                    && segs.len() >= 2
                    && !matches!(segs[0].as_str(), "crate" | "super" | "self")
                    && segs[0] != "std"
                {
                    let mut child = m.clone();
                    child.push(segs[0].clone());
                    if modules.contains_key(&child) {
                        let mut name = m.clone();
                        name.push(segs.last().unwrap().clone());
                        reexports.insert(name, child);
                    }
                }
            }
        }
        texts.insert(m.clone(), text);
    }
    let resolve = |from: &ModPath, path: &str| -> Option<ModPath> {
        let segs = segments(path);
        let (mut cur, rest) = match segs.first()?.as_str() {
            "crate" => (Vec::new(), &segs[1..]),
            "super" | "self" => {
                let mut cur = from.clone();
                let mut i = 0;
                while i < segs.len() && matches!(segs[i].as_str(), "super" | "self") {
                    if segs[i] == "super" {
                        cur.pop();
                    }
                    i += 1;
                }
                (cur, &segs[i..])
            }
            _ => return None,
        };
        let mut best = modules.contains_key(&cur).then(|| cur.clone());
        for s in rest {
            cur.push(s.clone());
            if modules.contains_key(&cur) {
                best = Some(cur.clone());
            } else if let Some(child) = reexports.get(&cur) {
                best = Some(child.clone());
                break;
            } else {
                break;
            }
        }
        best
    };
    let mut graph = BTreeMap::new();
    for (m, text) in &texts {
        let mut deps = BTreeSet::new();
        for (is_pub, tree) in use_trees(text) {
            for path in expand_use(&tree) {
                if let Some(r) = resolve(m, &path) {
                    let own_child = is_pub && r.starts_with(m);
                    if r != *m && !own_child {
                        deps.insert(r);
                    }
                }
            }
        }
        for path in inline_paths(&without_uses(text)) {
            if let Some(r) = resolve(m, &path)
                && r != *m
            {
                deps.insert(r);
            }
        }
        graph.insert(m.clone(), deps.into_iter().collect());
    }
    graph
}

fn segments(path: &str) -> Vec<String> {
    path.split("::")
        .map(|s| s.split(" as ").next().unwrap_or("").trim().to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The code of a file without comments, string contents and its inline test module.
fn code_only(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(k) => &text[..k],
        None => text,
    };
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            '"' => {
                out.push('"');
                while let Some(c) = chars.next() {
                    match c {
                        '\\' => {
                            chars.next();
                        }
                        '"' => break,
                        _ => {}
                    }
                }
                out.push('"');
            }
            // A char literal `'"'` would open a string: keep it out.
            '\'' if chars.clone().nth(1) == Some('\'') => {
                chars.next();
                chars.next();
                out.push_str("' '");
            }
            _ => out.push(c),
        }
    }
    out
}

/// The `use` items of a file: whether each is `pub` (any visibility) and its tree.
fn use_trees(code: &str) -> Vec<(bool, String)> {
    let mut out = Vec::new();
    for (start, _) in code.match_indices("use ") {
        let line_start = code[..start].rfind('\n').map_or(0, |k| k + 1);
        let before = code[line_start..start].trim();
        let is_pub = before.starts_with("pub");
        if !(before.is_empty() || is_pub) {
            continue;
        }
        if let Some(end) = code[start..].find(';') {
            out.push((is_pub, code[start + 4..start + end].to_string()));
        }
    }
    out
}

fn without_uses(code: &str) -> String {
    let mut out = String::new();
    for (is_use, piece) in code.split_inclusive(';').map(|p| {
        let t = p.trim_start();
        let t = t
            .strip_prefix("pub(crate) ")
            .or(t.strip_prefix("pub(super) "))
            .unwrap_or(t);
        let t = t.strip_prefix("pub ").unwrap_or(t);
        (t.starts_with("use "), p)
    }) {
        if !is_use {
            out.push_str(piece);
        }
    }
    out
}

/// `a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`.
fn expand_use(tree: &str) -> Vec<String> {
    let tree: String = tree.split_whitespace().collect::<Vec<_>>().join(" ");
    let Some(open) = tree.find('{') else {
        return vec![tree];
    };
    let close = tree.rfind('}').unwrap_or(tree.len());
    let (prefix, body) = (&tree[..open], &tree[open + 1..close]);
    let mut items = Vec::new();
    let (mut depth, mut cur) = (0, String::new());
    for c in body.chars() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            _ => {}
        }
        if c == ',' && depth == 0 {
            items.push(std::mem::take(&mut cur));
        } else {
            cur.push(c);
        }
    }
    items.push(cur);
    items
        .iter()
        .map(|i| i.trim())
        .filter(|i| !i.is_empty())
        .flat_map(|i| {
            expand_use(i)
                .into_iter()
                .map(|e| format!("{prefix}{e}"))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// Every `crate::…`, `super::…` or `self::…` path in code outside `use` items.
fn inline_paths(code: &str) -> Vec<String> {
    let is_ident = |c: char| c.is_alphanumeric() || c == '_';
    let bytes: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts_word = i == 0 || !is_ident(bytes[i - 1]);
        let rest: String = bytes[i..bytes.len().min(i + 8)].iter().collect();
        if starts_word
            && ["crate::", "super::", "self::"]
                .iter()
                .any(|p| rest.starts_with(p))
        {
            let mut j = i;
            while j < bytes.len() && (is_ident(bytes[j]) || bytes[j] == ':') {
                j += 1;
            }
            out.push(bytes[i..j].iter().collect::<String>());
            i = j;
        } else {
            i += 1;
        }
    }
    out
}

/// Tarjan's strongly connected components.
fn strongly_connected(
    graph: &std::collections::BTreeMap<ModPath, Vec<ModPath>>,
) -> Vec<Vec<ModPath>> {
    use std::collections::BTreeMap;
    struct State<'g> {
        graph: &'g BTreeMap<ModPath, Vec<ModPath>>,
        index: BTreeMap<&'g ModPath, (usize, usize)>,
        stack: Vec<&'g ModPath>,
        next: usize,
        out: Vec<Vec<ModPath>>,
    }
    fn visit<'g>(s: &mut State<'g>, v: &'g ModPath) {
        s.index.insert(v, (s.next, s.next));
        s.next += 1;
        s.stack.push(v);
        for w in s.graph.get(v).into_iter().flatten() {
            let Some((w, _)) = s.graph.get_key_value(w) else {
                continue;
            };
            match s.index.get(w).copied() {
                None => {
                    visit(s, w);
                    let low = s.index[w].1.min(s.index[v].1);
                    s.index.get_mut(v).unwrap().1 = low;
                }
                Some((wi, _)) if s.stack.contains(&w) => {
                    let low = wi.min(s.index[v].1);
                    s.index.get_mut(v).unwrap().1 = low;
                }
                Some(_) => {}
            }
        }
        let (vi, vl) = s.index[v];
        if vi == vl {
            let mut comp = Vec::new();
            while let Some(w) = s.stack.pop() {
                comp.push(w.clone());
                if w == v {
                    break;
                }
            }
            s.out.push(comp);
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        stack: Vec::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}
