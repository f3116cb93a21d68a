//! `ppsl --explain CODE`: what a diagnostic code means, from the page of codes the binary
//! carries (docs/errors.md, embedded when it is built, so the two cannot disagree).

use ppsl_compiler::diag::Code;

use super::error::{CliError, CliResult};
use super::output::print;

/// The page of every code, as built.
const ERRORS_PAGE: &str = include_str!("../../../docs/errors.md");

/// Prints the explanation of `code` (any case: `e0104` is `E0104`).
pub fn run(code: &str) -> CliResult {
    print(&explanation(code)?)
}

/// The explanation of `code`: its row of the page as text.
pub fn explanation(code: &str) -> CliResult<String> {
    let wanted = code.trim().to_ascii_uppercase();
    let row = ERRORS_PAGE.lines().find_map(|line| {
        let cells: Vec<&str> = line
            .trim()
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        (cells.first() == Some(&wanted.as_str())).then_some(cells)
    });
    match row {
        Some(cells) if cells.len() >= 3 => {
            let mut text = format!("{} ({}): {}\n", cells[0], cells[1], cells[2]);
            if let Some(examples) = cells.get(3).filter(|e| !e.is_empty()) {
                text.push_str(&format!(
                    "\nExamples in the repository's tests/errors/: {}\n",
                    examples.replace('`', "")
                ));
            }
            Ok(text)
        }
        _ => Err(CliError::usage(
            Code::UnknownCode,
            format!(
                "`{code}` is not a diagnostic code (they look like E0104 or W0001; docs/errors.md lists them)"
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_has_an_explanation_and_others_are_refused() {
        for &code in Code::ALL {
            let text = explanation(code.as_str()).unwrap_or_else(|e| panic!("{code:?}: {e:?}"));
            assert!(text.contains(code.summary()), "{text}");
        }
        assert!(explanation("E9999").is_err());
    }
}
