//! The abstract syntax tree: what the parser builds, with a byte span on every node. It
//! records the source as written (no types, no resolution); `sema` gives it meaning.

use crate::span::Span;

/// One parsed file.
#[derive(Debug, Clone, PartialEq)]
pub struct File {
    pub items: Vec<Item>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Surface(Surface),
    Function(Function),
    Const(Const),
    Import(Import),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Surface(s) => s.span,
            Item::Function(f) => f.span,
            Item::Const(c) => c.span,
            Item::Import(i) => i.span,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// `import "path";`
#[derive(Debug, Clone, PartialEq)]
pub struct Import {
    /// The path as written, without the quotes.
    pub path: String,
    /// The span of the string literal.
    pub path_span: Span,
    pub span: Span,
}

/// `const NAME [: T] = EXPR;`
#[derive(Debug, Clone, PartialEq)]
pub struct Const {
    pub name: Ident,
    pub ty: Option<TypeExpr>,
    pub value: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TypeName {
    Float,
    Int,
    Bool,
    Vec2,
    Vec3,
    Texture,
}

impl TypeName {
    pub fn as_str(self) -> &'static str {
        match self {
            TypeName::Float => "float",
            TypeName::Int => "int",
            TypeName::Bool => "bool",
            TypeName::Vec2 => "vec2",
            TypeName::Vec3 => "vec3",
            TypeName::Texture => "texture",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct TypeExpr {
    pub name: TypeName,
    pub span: Span,
}

/// `fn NAME(a: T, ...) -> T { BODY }`
#[derive(Debug, Clone, PartialEq)]
pub struct Function {
    pub name: Ident,
    pub params: Vec<FnParam>,
    pub ret: TypeExpr,
    pub body: Block,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct FnParam {
    pub name: Ident,
    pub ty: TypeExpr,
    pub span: Span,
}

/// `surface NAME(PARAMS) -> float | vec3 { BODY }`
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    pub name: Ident,
    pub params: Vec<SurfaceParam>,
    pub ret: TypeExpr,
    pub body: Block,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Qualifier {
    Uniform,
    Varying,
}

/// `varying NAME: TYPE [RANGE] [perspective] [= DEFAULT]` or
/// `uniform NAME: TYPE [RANGE] [= DEFAULT]`.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceParam {
    pub qualifier: Qualifier,
    pub qualifier_span: Span,
    pub name: Ident,
    pub ty: TypeExpr,
    pub range: Option<RangeDecl>,
    /// The span of the `perspective` keyword, when present.
    pub perspective: Option<Span>,
    pub default: Option<Expr>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum RangeDecl {
    /// `in [lo, hi]`
    Interval { lo: Expr, hi: Expr, span: Span },
    /// `unit`
    Unit { span: Span },
    /// `length in [lo, hi]`
    Length { lo: Expr, hi: Expr, span: Span },
}

impl RangeDecl {
    pub fn span(&self) -> Span {
        match self {
            RangeDecl::Interval { span, .. }
            | RangeDecl::Unit { span }
            | RangeDecl::Length { span, .. } => *span,
        }
    }
}

/// `{ stmt* }`
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub stmts: Vec<Stmt>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Stmt {
    pub kind: StmtKind,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AssignOp {
    /// `=`
    Set,
    /// `+=`
    Add,
    /// `-=`
    Sub,
    /// `*=`
    Mul,
    /// `/=`
    Div,
}

/// The left side of an assignment: `x` or `x.y` / `x.xy`.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    pub name: Ident,
    /// The swizzle letters and their span, for component assignment.
    pub components: Option<Ident>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum StmtKind {
    /// `let x [: T] = e;`
    Let {
        name: Ident,
        ty: Option<TypeExpr>,
        value: Expr,
    },
    /// `var x [: T] = e;`
    Var {
        name: Ident,
        ty: Option<TypeExpr>,
        value: Expr,
    },
    /// `place op= e;`
    Assign {
        place: Place,
        op: AssignOp,
        value: Expr,
    },
    /// `if c { .. } [else if ..] [else { .. }]`; an `else if` is an `Else` block holding one `If`.
    If {
        cond: Expr,
        then: Block,
        otherwise: Option<Block>,
    },
    /// `for i in A..B { .. }`
    For {
        var: Ident,
        start: Expr,
        end: Expr,
        body: Block,
    },
    /// `return e;`
    Return { value: Expr },
    /// `{ .. }`
    Block(Block),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Not,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Mul,
    Div,
    Add,
    Sub,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinaryOp {
    pub fn as_str(self) -> &'static str {
        match self {
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::And => "&&",
            BinaryOp::Or => "||",
        }
    }

    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge | BinaryOp::Eq | BinaryOp::Ne
        )
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    Int(i64),
    Float(f64),
    Bool(bool),
    Name(Ident),
    /// `vec2(..)`, `vec3(..)`, `float(..)` (and the other type names, which sema rejects).
    Construct {
        ty: TypeExpr,
        args: Vec<Expr>,
    },
    Call {
        callee: Ident,
        args: Vec<Expr>,
    },
    /// `base.xyz`
    Swizzle {
        base: Box<Expr>,
        components: Ident,
    },
    Unary {
        op: UnaryOp,
        operand: Box<Expr>,
    },
    Binary {
        op: BinaryOp,
        lhs: Box<Expr>,
        rhs: Box<Expr>,
    },
    /// `( e )`, kept so that diagnostics and the chained-comparison check see the source.
    Paren(Box<Expr>),
}
