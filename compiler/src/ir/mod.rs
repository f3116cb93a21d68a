//! The one IR of ppsl, shared by the interpreter and both backends.
//!
//! A [`Surface`] is a straight-line SSA program: an [`Arena`] of typed [`Value`]s, each with a
//! source span and a [`Uniformity`], every operand an earlier value. Sema has already inlined
//! every `fn`, unrolled every loop and if-converted every `if` into [`Expr::Select`]s, so there
//! is no control flow left; what was control flow on uniform values is a `Select` on a uniform
//! condition, which binding the uniforms (see [`binding`]) folds away. Uniform parameters stay
//! symbolic ([`Expr::Param`]) so that one checked IR serves every binding.
//!
//! Invariants (checked by [`validate::validate`]): operands precede their users; binary ops and
//! componentwise built-ins take operands of one type (sema makes broadcasting explicit with
//! [`Expr::Splat`]); comparisons take scalars; no value of uniformity `Uniform` or `Constant`
//! depends on a varying one.

mod arena;
pub mod binding;
pub mod builder;
pub mod builtins;
pub mod dce;
pub mod eval;
pub mod print;
pub mod specialize;
pub mod validate;
pub mod view;

pub use arena::{Arena, Handle};
pub use builtins::Builtin;
pub use view::View;

use crate::span::Span;

/// The types of values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Type {
    Bool,
    Int,
    Float,
    Vec2,
    Vec3,
    Texture,
}

impl Type {
    /// Number of float components (1 for scalars, including `int` and `bool`).
    pub fn components(self) -> usize {
        match self {
            Type::Vec2 => 2,
            Type::Vec3 => 3,
            _ => 1,
        }
    }

    pub fn is_float_like(self) -> bool {
        matches!(self, Type::Float | Type::Vec2 | Type::Vec3)
    }

    /// The float vector (or `float`) with `n` components.
    pub fn float_with(n: usize) -> Option<Type> {
        match n {
            1 => Some(Type::Float),
            2 => Some(Type::Vec2),
            3 => Some(Type::Vec3),
            _ => None,
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            Type::Bool => "bool",
            Type::Int => "int",
            Type::Float => "float",
            Type::Vec2 => "vec2",
            Type::Vec3 => "vec3",
            Type::Texture => "texture",
        }
    }
}

impl std::fmt::Display for Type {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How a value varies across the pixels of a pass. Ordered: the uniformity of a computed value
/// is the maximum of its operands'.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Uniformity {
    /// Known at compile time.
    Constant,
    /// The same for every pixel, known to the controller before the pass.
    Uniform,
    /// Per pixel.
    Varying,
}

impl Uniformity {
    pub fn as_str(self) -> &'static str {
        match self {
            Uniformity::Constant => "const",
            Uniformity::Uniform => "uniform",
            Uniformity::Varying => "varying",
        }
    }
}

/// A compile-time value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ConstValue {
    Bool(bool),
    Int(i64),
    Float(f64),
    Vec2([f64; 2]),
    Vec3([f64; 3]),
}

impl ConstValue {
    pub fn ty(&self) -> Type {
        match self {
            ConstValue::Bool(_) => Type::Bool,
            ConstValue::Int(_) => Type::Int,
            ConstValue::Float(_) => Type::Float,
            ConstValue::Vec2(_) => Type::Vec2,
            ConstValue::Vec3(_) => Type::Vec3,
        }
    }

    /// The float components (an int or bool as 0/1-valued float).
    pub fn components(&self) -> Vec<f64> {
        match *self {
            ConstValue::Bool(b) => vec![if b { 1.0 } else { 0.0 }],
            ConstValue::Int(i) => vec![i as f64],
            ConstValue::Float(x) => vec![x],
            ConstValue::Vec2(v) => v.to_vec(),
            ConstValue::Vec3(v) => v.to_vec(),
        }
    }
}

