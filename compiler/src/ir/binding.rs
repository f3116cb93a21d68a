//! Binding uniform values: a [`Binding`] gives every uniform parameter of a surface a value
//! (its default, or one set by the user or a scene), checked against its type and range.
//!
//! Texture parameters are bound to a [`TextureId`], an index into the texture table of the
//! pass (see [`crate::interp::TextureSource`]); by default the texture parameters take ids
//! 0, 1, … in declaration order, and [`Binding::bind_texture`] changes that. `--set` strings
//! from the command line parse with [`parse_set`], which knows each parameter's type.
//! [`specialize`] substitutes a binding into a surface and folds what becomes constant.

use std::fmt;

use super::print::{const_text, float_text, range_text};
use super::{ConstValue, ParamId, ParamKind, ParamRange, Surface, Type};
use crate::diag::{Code, Diagnostic};
use crate::span::Span;

pub use super::specialize::specialize;

/// An index into the texture table of a pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TextureId(pub u32);

/// What one uniform parameter is bound to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    Value(ConstValue),
    Texture(TextureId),
}

/// A value for every uniform parameter of one surface (varyings have none).
#[derive(Debug, Clone, PartialEq)]
pub struct Binding {
    /// Per parameter, in [`Surface::params`] order; `None` for varyings.
    bound: Vec<Option<Bound>>,
    warnings: Vec<BindingWarning>,
}

/// A value accepted with a warning: a `unit` value whose length was more than 1 % from 1
/// (it has been normalized).
#[derive(Debug, Clone, PartialEq)]
pub struct BindingWarning {
    pub name: String,
    /// The parameter's declaration.
    pub span: Span,
    /// The length of the value as given.
    pub length: f64,
}

impl BindingWarning {
    pub fn code(&self) -> Code {
        Code::UnitDefaultNotUnit
    }

    pub fn to_diagnostic(&self) -> Diagnostic {
        Diagnostic::new(self.code(), self.span, self.to_string())
            .with_label(format!("`{}` is declared `unit` here", self.name))
    }
}

impl fmt::Display for BindingWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the value of `{}` has length {}, more than 1 % from 1; it was normalized",
            self.name,
            short(self.length)
        )
    }
}

/// Why a value cannot be bound. The fields say enough for a clear message without a source
/// span (values come from the command line or a scene); `span` is the parameter's
/// declaration when the parameter exists.
#[derive(Debug, Clone, PartialEq)]
pub struct BindingError {
    /// The parameter name as given.
    pub name: String,
    pub span: Option<Span>,
    pub kind: BindingErrorKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum BindingErrorKind {
    /// A `--set` string without `=`.
    Malformed { text: String },
    /// No parameter of this name; `known` lists the uniforms that exist.
    UnknownName { known: Vec<String> },
    /// The parameter is a varying (its values come from the geometry pass).
    NotUniform,
    /// The parameter is a texture (bound from a scene, not by value).
    IsTexture,
    /// A value of another type.
    WrongType { expected: Type, found: Type },
    /// Text that does not read as a value of the parameter's type.
    Unparsable { text: String, expected: Type },
    /// A value outside the declared range.
    OutOfRange {
        value: ConstValue,
        range: ParamRange,
    },
    /// A zero vector for a `unit` parameter (it has no direction to normalize to).
    ZeroUnit,
    /// A uniform with neither a default nor a value.
    Missing,
}

impl BindingError {
    fn new(name: &str, span: Option<Span>, kind: BindingErrorKind) -> Self {
        BindingError {
            name: name.to_string(),
            span,
            kind,
        }
    }

    pub fn code(&self) -> Code {
        match self.kind {
            BindingErrorKind::OutOfRange { .. } => Code::OutOfRange,
            BindingErrorKind::Missing => Code::MissingUniformValue,
            _ => Code::BadBinding,
        }
    }

