//! The built-in functions: their names, their operands in the IR and the type of their
//! result. Their meaning in exact arithmetic is [`eval`] — the single definition that the
//! interpreter runs and every backend is checked against; each backend lowers them its own way.

use super::Type;

/// A built-in function as it appears in [`super::Expr::Call`]. Componentwise built-ins take
/// operands of one type (sema has splatted scalars), and apply per component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Builtin {
    /// `abs(x)`, componentwise.
    Abs,
    /// `min(a, b)`, componentwise.
    Min,
    /// `max(a, b)`, componentwise.
    Max,
    /// `clamp(x, lo, hi) = min(max(x, lo), hi)`, componentwise.
    Clamp,
    /// `mix(a, b, t) = a + t·(b − a)`, componentwise.
    Mix,
    /// `step(edge, x)`: 0 where `x < edge`, else 1, componentwise.
    Step,
    /// `smoothstep(e0, e1, x)`: `t²(3 − 2t)` with `t = clamp((x − e0)/(e1 − e0), 0, 1)`.
    Smoothstep,
    /// `floor(x)`, componentwise.
    Floor,
    /// `fract(x) = x − floor(x)`, componentwise.
    Fract,
    /// `sqrt(x)`, 0 for negative `x`, componentwise.
    Sqrt,
    /// `inversesqrt(x) = 1/sqrt(x)`, componentwise (unbounded near 0: a warning, not an error).
    InverseSqrt,
    /// `pow(x, n)`: `x` float or vector, `n` a uniform or constant `int ≥ 0`; `pow(x, 0) = 1`.
    Pow,
    /// `sin(x)`, radians, componentwise.
    Sin,
    /// `cos(x)`, radians, componentwise.
    Cos,
    /// `dot(a, b)`: two vectors of one size, a float.
    Dot,
    /// `cross(a, b)`: two vec3, a vec3.
    Cross,
    /// `length(v)`: a float.
    Length,
    /// `normalize(v) = v / length(v)`, the zero vector for a zero `v`.
    Normalize,
    /// `reflect(i, n) = i − 2·dot(n, i)·n`.
    Reflect,
    /// `sample(tex, uv, footprint)`: the texture's filtered color (vec3) at `uv` (wrapping);
    /// `footprint` is `fwidth(uv)` (a vec2) choosing the MIP level, or absent: the finest level.
    Sample,
}

impl Builtin {
    /// How many operands a call of it takes (after sema's explicit broadcasting).
    pub fn arity(self) -> std::ops::RangeInclusive<usize> {
        match self {
            Builtin::Abs
            | Builtin::Floor
            | Builtin::Fract
            | Builtin::Sqrt
            | Builtin::InverseSqrt
            | Builtin::Sin
            | Builtin::Cos
            | Builtin::Length
            | Builtin::Normalize => 1..=1,
            Builtin::Min
            | Builtin::Max
            | Builtin::Step
            | Builtin::Pow
            | Builtin::Dot
            | Builtin::Cross
            | Builtin::Reflect => 2..=2,
            Builtin::Clamp | Builtin::Mix | Builtin::Smoothstep => 3..=3,
            Builtin::Sample => 2..=3,
        }
    }

    pub const ALL: [Builtin; 20] = [
        Builtin::Abs,
        Builtin::Min,
        Builtin::Max,
        Builtin::Clamp,
        Builtin::Mix,
        Builtin::Step,
        Builtin::Smoothstep,
        Builtin::Floor,
        Builtin::Fract,
        Builtin::Sqrt,
        Builtin::InverseSqrt,
        Builtin::Pow,
        Builtin::Sin,
        Builtin::Cos,
        Builtin::Dot,
        Builtin::Cross,
        Builtin::Length,
        Builtin::Normalize,
        Builtin::Reflect,
        Builtin::Sample,
    ];

