//! Hand-built surfaces for the backend's unit tests (the compiler's own tests cannot wait for
//! sema): the docs/language.md Phong, value for value as sema builds it.

use crate::ir::builder::Builder;
use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Param, ParamKind, ParamRange, Surface, Type};
use crate::span::Span;

fn param(
    name: &str,
    kind: ParamKind,
    ty: Type,
    range: Option<ParamRange>,
    default: Option<ConstValue>,
) -> Param {
    Param {
        name: name.into(),
        span: Span::default(),
        kind,
        ty,
        range,
        perspective: false,
        default,
    }
}

/// docs/language.md's first shader.
pub fn phong() -> Surface {
    use ParamKind::*;
    let unit_in = Some(ParamRange::Interval { lo: 0.0, hi: 1.0 });
    let params = vec![
        param(
            "N",
            Varying,
            Type::Vec3,
            Some(ParamRange::Interval { lo: -1.0, hi: 1.0 }),
            None,
        ),
        param(
            "kd",
            Varying,
            Type::Float,
            unit_in,
            Some(ConstValue::Float(0.8)),
        ),
        param(
            "ks",
            Varying,
            Type::Float,
            unit_in,
            Some(ConstValue::Float(0.5)),
        ),
        param(
            "L",
            Uniform,
            Type::Vec3,
            Some(ParamRange::Unit),
            Some(ConstValue::Vec3([0.0, 0.0, 1.0])),
        ),
        param(
            "E",
            Uniform,
            Type::Vec3,
            Some(ParamRange::Unit),
            Some(ConstValue::Vec3([0.0, 0.0, -1.0])),
        ),
        param(
            "light",
            Uniform,
            Type::Float,
            unit_in,
            Some(ConstValue::Float(0.9)),
        ),
        param(
            "amb",
            Uniform,
            Type::Float,
            unit_in,
            Some(ConstValue::Float(0.1)),
        ),
        param("spec", Uniform, Type::Int, None, Some(ConstValue::Int(128))),
    ];
    let s = Span::default();
    let mut b = Builder::new(params);
    let p: Vec<_> = (0..8).map(|i| b.emit(Expr::Param(i), s)).collect();
    let call = |b: &mut Builder, fun, args: Vec<_>| b.emit(Expr::Call { fun, args }, s);
    let bin = |b: &mut Builder, op, lhs, rhs| b.emit(Expr::Binary { op, lhs, rhs }, s);
    let n = call(&mut b, Builtin::Normalize, vec![p[0]]);
    let r = call(&mut b, Builtin::Reflect, vec![p[4], n]);
    let ln = call(&mut b, Builtin::Dot, vec![p[3], n]);
    let zero = b.float(0.0, s);
    let diffuse = call(&mut b, Builtin::Max, vec![ln, zero]);
    let lr = call(&mut b, Builtin::Dot, vec![p[3], r]);
    let zero2 = b.float(0.0, s);
    let lr0 = call(&mut b, Builtin::Max, vec![lr, zero2]);
    let highlight = call(&mut b, Builtin::Pow, vec![lr0, p[7]]);
    let dl = bin(&mut b, BinaryOp::Mul, diffuse, p[5]);
    let sum = bin(&mut b, BinaryOp::Add, p[6], dl);
    let left = bin(&mut b, BinaryOp::Mul, sum, p[1]);
    let hl = bin(&mut b, BinaryOp::Mul, highlight, p[5]);
    let right = bin(&mut b, BinaryOp::Mul, hl, p[2]);
    let out = bin(&mut b, BinaryOp::Add, left, right);
    b.finish("phong".into(), s, Type::Float, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{Accuracy, analyze};
    use crate::ir::View;
    use crate::ir::binding::Binding;
    use crate::ir::specialize::specialize;

    #[test]
    fn dump_phong_plan() {
        let surface = phong();
        let binding = Binding::new(&surface, &[]).unwrap();
        let spec = specialize(&surface, &binding);
        let plan = analyze(&spec, &View::default(), Accuracy::default()).unwrap();
        println!("{}", plan.describe());
        println!("{:?}", plan.internals);
    }
}