    /// The error as a diagnostic at the parameter's declaration, when it has one.
    pub fn to_diagnostic(&self) -> Option<Diagnostic> {
        let span = self.span?;
        Some(
            Diagnostic::new(self.code(), span, self.to_string())
                .with_label(format!("`{}` is declared here", self.name)),
        )
    }
}

impl fmt::Display for BindingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = &self.name;
        match &self.kind {
            BindingErrorKind::Malformed { text } => {
                write!(f, "`{text}` is not of the form NAME=VALUE")
            }
            BindingErrorKind::UnknownName { known } => {
                write!(f, "the surface has no parameter `{name}`")?;
                if known.is_empty() {
                    write!(f, " (it has no uniforms)")
                } else {
                    write!(f, " (its uniforms: {})", known.join(", "))
                }
            }
            BindingErrorKind::NotUniform => write!(
                f,
                "`{name}` is a varying: its values come from the geometry pass, not from --set"
            ),
            BindingErrorKind::IsTexture => write!(
                f,
                "`{name}` is a texture: it is bound to an image by a scene, not to a value"
            ),
            BindingErrorKind::WrongType { expected, found } => {
                write!(
                    f,
                    "`{name}` is {}, but the value is {}",
                    with_article(*expected),
                    with_article(*found)
                )
            }
            BindingErrorKind::Unparsable { text, expected } => {
                write!(
                    f,
                    "`{text}` is not {} value for `{name}`",
                    with_article(*expected)
                )?;
                match expected {
                    Type::Int => write!(f, " (write an integer, like 32)"),
                    Type::Float => write!(f, " (write a number, like 0.5)"),
                    Type::Vec2 => write!(f, " (write two numbers, like 0,1)"),
                    Type::Vec3 => write!(f, " (write three numbers, like 0,0.6,0.8)"),
                    Type::Bool => write!(f, " (write true or false)"),
                    Type::Texture => Ok(()),
                }
            }
            BindingErrorKind::OutOfRange { value, range } => write!(
                f,
                "the value {} of `{name}` is outside its range `{}`",
                const_text(value),
                range_text(range)
            ),
            BindingErrorKind::ZeroUnit => write!(
                f,
                "`{name}` is declared `unit`, but the value is the zero vector, which has no direction"
            ),
            BindingErrorKind::Missing => write!(
                f,
                "the uniform `{name}` has no default and no value: give one with --set {name}=VALUE"
            ),
        }
    }
}

impl Binding {
    /// Binds every uniform parameter of `surface` to its override (by name) or its default.
    /// Collects every error rather than stopping at the first.
    pub fn new(
        surface: &Surface,
        overrides: &[(String, ConstValue)],
    ) -> Result<Binding, Vec<BindingError>> {
        let mut errors = Vec::new();
        let mut warnings = Vec::new();
        let mut set: Vec<Option<ConstValue>> = vec![None; surface.params.len()];
        for (name, value) in overrides {
            let Some(id) = uniform_param(surface, name)
                .map_err(|e| errors.push(e))
                .ok()
            else {
                continue;
            };
            let param = &surface.params[id];
            match check_value(surface, id, *value) {
                Ok((value, warning)) => {
                    if let Some(length) = warning {
                        warnings.push(BindingWarning {
                            name: param.name.clone(),
                            span: param.span,
                            length,
                        });
                    }
                    set[id] = Some(value);
                }
                Err(kind) => errors.push(BindingError::new(name, Some(param.span), kind)),
            }
        }
        let mut bound = Vec::with_capacity(surface.params.len());
        let mut next_texture = 0;
        for (id, param) in surface.params.iter().enumerate() {
            let entry = match (param.kind, param.ty) {
                (ParamKind::Varying, _) => None,
                (ParamKind::Uniform, Type::Texture) => {
                    next_texture += 1;
                    Some(Bound::Texture(TextureId(next_texture - 1)))
                }
                (ParamKind::Uniform, _) => match set[id].or(param.default) {
                    Some(value) => Some(Bound::Value(value)),
                    None => {
                        errors.push(BindingError::new(
                            &param.name,
                            Some(param.span),
                            BindingErrorKind::Missing,
                        ));
                        None
                    }
                },
            };
            bound.push(entry);
        }
        if errors.is_empty() {
            Ok(Binding { bound, warnings })
        } else {
            Err(errors)
        }
    }

    /// The value of uniform parameter `param`, if it is a bound non-texture uniform.
    pub fn value(&self, param: ParamId) -> Option<ConstValue> {
        match self.bound.get(param)? {
            Some(Bound::Value(v)) => Some(*v),
            _ => None,
        }
    }

    /// The texture bound to texture parameter `param`.
    pub fn texture(&self, param: ParamId) -> Option<TextureId> {
        match self.bound.get(param)? {
            Some(Bound::Texture(t)) => Some(*t),
            _ => None,
        }
    }

