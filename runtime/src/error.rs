//! The runtime library's one error type: what can stop compiling a shader for the machine,
//! loading or writing an image, or running the simulator. Embedders match on it; the
//! command line renders it (a compile error's diagnostics with their sources).

use std::path::PathBuf;

use ppsl_compiler::diag::Diagnostics;
use ppsl_compiler::ir::binding::BindingError;
use ppsl_compiler::span::SourceMap;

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
    /// The uniforms' values (their defaults, or values set) do not bind: why, per
    /// parameter.
    #[error("{what}: its defaults do not bind")]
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

impl Error {
    /// The diagnostics of a compile error or a refusal, with their sources.
    pub fn diagnostics(&self) -> Option<(&Diagnostics, &SourceMap)> {
        match self {
            Error::Compile {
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
