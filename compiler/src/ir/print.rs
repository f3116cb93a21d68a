//! The readable text form of the IR (`ppsl build X --emit ir`, the IR snapshots).
//!
//! The form is stable (snapshot tests compare it) and says everything a value is:
//!
//! ```text
//! surface phong -> float
//!   param 0: varying N: vec3 in [-1.0, 1.0]
//!   param 3: uniform L: vec3 unit = vec3(0.0, 0.0, 1.0)
//!   %0 = param.varying vec3 N
//!   %1 = normalize.varying vec3 %0                      ; phong.ppsl:10:13
//!   %2 = literal.const float 0.5
//!   %3 = mul.varying vec3 %1, %2
//!   %4 = select.varying vec3 %9 ? %3 : %1
//!   return %4
//! ```
//!
//! Each value line is `%index = op.uniformity type operands`; built-ins print by the names
//! users call them; floats print in the shortest form that reads back to the same `f64`.
//! Spans print as `; file:line:col` only when a [`SourceMap`] is given, so that snapshots
//! without one do not depend on byte offsets.

use std::fmt::Write;

use super::{Axis, ConstValue, Expr, ParamKind, ParamRange, Surface, UnaryOp};
use crate::span::{SourceMap, Span};

/// The column at which span comments start (when the line is shorter).
const COMMENT_COLUMN: usize = 52;

/// The text form of one surface.
pub fn print_surface(surface: &Surface, sources: Option<&SourceMap>) -> String {
    let mut out = String::new();
    let header = format!("surface {} -> {}", surface.name, surface.result);
    push_line(&mut out, header, surface.span, sources);
    for (index, param) in surface.params.iter().enumerate() {
        let kind = match param.kind {
            ParamKind::Uniform => "uniform",
            ParamKind::Varying => "varying",
        };
        let mut line = format!("  param {index}: {kind} {}: {}", param.name, param.ty);
        if let Some(range) = &param.range {
            line.push(' ');
            line.push_str(&range_text(range));
        }
        if param.perspective {
            line.push_str(" perspective");
        }
        if let Some(default) = &param.default {
            let _ = write!(line, " = {}", const_text(default));
        }
        push_line(&mut out, line, param.span, sources);
    }
    for (handle, value) in surface.values.iter() {
        let line = format!(
            "  {handle} = {}.{} {} {}",
            op_name(&value.expr),
            value.uniformity.as_str(),
            value.ty,
            operands_text(surface, &value.expr)
        );
        push_line(
            &mut out,
            line.trim_end().to_string(),
            surface.values.span(handle),
            sources,
        );
    }
    let _ = writeln!(out, "  return {}", surface.output);
    out
}

fn push_line(out: &mut String, line: String, span: Span, sources: Option<&SourceMap>) {
    out.push_str(&line);
    if let Some(location) = sources.and_then(|map| span_text(map, span)) {
        let pad = COMMENT_COLUMN.saturating_sub(line.chars().count()).max(1);
        out.extend(std::iter::repeat_n(' ', pad));
        out.push_str("; ");
        out.push_str(&location);
    }
    out.push('\n');
}

/// `file:line:col` of a span's start, if the span is in the map.
fn span_text(map: &SourceMap, span: Span) -> Option<String> {
    let (_, file) = map.files().find(|(id, _)| *id == span.file)?;
    let (line, column) = file.line_col(span.start as usize);
    Some(format!("{}:{line}:{column}", file.name))
}

/// The operation part of a value line: its kind, or the built-in's name.
fn op_name(expr: &Expr) -> &'static str {
    match expr {
        Expr::Literal(_) => "literal",
        Expr::Param(_) => "param",
        Expr::Input(_) => "input",
        Expr::Derivative { axis: Axis::X, .. } => "ddx",
        Expr::Derivative { axis: Axis::Y, .. } => "ddy",
        Expr::Compose(_) => "compose",
        Expr::Splat { .. } => "splat",
        Expr::Extract { .. } => "extract",
        Expr::Unary { op, .. } => match op {
            UnaryOp::Neg => "neg",
            UnaryOp::Not => "not",
            UnaryOp::IntToFloat => "float",
        },
        Expr::Binary { op, .. } => op.as_str(),
        Expr::Select { .. } => "select",
        Expr::Call { fun, .. } => fun.name(),
    }
}