/// The built-in per-pixel inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Input {
    /// `screen`: vec2, the pixel center (column + 0.5, row + 0.5).
    Screen,
    /// `depth`: float in [0, 1], near to far, linear in screen space.
    Depth,
    /// `P`: vec3, the eye-space position (see [`View::eye_position`]).
    Position,
    /// `I`: vec3, `normalize(P)`.
    Incident,
    /// vec2: the eye-space slopes `(x/d, y/d)` of the ray through the pixel center
    /// ([`View::eye_slope`]). Not a name users write: the microcode backend derives `P` and
    /// `I` from it, and the QEE delivers it (an affine function of the pixel's position).
    EyeSlope,
}

impl Input {
    pub fn name(self) -> &'static str {
        match self {
            Input::Screen => "screen",
            Input::Depth => "depth",
            Input::Position => "P",
            Input::Incident => "I",
            Input::EyeSlope => "eye_slope",
        }
    }

    pub fn ty(self) -> Type {
        match self {
            Input::Screen => Type::Vec2,
            Input::Depth => Type::Float,
            Input::Position | Input::Incident => Type::Vec3,
            Input::EyeSlope => Type::Vec2,
        }
    }

    /// The inputs a shader can name.
    pub const ALL: [Input; 4] = [
        Input::Screen,
        Input::Depth,
        Input::Position,
        Input::Incident,
    ];

    /// Every input, the compiler's own included (per-pixel input layouts).
    pub const EVERY: [Input; 5] = [
        Input::Screen,
        Input::Depth,
        Input::Position,
        Input::Incident,
        Input::EyeSlope,
    ];
}

/// A screen-space axis, for derivatives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    X,
    Y,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    /// Negation of a float, vector or int.
    Neg,
    /// Logical not of a bool.
    Not,
    /// `float(i)`: an int as a float.
    IntToFloat,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    /// Componentwise on floats and vectors; on ints (uniform only) integer arithmetic, `/`
    /// truncating toward zero.
    Add,
    Sub,
    Mul,
    Div,
    /// Comparisons of two scalars (float or int), giving a bool.
    Lt,
    Le,
    Gt,
    Ge,
    /// Equality of two scalars or two bools.
    Eq,
    Ne,
    /// Logical operators on bools (both sides evaluated: there is no control flow).
    And,
    Or,
}

impl BinaryOp {
    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge | BinaryOp::Eq | BinaryOp::Ne
        )
    }

    pub fn as_str(self) -> &'static str {
        match self {
            BinaryOp::Add => "add",
            BinaryOp::Sub => "sub",
            BinaryOp::Mul => "mul",
            BinaryOp::Div => "div",
            BinaryOp::Lt => "lt",
            BinaryOp::Le => "le",
            BinaryOp::Gt => "gt",
            BinaryOp::Ge => "ge",
            BinaryOp::Eq => "eq",
            BinaryOp::Ne => "ne",
            BinaryOp::And => "and",
            BinaryOp::Or => "or",
        }
    }
}

/// Index of a surface parameter in [`Surface::params`].
pub type ParamId = usize;

/// What a value computes.
#[derive(Debug, Clone, PartialEq)]
pub enum Expr {
    Literal(ConstValue),
    /// A surface parameter: uniform (symbolic until bound), varying, or a texture.
    Param(ParamId),
    Input(Input),
    /// The screen-space derivative of a `perspective` varying along an axis (from its plane
    /// equations); sema builds `fwidth` from these.
    Derivative {
        param: ParamId,
        axis: Axis,
    },
    /// A vector from scalars, one per component.
    Compose(Vec<Handle<Value>>),
    /// A scalar repeated into every component of a vector of `size` components.
    Splat {
        value: Handle<Value>,
        size: u8,
    },
    /// One component of a vector.
    Extract {
        vector: Handle<Value>,
        index: u8,
    },
    Unary {
        op: UnaryOp,
        arg: Handle<Value>,
    },
    Binary {
        op: BinaryOp,
        lhs: Handle<Value>,
        rhs: Handle<Value>,
    },
    /// `accept` where `cond` holds, `reject` elsewhere (both have the value's type).
    Select {
        cond: Handle<Value>,
        accept: Handle<Value>,
        reject: Handle<Value>,
    },
    /// A built-in function; see [`Builtin`] for its operands.
    Call {
        fun: Builtin,
        args: Vec<Handle<Value>>,
    },
}

