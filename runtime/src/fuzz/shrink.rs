//! Shrinking a failing random program to a small one that still fails the same way: delta
//! debugging over its parts (chunks of statements, then single statements, items,
//! parameters and surfaces), compound statements replaced by their first branch, and
//! expression simplification on the text (a call or a parenthesized operation replaced by
//! one of its operands or a literal), then parameter ranges halved.
//!
//! Every candidate is strictly smaller — fewer range widths, or the same and shorter text —
//! so the greedy loop (take the first candidate that still fails, start over) ends; a budget
//! of runs bounds it too. Candidates that no longer check simply do not "still fail".

use super::generator::Program;

/// Runs of the failing predicate one shrink may spend.
pub const DEFAULT_BUDGET: usize = 500;

/// Shrinks `program` while `fails` holds and returns the smallest failing program found
/// (`program` itself when nothing smaller fails), spending at most `budget` runs.
pub fn shrink(
    program: &Program,
    mut fails: impl FnMut(&Program) -> bool,
    budget: usize,
) -> Program {
    let mut best = program.clone();
    let mut budget = budget;
    'outer: while budget > 0 {
        for candidate in candidates(&best) {
            if budget == 0 {
                break 'outer;
            }
            budget -= 1;
            if fails(&candidate) {
                best = candidate;
                continue 'outer;
            }
        }
        break;
    }
    best
}

/// Every smaller program of one step, the biggest cuts first.
pub fn candidates(p: &Program) -> Vec<Program> {
    let mut out = chunk_deletions(p);
    out.extend(deletions(p));
    out.extend(unwrappings(p));
    out.extend(simplifications(p));
    out.extend(narrowings(p));
    out.retain(|c| c != p);
    out
}

/// Halves, quarters, … of each surface's statements (the final return kept): the coarse
/// steps of delta debugging.
fn chunk_deletions(p: &Program) -> Vec<Program> {
    let mut out = Vec::new();
    for (k, s) in p.surfaces.iter().enumerate() {
        let n = s.body.len().saturating_sub(1);
        let mut size = n / 2;
        while size >= 2 {
            let mut start = 0;
            while start < n {
                let end = (start + size).min(n);
                let mut c = p.clone();
                c.surfaces[k].body.drain(start..end);
                out.push(c);
                start = end;
            }
            size /= 2;
        }
    }
    out
}

/// Every program with one part deleted: a surface (of several), an item of either file, a
/// statement other than a final return, a simple statement inside a compound one, a
/// parameter.
fn deletions(p: &Program) -> Vec<Program> {
    let mut out = Vec::new();
    if p.surfaces.len() > 1 {
        for k in 0..p.surfaces.len() {
            let mut c = p.clone();
            c.surfaces.remove(k);
            out.push(c);
        }
    }
    for (k, s) in p.surfaces.iter().enumerate() {
        for i in 0..s.body.len().saturating_sub(1) {
            let mut c = p.clone();
            c.surfaces[k].body.remove(i);
            out.push(c);
        }
    }
    for i in 0..p.library.len() {
        let mut c = p.clone();
        c.library.remove(i);
        out.push(c);
    }
    for i in 0..p.helpers.len() {
        let mut c = p.clone();
        c.helpers.remove(i);
        out.push(c);
    }
    for (k, s) in p.surfaces.iter().enumerate() {
        for (i, st) in s.body.iter().enumerate() {
            let lines: Vec<&str> = st.lines().collect();
            for j in 1..lines.len().saturating_sub(1) {
                let l = lines[j].trim();
                if l.ends_with(';') && !l.contains('{') && !l.contains('}') {
                    let kept: Vec<&str> = lines
                        .iter()
                        .enumerate()
                        .filter(|&(m, _)| m != j)
                        .map(|(_, l)| *l)
                        .collect();
                    let mut c = p.clone();
                    c.surfaces[k].body[i] = kept.join("\n");
                    out.push(c);
                }
            }
        }
    }
    for (k, s) in p.surfaces.iter().enumerate() {
        for i in 0..s.params.len() {
            let mut c = p.clone();
            c.surfaces[k].params.remove(i);
            out.push(c);
        }
    }
    out
}

