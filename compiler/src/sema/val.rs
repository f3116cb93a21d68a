//! The values sema computes with while it walks a body: an IR handle (or, when only checking,
//! an opaque stand-in) together with the type and uniformity the language gives it.

use crate::ir::{Handle, Type, Uniformity, Value};

/// Where a [`Val`] lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Repr {
    /// An emitted IR value.
    Ir(Handle<Value>),
    /// A value of known type and uniformity but no IR: what a body walked only to be checked
    /// (an uncalled function, the branch a constant condition skips) computes.
    Opaque,
}

/// A typed value during lowering.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Val {
    pub ty: Type,
    pub uni: Uniformity,
    pub repr: Repr,
    /// Built from integer literals only (`2`, `-1`, `2 + 1`): such an `int` becomes a `float`
    /// where a float is expected. A named `int` (a constant, a loop variable) never does.
    pub soft: bool,
}

impl Val {
    pub fn opaque(ty: Type, uni: Uniformity) -> Val {
        Val {
            ty,
            uni,
            repr: Repr::Opaque,
            soft: false,
        }
    }

    pub fn handle(self) -> Option<Handle<Value>> {
        match self.repr {
            Repr::Ir(h) => Some(h),
            Repr::Opaque => None,
        }
    }

    pub fn hard(self) -> Val {
        Val {
            soft: false,
            ..self
        }
    }
}

/// Which pixels have finished (returned) so far, relative to the start of the body.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mask {
    /// All pixels (`true`) or none (`false`).
    All(bool),
    /// Those where this `bool` holds.
    Some(Val),
}