impl Expr {
    /// This expression with every operand replaced through `map`.
    pub fn map_operands(&self, map: impl Fn(Handle<Value>) -> Handle<Value>) -> Expr {
        let expr = self;
        match expr {
            Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
                expr.clone()
            }
            Expr::Compose(parts) => Expr::Compose(parts.iter().map(|&h| map(h)).collect()),
            Expr::Splat { value, size } => Expr::Splat {
                value: map(*value),
                size: *size,
            },
            Expr::Extract { vector, index } => Expr::Extract {
                vector: map(*vector),
                index: *index,
            },
            Expr::Unary { op, arg } => Expr::Unary {
                op: *op,
                arg: map(*arg),
            },
            Expr::Binary { op, lhs, rhs } => Expr::Binary {
                op: *op,
                lhs: map(*lhs),
                rhs: map(*rhs),
            },
            Expr::Select {
                cond,
                accept,
                reject,
            } => Expr::Select {
                cond: map(*cond),
                accept: map(*accept),
                reject: map(*reject),
            },
            Expr::Call { fun, args } => Expr::Call {
                fun: *fun,
                args: args.iter().map(|&h| map(h)).collect(),
            },
        }
    }

    /// The operands, in order.
    pub fn operands(&self) -> Vec<Handle<Value>> {
        match self {
            Expr::Literal(_) | Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. } => {
                Vec::new()
            }
            Expr::Compose(parts) => parts.clone(),
            Expr::Splat { value, .. } => vec![*value],
            Expr::Extract { vector, .. } => vec![*vector],
            Expr::Unary { arg, .. } => vec![*arg],
            Expr::Binary { lhs, rhs, .. } => vec![*lhs, *rhs],
            Expr::Select {
                cond,
                accept,
                reject,
            } => vec![*cond, *accept, *reject],
            Expr::Call { args, .. } => args.clone(),
        }
    }
}

/// One SSA value.
#[derive(Debug, Clone, PartialEq)]
pub struct Value {
    pub expr: Expr,
    pub ty: Type,
    pub uniformity: Uniformity,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamKind {
    Uniform,
    Varying,
}

/// A declared range of a parameter (bounds already evaluated).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamRange {
    /// `in [lo, hi]`, per component.
    Interval { lo: f64, hi: f64 },
    /// `unit`: a vector of length 1.
    Unit,
    /// `length in [lo, hi]`.
    Length { lo: f64, hi: f64 },
}

#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    pub name: String,
    pub span: Span,
    pub kind: ParamKind,
    pub ty: Type,
    pub range: Option<ParamRange>,
    pub perspective: bool,
    /// The default, already checked against the range (and normalized for `unit`).
    pub default: Option<ConstValue>,
}

/// One checked surface, ready for binding, interpretation or a backend.
#[derive(Debug, Clone)]
pub struct Surface {
    pub name: String,
    pub span: Span,
    pub params: Vec<Param>,
    /// `float` (an intensity) or `vec3` (an RGB color).
    pub result: Type,
    pub values: Arena<Value>,
    /// The value the surface returns.
    pub output: Handle<Value>,
}

impl Surface {
    pub fn param_index(&self, name: &str) -> Option<ParamId> {
        self.params.iter().position(|p| p.name == name)
    }

    /// Which built-in inputs any value reads.
    pub fn inputs_read(&self) -> Vec<Input> {
        let mut seen = Vec::new();
        for (_, v) in self.values.iter() {
            if let Expr::Input(input) = v.expr
                && !seen.contains(&input)
            {
                seen.push(input);
            }
        }
        seen
    }
}

/// Every surface of one compiled file (and what it imports).
#[derive(Debug, Clone, Default)]
pub struct Module {
    pub surfaces: Vec<Surface>,
}

impl Module {
    pub fn surface(&self, name: &str) -> Option<&Surface> {
        self.surfaces.iter().find(|s| s.name == name)
    }
}