    /// The name users call it by.
    pub fn name(self) -> &'static str {
        match self {
            Builtin::Abs => "abs",
            Builtin::Min => "min",
            Builtin::Max => "max",
            Builtin::Clamp => "clamp",
            Builtin::Mix => "mix",
            Builtin::Step => "step",
            Builtin::Smoothstep => "smoothstep",
            Builtin::Floor => "floor",
            Builtin::Fract => "fract",
            Builtin::Sqrt => "sqrt",
            Builtin::InverseSqrt => "inversesqrt",
            Builtin::Pow => "pow",
            Builtin::Sin => "sin",
            Builtin::Cos => "cos",
            Builtin::Dot => "dot",
            Builtin::Cross => "cross",
            Builtin::Length => "length",
            Builtin::Normalize => "normalize",
            Builtin::Reflect => "reflect",
            Builtin::Sample => "sample",
        }
    }

    pub fn from_name(name: &str) -> Option<Builtin> {
        Builtin::ALL.iter().copied().find(|b| b.name() == name)
    }

    /// Whether the built-in applies per component to operands of one type.
    pub fn is_componentwise(self) -> bool {
        !matches!(
            self,
            Builtin::Pow
                | Builtin::Dot
                | Builtin::Cross
                | Builtin::Length
                | Builtin::Normalize
                | Builtin::Reflect
                | Builtin::Sample
        )
    }

    /// The result type for well-formed IR operand types (sema checks them first).
    pub fn result_type(self, args: &[Type]) -> Type {
        match self {
            Builtin::Dot | Builtin::Length => Type::Float,
            Builtin::Sample => Type::Vec3,
            Builtin::Step => args.get(1).copied().unwrap_or(Type::Float),
            Builtin::Smoothstep => args.get(2).copied().unwrap_or(Type::Float),
            _ => args.first().copied().unwrap_or(Type::Float),
        }
    }
}

/// Names that user code may not redefine besides the built-in functions: `fwidth` and
/// `select`, which sema expands itself.
pub const SPECIAL_FUNCTIONS: [&str; 2] = ["fwidth", "select"];

/// The exact meaning of a built-in other than [`Builtin::Sample`] (which needs a texture), on
/// the float components of its operands (`pow`'s exponent as its integer value). Returns the
/// components of the result.
pub fn eval(fun: Builtin, args: &[&[f64]]) -> Vec<f64> {
    let n = match fun {
        Builtin::Dot | Builtin::Length => 1,
        Builtin::Cross => 3,
        Builtin::Smoothstep => args[2].len(),
        Builtin::Step => args[1].len(),
        _ => args[0].len(),
    };
    let mut out = vec![0.0; n];
    eval_into(fun, args, &mut out);
    out
}

