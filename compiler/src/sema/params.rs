//! Surface parameters: qualifiers, types, ranges and defaults, checked and evaluated into
//! [`ir::Param`]s. Varyings are `float`, `vec2` or `vec3` and alone may be `perspective`;
//! ranges (`in [lo, hi]`, `unit`, `length in [a, b]`) and defaults are constants, defaults lie
//! in their range, and a `unit` default is normalized (W0001 when it was more than 1 % from
//! unit length). Textures have neither default nor range.

use super::lower::{Lowerer, duplicate_param, type_of};
use crate::diag::{Code, Diagnostic};
use crate::ir::{self, ConstValue, ParamKind, ParamRange, Type};
use crate::span::Span;
use crate::syntax::ast::{self, Ident, Qualifier, RangeDecl};

impl<'p> Lowerer<'p> {
    /// The parameters of `s`, as far as they are valid (every parameter gets an entry, so that
    /// the body can still be checked).
    pub fn surface_params(&mut self, file: usize, s: &'p ast::Surface) -> Vec<ir::Param> {
        let names: Vec<String> = s.params.iter().map(|p| p.name.name.clone()).collect();
        let mut seen: Vec<&Ident> = Vec::new();
        let mut params = Vec::with_capacity(s.params.len());
        for p in &s.params {
            self.check_name(&p.name, "parameter");
            if let Some(first) = seen.iter().find(|i| i.name == p.name.name) {
                let d = duplicate_param(&p.name, first.span);
                self.report(d);
            }
            seen.push(&p.name);
            params.push(self.surface_param(file, p, &names));
        }
        params
    }

    fn surface_param(
        &mut self,
        file: usize,
        p: &'p ast::SurfaceParam,
        names: &[String],
    ) -> ir::Param {
        let ty = type_of(p.ty.name);
        let kind = match p.qualifier {
            Qualifier::Uniform => ParamKind::Uniform,
            Qualifier::Varying => ParamKind::Varying,
        };
        if kind == ParamKind::Varying && !ty.is_float_like() {
            let mut d = Diagnostic::new(
                Code::BadParameter,
                p.ty.span,
                format!("a varying is a `float`, `vec2` or `vec3`, not a `{ty}`"),
            )
            .with_secondary(p.qualifier_span, "per pixel because of this");
            if matches!(ty, Type::Int | Type::Bool | Type::Texture) {
                d = d.with_note(format!(
                    "a `{ty}` is the same for every pixel: make it a `uniform`"
                ));
            }
            self.report(d);
        }
        if let Some(span) = p.perspective
            && kind != ParamKind::Varying
        {
            let d = Diagnostic::new(
                Code::BadParameter,
                span,
                "`perspective` applies to varyings only",
            )
            .with_label("a uniform is not interpolated");
            self.report(d);
        }
        let range = p
            .range
            .as_ref()
            .and_then(|r| self.param_range(file, r, ty, names));
        let default = match &p.default {
            None => None,
            Some(e) if ty == Type::Texture => {
                let d = Diagnostic::new(
                    Code::BadParameter,
                    e.span,
                    "a texture parameter has no default",
                )
                .with_note("the scene binds an image to it");
                self.report(d);
                None
            }
            Some(e) => {
                let value = self.const_expr(file, e, Some(ty), names.to_vec(), || {
                    format!("the default of `{}`", p.name.name)
                });
                value.and_then(|v| self.check_default(v, range, e.span, &p.name))
            }
        };
        ir::Param {
            name: p.name.name.clone(),
            span: p.name.span,
            kind,
            ty,
            range,
            perspective: p.perspective.is_some() && kind == ParamKind::Varying,
            default,
        }
    }