/// Each compound top-level statement replaced by the statements of its first block.
fn unwrappings(p: &Program) -> Vec<Program> {
    let mut out = Vec::new();
    for (k, s) in p.surfaces.iter().enumerate() {
        for (i, st) in s.body.iter().enumerate() {
            let lines: Vec<&str> = st.lines().collect();
            if lines.len() < 3 || !lines[0].trim_end().ends_with('{') {
                continue;
            }
            let end = lines
                .iter()
                .skip(1)
                .position(|l| l.starts_with('}'))
                .map_or(lines.len() - 1, |e| e + 1);
            let inner: Vec<String> = lines[1..end]
                .iter()
                .map(|l| l.strip_prefix("    ").unwrap_or(l).to_string())
                .collect();
            let mut c = p.clone();
            let body = &mut c.surfaces[k].body;
            body.splice(i..=i, split_statements(&inner));
            out.push(c);
        }
    }
    out
}

/// Groups lines at indentation 0 into whole statements (a compound one to its closing `}`).
fn split_statements(lines: &[String]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut depth = 0i32;
    for l in lines {
        if depth == 0 {
            out.push(l.clone());
        } else if let Some(last) = out.last_mut() {
            last.push('\n');
            last.push_str(l);
        }
        depth += l.matches('{').count() as i32 - l.matches('}').count() as i32;
    }
    out
}

/// Every program with one subexpression of one statement, item or parameter default
/// replaced by something shorter.
fn simplifications(p: &Program) -> Vec<Program> {
    let mut out = Vec::new();
    for (k, s) in p.surfaces.iter().enumerate() {
        for (i, st) in s.body.iter().enumerate() {
            for text in simpler_texts(st) {
                let mut c = p.clone();
                c.surfaces[k].body[i] = text;
                out.push(c);
            }
        }
    }
    for (i, item) in p.helpers.iter().enumerate() {
        for text in simpler_texts(item) {
            let mut c = p.clone();
            c.helpers[i] = text;
            out.push(c);
        }
    }
    for (i, item) in p.library.iter().enumerate() {
        for text in simpler_texts(item) {
            let mut c = p.clone();
            c.library[i] = text;
            out.push(c);
        }
    }
    out
}

/// The texts with one call or parenthesized operation replaced by one of its operands, or
/// by `0.5`; each strictly shorter than `text`.
pub fn simpler_texts(text: &str) -> Vec<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::new();
    for (open, &b) in bytes.iter().enumerate() {
        if b != b'(' {
            continue;
        }
        let Some(close) = matching(bytes, open) else {
            continue;
        };
        let inner = &text[open + 1..close];
        // A call: the identifier before the parenthesis is part of what is replaced.
        let mut start = open;
        while start > 0 && (bytes[start - 1].is_ascii_alphanumeric() || bytes[start - 1] == b'_') {
            start -= 1;
        }
        let call = start < open;
        let parts: Vec<&str> = if call {
            top_level_split(inner, ",")
        } else {
            binary_operands(inner)
        };
        let mut replacements: Vec<String> = parts
            .iter()
            .map(|a| a.trim())
            .filter(|a| !a.is_empty())
            .map(|a| {
                let wrapped = a.starts_with('(') && matching(a.as_bytes(), 0) == Some(a.len() - 1);
                if !wrapped && (a.contains(' ') || a.starts_with('-')) {
                    format!("({a})")
                } else {
                    a.to_string()
                }
            })
            .collect();
        replacements.push("0.5".into());
        for r in replacements {
            let candidate = format!("{}{r}{}", &text[..start], &text[close + 1..]);
            if candidate.len() < text.len() && !out.contains(&candidate) {
                out.push(candidate);
            }
        }
    }
    out
}

/// The position of the `)` closing the `(` at `open`.
fn matching(bytes: &[u8], open: usize) -> Option<usize> {
    let mut depth = 0usize;
    for (i, &b) in bytes.iter().enumerate().skip(open) {
        match b {
            b'(' => depth += 1,
            b')' => {
                depth -= 1;
                if depth == 0 {
                    return Some(i);
                }
            }
            _ => {}
        }
    }
    None
}

/// `text` split at `sep` outside parentheses and brackets.
fn top_level_split<'a>(text: &'a str, sep: &str) -> Vec<&'a str> {
    let mut parts = Vec::new();
    let mut depth = 0i32;
    let mut last = 0;
    let bytes = text.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'(' | b'[' => depth += 1,
            b')' | b']' => depth -= 1,
            _ if depth == 0 && text[i..].starts_with(sep) => {
                parts.push(&text[last..i]);
                i += sep.len();
                last = i;
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    parts.push(&text[last..]);
    parts
}