fn operands_text(surface: &Surface, expr: &Expr) -> String {
    let param_name = |p: usize| {
        surface
            .params
            .get(p)
            .map_or_else(|| format!("<param {p}>"), |param| param.name.clone())
    };
    let list = |handles: &[super::Handle<super::Value>]| {
        handles
            .iter()
            .map(|h| h.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match expr {
        Expr::Literal(c) => const_text(c),
        Expr::Param(p) | Expr::Derivative { param: p, .. } => param_name(*p),
        Expr::Input(input) => input.name().to_string(),
        Expr::Compose(parts) => list(parts),
        Expr::Splat { value, .. } => value.to_string(),
        Expr::Extract { vector, index } => {
            let letter = ["x", "y", "z"].get(*index as usize).copied().unwrap_or("?");
            format!("{vector}.{letter}")
        }
        Expr::Unary { arg, .. } => arg.to_string(),
        Expr::Binary { lhs, rhs, .. } => format!("{lhs}, {rhs}"),
        Expr::Select {
            cond,
            accept,
            reject,
        } => format!("{cond} ? {accept} : {reject}"),
        Expr::Call { args, .. } => list(args),
    }
}

/// A float in the shortest form that reads back to the same value (`0.5`, `1.0`, `1e-7`).
pub fn float_text(x: f64) -> String {
    format!("{x:?}")
}

/// A constant as source-like text: `true`, `128`, `0.5`, `vec3(0.0, 0.0, 1.0)`.
pub fn const_text(c: &ConstValue) -> String {
    let vector = |name: &str, parts: &[f64]| {
        let parts: Vec<String> = parts.iter().map(|&x| float_text(x)).collect();
        format!("{name}({})", parts.join(", "))
    };
    match c {
        ConstValue::Bool(b) => b.to_string(),
        ConstValue::Int(i) => i.to_string(),
        ConstValue::Float(x) => float_text(*x),
        ConstValue::Vec2(v) => vector("vec2", v),
        ConstValue::Vec3(v) => vector("vec3", v),
    }
}

/// A declared range as the language writes it.
pub fn range_text(range: &ParamRange) -> String {
    match range {
        ParamRange::Interval { lo, hi } => {
            format!("in [{}, {}]", float_text(*lo), float_text(*hi))
        }
        ParamRange::Unit => "unit".to_string(),
        ParamRange::Length { lo, hi } => {
            format!("length in [{}, {}]", float_text(*lo), float_text(*hi))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::builder::Builder;
    use crate::ir::{BinaryOp, Builtin, Param, Type};

    fn param(name: &str, kind: ParamKind, ty: Type) -> Param {
        Param {
            name: name.into(),
            span: Span::default(),
            kind,
            ty,
            range: None,
            perspective: false,
            default: None,
        }
    }

    #[test]
    fn prints_header_values_and_return() {
        let mut n = param("N", ParamKind::Varying, Type::Vec3);
        n.range = Some(ParamRange::Interval { lo: -1.0, hi: 1.0 });
        let mut l = param("L", ParamKind::Uniform, Type::Vec3);
        l.range = Some(ParamRange::Unit);
        l.default = Some(ConstValue::Vec3([0.0, 0.0, 1.0]));
        let mut b = Builder::new(vec![n, l]);
        let s = Span::default();
        let pn = b.emit(Expr::Param(0), s);
        let pl = b.emit(Expr::Param(1), s);
        let nn = b.emit(
            Expr::Call {
                fun: Builtin::Normalize,
                args: vec![pn],
            },
            s,
        );
        let d = b.emit(
            Expr::Call {
                fun: Builtin::Dot,
                args: vec![pl, nn],
            },
            s,
        );
        let tenth = b.float(0.1, s);
        let m = b.emit(
            Expr::Binary {
                op: BinaryOp::Mul,
                lhs: d,
                rhs: tenth,
            },
            s,
        );
        let surface = b.finish("demo".into(), s, Type::Float, m);
        let text = print_surface(&surface, None);
        assert_eq!(
            text,
            "surface demo -> float\n\
             \x20 param 0: varying N: vec3 in [-1.0, 1.0]\n\
             \x20 param 1: uniform L: vec3 unit = vec3(0.0, 0.0, 1.0)\n\
             \x20 %0 = param.varying vec3 N\n\
             \x20 %1 = param.uniform vec3 L\n\
             \x20 %2 = normalize.varying vec3 %0\n\
             \x20 %3 = dot.varying float %1, %2\n\
             \x20 %4 = literal.const float 0.1\n\
             \x20 %5 = mul.varying float %3, %4\n\
             \x20 return %5\n"
        );
    }

    #[test]
    fn spans_print_with_a_source_map() {
        let mut map = SourceMap::new();
        let file = map.add_text("a.ppsl", "surface s() -> float {\n    return 0.25;\n}\n");
        let mut b = Builder::new(Vec::new());
        let lit = b.float(0.25, Span::new(file, 34, 38));
        let surface = b.finish("s".into(), Span::new(file, 0, 9), Type::Float, lit);
        let text = print_surface(&surface, Some(&map));
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].starts_with("surface s -> float"));
        assert!(lines[0].ends_with("; a.ppsl:1:1"), "{}", lines[0]);
        assert!(lines[1].ends_with("; a.ppsl:2:12"), "{}", lines[1]);
    }

    #[test]
    fn floats_round_trip() {
        for x in [0.1, 1.0 / 3.0, 1e-7, 123456789.125, -0.0, 2.5e300] {
            assert_eq!(float_text(x).parse::<f64>().unwrap().to_bits(), x.to_bits());
        }
        assert_eq!(float_text(0.8), "0.8");
    }
}