    /// What parameter `param` is bound to (`None` for a varying).
    pub fn bound(&self, param: ParamId) -> Option<Bound> {
        self.bound.get(param).copied().flatten()
    }

    /// Binds texture parameter `name` to table entry `id`.
    pub fn bind_texture(
        &mut self,
        surface: &Surface,
        name: &str,
        id: TextureId,
    ) -> Result<(), BindingError> {
        let index = surface.param_index(name).ok_or_else(|| {
            BindingError::new(
                name,
                None,
                BindingErrorKind::UnknownName {
                    known: uniform_names(surface),
                },
            )
        })?;
        let param = &surface.params[index];
        if param.ty != Type::Texture {
            return Err(BindingError::new(
                name,
                Some(param.span),
                BindingErrorKind::WrongType {
                    expected: param.ty,
                    found: Type::Texture,
                },
            ));
        }
        self.bound[index] = Some(Bound::Texture(id));
        Ok(())
    }

    /// Values accepted with a warning.
    pub fn warnings(&self) -> &[BindingWarning] {
        &self.warnings
    }

    /// The number of parameters this binding was made for.
    pub fn len(&self) -> usize {
        self.bound.len()
    }

    pub fn is_empty(&self) -> bool {
        self.bound.is_empty()
    }
}

fn uniform_names(surface: &Surface) -> Vec<String> {
    surface
        .params
        .iter()
        .filter(|p| p.kind == ParamKind::Uniform)
        .map(|p| p.name.clone())
        .collect()
}

/// The id of the settable uniform `name`, or why it is not one.
fn uniform_param(surface: &Surface, name: &str) -> Result<ParamId, BindingError> {
    let Some(id) = surface.param_index(name) else {
        return Err(BindingError::new(
            name,
            None,
            BindingErrorKind::UnknownName {
                known: uniform_names(surface),
            },
        ));
    };
    let param = &surface.params[id];
    if param.kind == ParamKind::Varying {
        return Err(BindingError::new(
            name,
            Some(param.span),
            BindingErrorKind::NotUniform,
        ));
    }
    if param.ty == Type::Texture {
        return Err(BindingError::new(
            name,
            Some(param.span),
            BindingErrorKind::IsTexture,
        ));
    }
    Ok(id)
}

/// Checks `value` against parameter `id`'s type and range: an int is accepted for a float;
/// a `unit` vector is normalized (the length as given is returned when it was more than 1 %
/// from 1, for a warning). Uniforms and varyings alike (a scene gives varyings constant
/// values per object).
pub fn check_value(
    surface: &Surface,
    id: ParamId,
    value: ConstValue,
) -> Result<(ConstValue, Option<f64>), BindingErrorKind> {
    let param = &surface.params[id];
    let value = match (param.ty, value) {
        (Type::Float, ConstValue::Int(i)) => ConstValue::Float(i as f64),
        (ty, v) if v.ty() == ty => v,
        (expected, v) => {
            return Err(BindingErrorKind::WrongType {
                expected,
                found: v.ty(),
            });
        }
    };
    if value.components().iter().any(|c| !c.is_finite()) {
        return Err(BindingErrorKind::Unparsable {
            text: const_text(&value),
            expected: param.ty,
        });
    }
    let Some(range) = param.range else {
        return Ok((value, None));
    };
    let comps = value.components();
    let length = comps.iter().map(|c| c * c).sum::<f64>().sqrt();
    let out_of_range = || BindingErrorKind::OutOfRange { value, range };
    match range {
        ParamRange::Interval { lo, hi } => {
            if comps.iter().any(|&c| !(lo <= c && c <= hi)) {
                return Err(out_of_range());
            }
            Ok((value, None))
        }
        ParamRange::Length { lo, hi } => {
            if !(lo <= length && length <= hi) {
                return Err(out_of_range());
            }
            Ok((value, None))
        }
        ParamRange::Unit => {
            if length == 0.0 {
                return Err(BindingErrorKind::ZeroUnit);
            }
            let normalized = match value {
                ConstValue::Vec2([x, y]) => ConstValue::Vec2([x / length, y / length]),
                ConstValue::Vec3([x, y, z]) => {
                    ConstValue::Vec3([x / length, y / length, z / length])
                }
                other => other,
            };
            let warning = ((length - 1.0).abs() > 0.01).then_some(length);
            Ok((normalized, warning))
        }
    }
}