/// The two operands of the loosest binary operator of `text` (written with spaces around,
/// as the generator writes them), or nothing when there is none.
fn binary_operands(text: &str) -> Vec<&str> {
    const LOOSEST_FIRST: [&str; 12] = [
        " || ", " && ", " == ", " != ", " <= ", " >= ", " < ", " > ", " + ", " - ", " * ", " / ",
    ];
    for op in LOOSEST_FIRST {
        let parts = top_level_split(text, op);
        if parts.len() >= 2 {
            // Left-associative: the last operator is the root.
            let split = text.len() - parts[parts.len() - 1].len() - op.len();
            return vec![&text[..split], parts[parts.len() - 1]];
        }
    }
    Vec::new()
}

/// Every program with one parameter's `in [lo, hi]` range halved (down to a width of 1/4).
fn narrowings(p: &Program) -> Vec<Program> {
    let mut out = Vec::new();
    for (k, s) in p.surfaces.iter().enumerate() {
        for (i, decl) in s.params.iter().enumerate() {
            for narrower in narrower_ranges(decl) {
                let mut c = p.clone();
                c.surfaces[k].params[i] = narrower;
                out.push(c);
            }
        }
    }
    out
}

/// `decl` with its `in [lo, hi]` replaced by each half, when wider than 1/4.
fn narrower_ranges(decl: &str) -> Vec<String> {
    let Some(at) = decl.find("in [") else {
        return Vec::new();
    };
    let Some(len) = decl[at..].find(']') else {
        return Vec::new();
    };
    let inside = &decl[at + 4..at + len];
    let bounds: Vec<f64> = inside
        .split(',')
        .filter_map(|x| x.trim().parse().ok())
        .collect();
    let &[lo, hi] = bounds.as_slice() else {
        return Vec::new();
    };
    if hi - lo <= 0.25 {
        return Vec::new();
    }
    let mid = (lo + hi) / 2.0;
    [(lo, mid), (mid, hi)]
        .iter()
        .map(|(a, b)| format!("{}in [{a:?}, {b:?}]{}", &decl[..at], &decl[at + len + 1..]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_call_shrinks_to_each_argument_and_a_literal() {
        let got = simpler_texts("let t = max((q * 2.0), b);");
        assert!(got.contains(&"let t = (q * 2.0);".to_string()), "{got:?}");
        assert!(got.contains(&"let t = b;".to_string()), "{got:?}");
        assert!(got.contains(&"let t = 0.5;".to_string()), "{got:?}");
        assert!(got.contains(&"let t = max(q, b);".to_string()), "{got:?}");
        assert!(got.contains(&"let t = max(2.0, b);".to_string()), "{got:?}");
    }

    #[test]
    fn an_operation_splits_at_its_loosest_operator() {
        assert_eq!(binary_operands("a + b * c"), vec!["a", "b * c"]);
        assert_eq!(binary_operands("a - b - c"), vec!["a - b", "c"]);
        assert_eq!(binary_operands("f(a + b)"), Vec::<&str>::new());
    }

    #[test]
    fn a_range_halves() {
        assert_eq!(
            narrower_ranges("varying q: float in [-4, 4]"),
            vec![
                "varying q: float in [-4.0, 0.0]".to_string(),
                "varying q: float in [0.0, 4.0]".to_string()
            ]
        );
        assert!(narrower_ranges("varying N: vec3 unit").is_empty());
    }

    #[test]
    fn a_compound_statement_unwraps_into_statements() {
        let lines: Vec<String> = ["let a = 1.0;", "if q > 0.0 {", "    a = 2.0;", "}"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(
            split_statements(&lines),
            vec!["let a = 1.0;", "if q > 0.0 {\n    a = 2.0;\n}"]
        );
    }

    #[test]
    fn shrinking_finds_the_smallest_failing_program() {
        let p = super::super::generator::generate(7);
        // "Fails" while some surface still returns something with a `q` in it.
        let fails = |c: &Program| {
            c.surfaces
                .iter()
                .any(|s| s.params.iter().any(|d| d.contains("varying q")))
        };
        let small = shrink(&p, fails, 2000);
        assert!(fails(&small));
        assert_eq!(small.surfaces.len(), 1);
        assert!(small.surfaces[0].body.len() == 1, "{}", small.listing());
        assert!(small.helpers.is_empty() && small.library.is_empty());
    }
}