/// [`eval`] writing the result's components into `out` (which has exactly as many), without
/// allocating: the interpreter's inner loop. This is the one definition of each formula.
pub fn eval_into(fun: Builtin, args: &[&[f64]], out: &mut [f64]) {
    let unary = |out: &mut [f64], f: fn(f64) -> f64| {
        for (o, &x) in out.iter_mut().zip(args[0]) {
            *o = f(x);
        }
    };
    let zip2 = |out: &mut [f64], f: fn(f64, f64) -> f64| {
        for (i, o) in out.iter_mut().enumerate() {
            *o = f(args[0][i], args[1][i]);
        }
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    match fun {
        Builtin::Abs => unary(out, f64::abs),
        Builtin::Min => zip2(out, min),
        Builtin::Max => zip2(out, max),
        Builtin::Clamp => {
            for (i, o) in out.iter_mut().enumerate() {
                *o = min(max(args[0][i], args[1][i]), args[2][i]);
            }
        }
        Builtin::Mix => {
            for (i, o) in out.iter_mut().enumerate() {
                *o = args[0][i] + args[2][i] * (args[1][i] - args[0][i]);
            }
        }
        Builtin::Step => zip2(out, |edge, x| if x < edge { 0.0 } else { 1.0 }),
        Builtin::Smoothstep => {
            for (i, o) in out.iter_mut().enumerate() {
                *o = smoothstep(args[0][i], args[1][i], args[2][i]);
            }
        }
        Builtin::Floor => unary(out, f64::floor),
        Builtin::Fract => unary(out, |x| x - x.floor()),
        Builtin::Sqrt => unary(out, |x| if x > 0.0 { x.sqrt() } else { 0.0 }),
        Builtin::InverseSqrt => unary(out, |x| 1.0 / x.sqrt()),
        Builtin::Pow => {
            let n = args[1][0].max(0.0) as u64;
            for (o, &x) in out.iter_mut().zip(args[0]) {
                *o = powi(x, n);
            }
        }
        Builtin::Sin => unary(out, f64::sin),
        Builtin::Cos => unary(out, f64::cos),
        Builtin::Dot => out[0] = dot(args[0], args[1]),
        Builtin::Cross => {
            let (a, b) = (args[0], args[1]);
            out[0] = a[1] * b[2] - a[2] * b[1];
            out[1] = a[2] * b[0] - a[0] * b[2];
            out[2] = a[0] * b[1] - a[1] * b[0];
        }
        Builtin::Length => out[0] = dot(args[0], args[0]).sqrt(),
        Builtin::Normalize => {
            let len = dot(args[0], args[0]).sqrt();
            for (o, &x) in out.iter_mut().zip(args[0]) {
                *o = if len > 0.0 { x / len } else { 0.0 };
            }
        }
        Builtin::Reflect => {
            let (i, n) = (args[0], args[1]);
            let d = 2.0 * dot(n, i);
            for (o, (a, b)) in out.iter_mut().zip(i.iter().zip(n)) {
                *o = a - d * b;
            }
        }
        Builtin::Sample => panic!("sample needs a texture: the interpreter evaluates it"),
    }
}

/// `min(a, b)`: `a < b ? a : b`, and the other operand when one is NaN. Unlike `f64::min`,
/// which may return either zero of `min(-0, +0)`, it is one function the JIT computes the same
/// way (a `minps`): a division by the result then gives the same infinity on both.
pub fn min(a: f64, b: f64) -> f64 {
    if b.is_nan() || a < b { a } else { b }
}

/// `max(a, b)`: `b < a ? a : b`, and the other operand when one is NaN (see [`min`]).
pub fn max(a: f64, b: f64) -> f64 {
    if b.is_nan() || b < a { a } else { b }
}

fn smoothstep(e0: f64, e1: f64, x: f64) -> f64 {
    // GLSL leaves e0 >= e1 undefined; ppsl defines it as a step at e0, so every input has a
    // value and no backend divides by zero.
    if e1 <= e0 {
        return if x < e0 { 0.0 } else { 1.0 };
    }
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// `x^n` by repeated squaring, the way the machine computes it (and exactly `x^n` in reals).
pub fn powi(x: f64, mut n: u64) -> f64 {
    let mut result = 1.0;
    let mut base = x;
    while n > 0 {
        if n & 1 == 1 {
            result *= base;
        }
        base *= base;
        n >>= 1;
    }
    result
}

#[cfg(test)]
mod min_max_tests {
    use super::*;

    #[test]
    fn min_and_max_are_the_jits_selects() {
        // `b < a ? a : b` and `a < b ? a : b`: of two zeros, the second.
        assert!(max(-0.0, 0.0).is_sign_positive());
        assert!(max(0.0, -0.0).is_sign_negative());
        assert!(min(-0.0, 0.0).is_sign_positive());
        assert!(min(0.0, -0.0).is_sign_negative());
        assert_eq!(max(f64::NAN, 2.0), 2.0);
        assert_eq!(max(2.0, f64::NAN), 2.0);
        assert_eq!(min(f64::NAN, -2.0), -2.0);
        assert_eq!(
            eval(Builtin::Clamp, &[&[-0.0], &[0.0], &[1.0]])[0].to_bits(),
            0
        );
    }
}