/// Parses a command-line `--set NAME=VALUE` for `surface`: `spec=32`, `light=0.9`,
/// `L=0,0.6,0.8` (or `L=vec3(0, 0.6, 0.8)`), `flag=true`. The value is read as the
/// parameter's type; range checks happen in [`Binding::new`].
pub fn parse_set(surface: &Surface, text: &str) -> Result<(String, ConstValue), BindingError> {
    let Some((name, value)) = text.split_once('=') else {
        return Err(BindingError::new(
            text.trim(),
            None,
            BindingErrorKind::Malformed {
                text: text.to_string(),
            },
        ));
    };
    let name = name.trim();
    let id = uniform_param(surface, name)?;
    Ok((name.to_string(), parse_value(surface, id, value)?))
}

/// Reads `text` as a value of parameter `id`'s type (uniform or varying; not a texture):
/// `32`, `0.5`, `0,0.6,0.8` or `vec3(0, 0.6, 0.8)`, `true`. Range checks are
/// [`check_value`]'s.
pub fn parse_value(surface: &Surface, id: ParamId, text: &str) -> Result<ConstValue, BindingError> {
    let param = &surface.params[id];
    let name = param.name.as_str();
    let value = text.trim();
    let unparsable = || {
        BindingError::new(
            name,
            Some(param.span),
            BindingErrorKind::Unparsable {
                text: value.to_string(),
                expected: param.ty,
            },
        )
    };
    let parsed = match param.ty {
        Type::Bool => match value {
            "true" => ConstValue::Bool(true),
            "false" => ConstValue::Bool(false),
            _ => return Err(unparsable()),
        },
        Type::Int => ConstValue::Int(value.parse().map_err(|_| unparsable())?),
        Type::Float => ConstValue::Float(parse_number(value).ok_or_else(unparsable)?),
        Type::Vec2 | Type::Vec3 => {
            let n = param.ty.components();
            let inner = value
                .strip_prefix(param.ty.as_str())
                .and_then(|rest| rest.trim().strip_prefix('('))
                .and_then(|rest| rest.strip_suffix(')'))
                .unwrap_or(value);
            let parts: Option<Vec<f64>> = inner.split(',').map(parse_number).collect();
            let parts = parts.ok_or_else(unparsable)?;
            if parts.len() != n {
                return Err(unparsable());
            }
            if n == 2 {
                ConstValue::Vec2([parts[0], parts[1]])
            } else {
                ConstValue::Vec3([parts[0], parts[1], parts[2]])
            }
        }
        Type::Texture => {
            return Err(BindingError::new(
                name,
                Some(param.span),
                BindingErrorKind::IsTexture,
            ));
        }
    };
    Ok(parsed)
}

/// A finite decimal number (`1`, `-0.5`, `2e-3`); not `inf` or `NaN`.
fn parse_number(text: &str) -> Option<f64> {
    let text = text.trim();
    let starts_like_number = text
        .trim_start_matches(['-', '+'])
        .starts_with(|c: char| c.is_ascii_digit() || c == '.');
    let x: f64 = text.parse().ok()?;
    (starts_like_number && x.is_finite()).then_some(x)
}

/// "a float", "an int".
fn with_article(ty: Type) -> String {
    match ty {
        Type::Int => "an int".to_string(),
        other => format!("a {other}"),
    }
}

