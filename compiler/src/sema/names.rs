//! The names the language reserves (built-in inputs and functions), the check that user
//! names do not shadow them (E0203), and "did you mean" suggestions for unknown names.

use crate::diag::{Code, Diagnostic};
use crate::ir::builtins::SPECIAL_FUNCTIONS;
use crate::ir::{Builtin, Input};
use crate::syntax::ast::Ident;

/// The built-in input of this name, if any.
pub fn input(name: &str) -> Option<Input> {
    Input::ALL.into_iter().find(|i| i.name() == name)
}

/// Whether `name` is a built-in function (including `fwidth` and `select`).
pub fn is_builtin_function(name: &str) -> bool {
    Builtin::from_name(name).is_some() || SPECIAL_FUNCTIONS.contains(&name)
}

/// The E0203 for `ident` (a `what`: "function", "local", …) when it takes a built-in's name.
pub fn shadowing(ident: &Ident, what: &str) -> Option<Diagnostic> {
    let name = ident.name.as_str();
    let builtin = if input(name).is_some() {
        "a built-in input"
    } else if is_builtin_function(name) {
        "a built-in function"
    } else {
        return None;
    };
    Some(
        Diagnostic::new(
            Code::ShadowsBuiltin,
            ident.span,
            format!("the {what} `{name}` would shadow {builtin}"),
        )
        .with_label(format!("`{name}` is {builtin}"))
        .with_note("choose another name"),
    )
}

/// The candidate closest to `name` by edit distance, when it is close enough to be a typo.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<String> {
    let limit = match name.chars().count() {
        0..=2 => 1,
        3..=5 => 2,
        _ => 3,
    };
    candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, c)| (*d, c.len()))
        .map(|(_, c)| c.to_string())
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let above = row[j + 1];
            row[j + 1] = if ca == *cb {
                diagonal
            } else {
                1 + diagonal.min(above).min(row[j])
            };
            diagonal = above;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn suggests_close_names_only() {
        assert_eq!(
            suggest("normalise", ["normalize", "length"]),
            Some("normalize".into())
        );
        assert_eq!(suggest("kd", ["ks", "amb"]), Some("ks".into()));
        assert_eq!(suggest("frobnicate", ["sin", "cos"]), None);
    }

    #[test]
    fn knows_the_reserved_names() {
        assert!(is_builtin_function("fwidth") && is_builtin_function("pow"));
        assert!(input("P").is_some() && input("p").is_none());
    }
}
