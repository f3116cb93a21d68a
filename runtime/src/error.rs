//! The runtime library's one error type: what can stop loading a scene or a shader file,
//! compiling, binding, rendering, loading or writing an image, or running the simulator.
//! Every function of the embedding API ([`crate::api`]) returns it; embedders match on it,
//! and the command line renders its diagnostics ([`Error::diagnostics`]) with their sources.

use std::path::PathBuf;

use ppsl_compiler::diag::{Code, Diagnostic, Diagnostics};
use ppsl_compiler::ir::binding::BindingError;
use ppsl_compiler::span::{SourceMap, Span};

use crate::machine::SimError;
use crate::textures::TextureError;

/// Why a runtime operation failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The shader (named by `what`) has errors, or no surface: its diagnostics, with the
    /// sources they point into (render them with `ppsl_compiler::diag`).
    #[error("{what} does not compile")]
    Compile {
        what: String,
        diagnostics: Diagnostics,
        sources: Box<SourceMap>,
    },
    /// A backend refused a surface that compiles (memory, width, an operation it cannot
    /// lower, a target it cannot meet): its diagnostics, with the sources they point into.
    #[error("{}", refusal(what, diagnostics))]
    Refused {
        what: String,
        diagnostics: Diagnostics,
        sources: Box<SourceMap>,
    },
    /// A scene, a shader file, a binding or a frame with errors: its diagnostics (codes and
    /// messages in the language's words), with the sources they point into. Displayed as
    /// the diagnostics rendered as text.
    #[error("{}", render_text(diagnostics, sources))]
    Diagnostics {
        diagnostics: Diagnostics,
        sources: Box<SourceMap>,
    },
    /// A file named by the caller (a shader file, a machine file) that cannot be read at
    /// all: missing, a directory, no permission.
    #[error("cannot read `{}`: {message}", path.display())]
    Read { path: PathBuf, message: String },
    /// The uniforms' values (their defaults, or values set) do not bind: why, per
    /// parameter.
    #[error("{what}: its uniforms' values do not bind")]
    Binding {
        what: String,
        errors: Vec<BindingError>,
    },
    /// A compiled program's plan does not bind its own specialized surface (a compiler bug).
    #[error("the specialized surface does not bind")]
    Unbound,
    /// The simulator refused the program or its inputs.
    #[error("the simulator stopped: {0}")]
    Simulator(#[from] SimError),
    /// An image file that cannot be encoded or written.
    #[error("cannot write `{}`: {source}", path.display())]
    WriteImage {
        path: PathBuf,
        #[source]
        source: image::ImageError,
    },
    /// A texture image that cannot be read, is not a power-of-two size or is past the
    /// largest the machine path supports (its code says which).
    #[error(transparent)]
    Texture(#[from] TextureError),
    /// A picture of the machine's results was asked for, but the machine did not run.
    #[error("no difference image: the machine did not run")]
    NoMachineRun,
}

/// The first diagnostic as `CODE: message`, or that the backend refused `what`.
fn refusal(what: &str, diagnostics: &Diagnostics) -> String {
    diagnostics
        .iter()
        .next()
        .map_or(format!("{what}: refused by the machine backend"), |d| {
            format!("{}: {}", d.code.as_str(), d.message)
        })
}

/// Every diagnostic rendered as text, one after another.
fn render_text(diagnostics: &Diagnostics, sources: &SourceMap) -> String {
    diagnostics
        .iter()
        .map(|d| ppsl_compiler::diag::render::to_text(sources, d))
        .collect()
}

impl Error {
    /// Diagnostics with the sources they point into.
    pub fn diagnosed(diagnostics: Diagnostics, sources: SourceMap) -> Error {
        Error::Diagnostics {
            diagnostics,
            sources: Box::new(sources),
        }
    }

    /// One error diagnostic with no place in any file (it points at an empty file named
    /// `name`): a frame or a JIT failure, a backend not built yet.
    pub fn nowhere(name: &str, code: Code, message: impl Into<String>) -> Error {
        let mut sources = SourceMap::new();
        let id = sources.add_text(name, "");
        let mut diagnostics = Diagnostics::new();
        diagnostics.push(Diagnostic::new(code, Span::new(id, 0, 0), message));
        Error::diagnosed(diagnostics, sources)
    }

    /// The diagnostics of a compile error, a refusal or a diagnosed scene, shader, binding
    /// or frame, with their sources (to render them).
    pub fn diagnostics(&self) -> Option<(&Diagnostics, &SourceMap)> {
        match self {
            Error::Diagnostics {
                diagnostics,
                sources,
            }
            | Error::Compile {
                diagnostics,
                sources,
                ..
            }
            | Error::Refused {
                diagnostics,
                sources,
                ..
            } => Some((diagnostics, sources)),
            _ => None,
        }
    }
}

/// The runtime's results.
pub type Result<T, E = Error> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::sim::first_surface_at_defaults;
    use crate::textures::load_png;
    use ppsl_compiler::arch::Machine;
    use ppsl_compiler::diag::Code;

    #[test]
    fn image_errors_carry_their_path() {
        let dir = std::env::temp_dir().join(format!("ppsl-error-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("missing.png");
        let e = Error::from(load_png(&missing).unwrap_err());
        assert!(
            matches!(&e, Error::Texture(t) if t.code() == Code::BadTexture),
            "{e:?}"
        );
        assert!(
            e.to_string()
                .starts_with(&format!("cannot read `{}`", missing.display()))
        );
        let odd = dir.join("odd.png");
        image::RgbImage::new(3, 4).save(&odd).unwrap();
        let e = Error::from(load_png(&odd).unwrap_err());
        assert!(
            matches!(&e, Error::Texture(t) if t.code() == Code::BadTexture),
            "{e:?}"
        );
        assert!(e.to_string().contains("3×4"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn compile_errors_and_refusals_keep_their_diagnostics() {
        let broken =
            ppsl_compiler::compile_source("broken.ppsl", "surface s() -> float { return q; }");
        let e = first_surface_at_defaults(broken, &Machine::default(), "broken").unwrap_err();
        assert_eq!(e.to_string(), "broken does not compile");
        let (d, sources) = e.diagnostics().expect("diagnostics");
        assert_eq!(d.iter().next().map(|d| d.code), Some(Code::UnknownName));
        assert!(
            sources
                .get(d.iter().next().unwrap().primary.span.file)
                .name
                .contains("broken")
        );
        let phong = ppsl_compiler::compile_source("phong.ppsl", crate::bench::sim::PHONG_SOURCE);
        let tiny = Machine {
            memory_bits: 40,
            ..Machine::default()
        };
        let e = first_surface_at_defaults(phong, &tiny, "phong").unwrap_err();
        assert!(matches!(e, Error::Refused { .. }), "{e:?}");
        assert!(e.to_string().starts_with("E0900: "), "{e}");
    }
}