fn short(x: f64) -> String {
    let rounded = (x * 1e4).round() / 1e4;
    float_text(rounded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::builder::Builder;
    use crate::ir::{Expr, Param};

    fn param(name: &str, kind: ParamKind, ty: Type) -> Param {
        Param {
            name: name.into(),
            span: Span::new(crate::span::FileId(0), 10, 20),
            kind,
            ty,
            range: None,
            perspective: false,
            default: None,
        }
    }

    fn surface() -> Surface {
        let mut l = param("L", ParamKind::Uniform, Type::Vec3);
        l.range = Some(ParamRange::Unit);
        l.default = Some(ConstValue::Vec3([0.0, 0.0, 1.0]));
        let mut spec = param("spec", ParamKind::Uniform, Type::Int);
        spec.default = Some(ConstValue::Int(128));
        let mut light = param("light", ParamKind::Uniform, Type::Float);
        light.range = Some(ParamRange::Interval { lo: 0.0, hi: 1.0 });
        light.default = Some(ConstValue::Float(0.9));
        let flag = param("flag", ParamKind::Uniform, Type::Bool);
        let n = param("N", ParamKind::Varying, Type::Vec3);
        let tex = param("tex", ParamKind::Uniform, Type::Texture);
        let mut b = Builder::new(vec![l, spec, light, flag, n, tex]);
        let out = b.emit(Expr::Param(2), Span::default());
        b.finish("s".into(), Span::default(), Type::Float, out)
    }

    #[test]
    fn parses_set_strings_by_type() {
        let s = surface();
        assert_eq!(
            parse_set(&s, "spec=32").unwrap(),
            ("spec".into(), ConstValue::Int(32))
        );
        assert_eq!(
            parse_set(&s, "light=1").unwrap(),
            ("light".into(), ConstValue::Float(1.0))
        );
        assert_eq!(
            parse_set(&s, "L=0,0.6,0.8").unwrap(),
            ("L".into(), ConstValue::Vec3([0.0, 0.6, 0.8]))
        );
        assert_eq!(
            parse_set(&s, "L = vec3(0, 0.6, 0.8)").unwrap().1,
            ConstValue::Vec3([0.0, 0.6, 0.8])
        );
        assert_eq!(
            parse_set(&s, "flag=true").unwrap().1,
            ConstValue::Bool(true)
        );
        let err = |t: &str| parse_set(&s, t).unwrap_err().kind;
        assert!(matches!(
            err("spec=32.5"),
            BindingErrorKind::Unparsable { .. }
        ));
        assert!(matches!(err("L=0,1"), BindingErrorKind::Unparsable { .. }));
        assert!(matches!(
            err("light=inf"),
            BindingErrorKind::Unparsable { .. }
        ));
        assert!(matches!(
            err("light=nan"),
            BindingErrorKind::Unparsable { .. }
        ));
        assert!(matches!(err("flag=1"), BindingErrorKind::Unparsable { .. }));
        assert!(matches!(
            err("nope=1"),
            BindingErrorKind::UnknownName { .. }
        ));
        assert!(matches!(err("N=1,2,3"), BindingErrorKind::NotUniform));
        assert!(matches!(err("tex=1"), BindingErrorKind::IsTexture));
        assert!(matches!(err("spec"), BindingErrorKind::Malformed { .. }));
    }

    #[test]
    fn binds_defaults_overrides_and_reports_every_error() {
        let s = surface();
        let b = Binding::new(&s, &[("flag".into(), ConstValue::Bool(false))]).unwrap();
        assert_eq!(b.value(1), Some(ConstValue::Int(128)));
        assert_eq!(b.value(3), Some(ConstValue::Bool(false)));
        assert_eq!(b.value(4), None);
        assert_eq!(b.texture(5), Some(TextureId(0)));

        // Missing flag, out-of-range light, wrong type for spec.
        let errors = Binding::new(
            &s,
            &[
                ("light".into(), ConstValue::Float(1.5)),
                ("spec".into(), ConstValue::Float(2.0)),
            ],
        )
        .unwrap_err();
        assert_eq!(errors.len(), 3, "{errors:?}");
        assert!(errors.iter().any(|e| e.code() == Code::OutOfRange));
        assert!(
            errors.iter().any(|e| e.code() == Code::MissingUniformValue
                && e.to_string().contains("--set flag=VALUE"))
        );
        let wrong = errors
            .iter()
            .find(|e| matches!(e.kind, BindingErrorKind::WrongType { .. }))
            .unwrap();
        assert_eq!(
            wrong.to_string(),
            "`spec` is an int, but the value is a float"
        );
        assert!(wrong.to_diagnostic().is_some());
    }

    #[test]
    fn unit_values_are_normalized_with_a_warning_past_one_percent() {
        let s = surface();
        let set = |v: [f64; 3]| {
            Binding::new(
                &s,
                &[
                    ("L".into(), ConstValue::Vec3(v)),
                    ("flag".into(), ConstValue::Bool(true)),
                ],
            )
        };
        let b = set([0.0, 3.0, 4.0]).unwrap();
        assert_eq!(b.value(0), Some(ConstValue::Vec3([0.0, 0.6, 0.8])));
        assert_eq!(b.warnings().len(), 1);
        assert_eq!(b.warnings()[0].length, 5.0);
        let b = set([0.0, 0.0, 1.005]).unwrap();
        assert!(b.warnings().is_empty());
        let errors = set([0.0, 0.0, 0.0]).unwrap_err();
        assert_eq!(errors[0].kind, BindingErrorKind::ZeroUnit);
    }
}