    fn param_range(
        &mut self,
        file: usize,
        r: &'p RangeDecl,
        ty: Type,
        names: &[String],
    ) -> Option<ParamRange> {
        let wrong_type = |what: &str, allowed: &str| {
            Diagnostic::new(
                Code::RangeOnWrongType,
                r.span(),
                format!("a `{ty}` parameter cannot have {what}"),
            )
            .with_note(allowed.to_string())
        };
        match r {
            RangeDecl::Interval { lo, hi, span } => {
                if !(ty == Type::Int || ty.is_float_like()) {
                    let d = wrong_type(
                        "a range",
                        "ranges apply to `float`, `int`, `vec2` and `vec3` parameters",
                    );
                    return self.fail(d);
                }
                let scalar = if ty == Type::Int {
                    Type::Int
                } else {
                    Type::Float
                };
                let (lo, hi) = self.range_bounds(file, lo, hi, scalar, names)?;
                self.ordered(lo, hi, *span)?;
                Some(ParamRange::Interval { lo, hi })
            }
            RangeDecl::Unit { .. } => {
                if !matches!(ty, Type::Vec2 | Type::Vec3) {
                    return self.fail(wrong_type(
                        "`unit`",
                        "`unit` applies to vectors: `vec2` and `vec3`",
                    ));
                }
                Some(ParamRange::Unit)
            }
            RangeDecl::Length { lo, hi, span } => {
                if !matches!(ty, Type::Vec2 | Type::Vec3) {
                    return self.fail(wrong_type(
                        "a length range",
                        "`length in [a, b]` applies to vectors: `vec2` and `vec3`",
                    ));
                }
                let (lo, hi) = self.range_bounds(file, lo, hi, Type::Float, names)?;
                if lo < 0.0 {
                    let d = Diagnostic::new(
                        Code::EmptyRange,
                        *span,
                        format!("a length cannot be negative, but the range starts at {lo}"),
                    );
                    return self.fail(d);
                }
                self.ordered(lo, hi, *span)?;
                Some(ParamRange::Length { lo, hi })
            }
        }
    }

    fn range_bounds(
        &mut self,
        file: usize,
        lo: &'p ast::Expr,
        hi: &'p ast::Expr,
        scalar: Type,
        names: &[String],
    ) -> Option<(f64, f64)> {
        let lo_v = self.const_expr(file, lo, Some(scalar), names.to_vec(), || {
            "a range bound".into()
        });
        let hi_v = self.const_expr(file, hi, Some(scalar), names.to_vec(), || {
            "a range bound".into()
        });
        let number = |c: ConstValue| match c {
            ConstValue::Int(i) => Some(i as f64),
            ConstValue::Float(x) => Some(x),
            _ => None,
        };
        Some((number(lo_v?)?, number(hi_v?)?))
    }

    fn ordered(&mut self, lo: f64, hi: f64, span: Span) -> Option<()> {
        if lo > hi {
            let d = Diagnostic::new(
                Code::EmptyRange,
                span,
                format!("this range is empty: its lower end {lo} is above its upper end {hi}"),
            )
            .with_note("write the lower end first: `in [lo, hi]`");
            return self.fail(d);
        }
        Some(())
    }

    /// The default, checked against the range (normalized for `unit`).
    fn check_default(
        &mut self,
        v: ConstValue,
        range: Option<ParamRange>,
        span: Span,
        name: &Ident,
    ) -> Option<ConstValue> {
        let comps = v.components();
        let length = comps.iter().map(|x| x * x).sum::<f64>().sqrt();
        match range {
            None => Some(v),
            Some(ParamRange::Interval { lo, hi }) => {
                if let Some(x) = comps.iter().find(|&&x| x < lo || x > hi) {
                    let d = Diagnostic::new(
                        Code::OutOfRange,
                        span,
                        format!(
                            "the default of `{}` is outside its range [{lo}, {hi}]",
                            name.name
                        ),
                    )
                    .with_label(format!("{x} is not in [{lo}, {hi}]"));
                    return self.fail(d);
                }
                Some(v)
            }
            Some(ParamRange::Length { lo, hi }) => {
                if length < lo || length > hi {
                    let d = Diagnostic::new(
                        Code::OutOfRange,
                        span,
                        format!(
                            "the default of `{}` has length {}, outside its range [{lo}, {hi}]",
                            name.name,
                            round(length)
                        ),
                    );
                    return self.fail(d);
                }
                Some(v)
            }
            Some(ParamRange::Unit) => {
                if length == 0.0 {
                    let d = Diagnostic::new(
                        Code::OutOfRange,
                        span,
                        format!(
                            "the default of the `unit` vector `{}` is the zero vector",
                            name.name
                        ),
                    )
                    .with_label("a zero vector has no direction");
                    return self.fail(d);
                }
                if (length - 1.0).abs() > 0.01 {
                    let d = Diagnostic::new(
                        Code::UnitDefaultNotUnit,
                        span,
                        format!(
                            "the default of the `unit` vector `{}` has length {}; it is normalized",
                            name.name,
                            round(length)
                        ),
                    )
                    .with_note("write a vector of length 1 to say what is meant");
                    self.report(d);
                }
                let unit: Vec<f64> = comps.iter().map(|x| x / length).collect();
                super::fold::from_components(v.ty(), &unit)
            }
        }
    }
}

/// A length for messages: 4 significant decimals.
fn round(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}
