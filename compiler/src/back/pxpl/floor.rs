//! The cost floor (docs/design.md "The cost floor"): what each operation the lowering emits
//! would cost on a one-bit full-adder ALU at the widths the compiler chose, recorded by the
//! bit-serial primitives ([`super::serial`]) as they emit, per source span, and summed by
//! [`super::emit`] next to the clocks the code really takes. The floor is the yardstick of
//! `ppsl profile` and `--emit stats`: a line whose clocks are far above its floor wastes
//! clocks in the backend, a line at its floor only gets cheaper with narrower formats.

use crate::arch::Machine;
use crate::span::Span;

/// One operation's kind and the operand widths (bits in memory) its floor is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum FloorKind {
    /// An `n`-bit add, subtract, negate or an add of a broadcast constant: `n`.
    Add { n: u32 },
    /// A comparison over `n` bit positions: those of the operands in memory (for an order,
    /// from the higher of the operands' lowest nonzero positions up): `n`.
    Compare { n: u32 },
    /// A per-bit select or bitwise operation of `n` result bits: `n`.
    PerBit { n: u32 },
    /// A copy of `n` bits: 0 (data movement an allocator that placed the value where it
    /// is read would not need).
    Copy { n: u32 },
    /// A product of an `n`-bit field and a constant with `digits` nonzero canonical signed
    /// digits: `digits × n`.
    ConstMul { digits: u32, n: u32 },
    /// An `n × m`-bit product: `n·m`.
    Mul { n: u32, m: u32 },
    /// The square of an `n`-bit field: `n(n+1)/2` (each cross product once, the diagonal
    /// once).
    Square { n: u32 },
    /// A `q`-bit quotient by an `n`-bit divisor, by digit recurrence: `q·n` (`n²` for
    /// `n`-bit operands, the low end of the recurrence's `n²` to `1.5n²`).
    Div { q: u32, n: u32 },
    /// The square root of an `n`-bit radicand by digit recurrence: `⌈n²/4⌉`.
    Sqrt { n: u32 },
    /// CORDIC vectoring: `iters` steps of two `n`-bit additions and one `z`-bit addition.
    Cordic { iters: u32, n: u32, z: u32 },
    /// A QEE load delivering `bits` bits (guard bits included): the machine's
    /// `qee_setup_clocks` + `bits`.
    Qee { bits: u32 },
    /// One backing-store block move: the machine's `block_transfer_clocks`, or with
    /// `overlap_transfers` its issue clock (the rest can hide behind other work).
    Spill,
}

impl FloorKind {
    /// The floor's clocks on `machine`.
    pub fn clocks(self, machine: &Machine) -> u64 {
        let u = u64::from;
        match self {
            FloorKind::Add { n } | FloorKind::Compare { n } | FloorKind::PerBit { n } => u(n),
            FloorKind::Copy { .. } => 0,
            FloorKind::ConstMul { digits, n } => u(digits) * u(n),
            FloorKind::Mul { n, m } => u(n) * u(m),
            FloorKind::Square { n } => u(n) * (u(n) + 1) / 2,
            FloorKind::Div { q, n } => u(q) * u(n),
            FloorKind::Sqrt { n } => (u(n) * u(n)).div_ceil(4),
            FloorKind::Cordic { iters, n, z } => u(iters) * (2 * u(n) + u(z)),
            FloorKind::Qee { bits } => u(machine.qee_setup_clocks) + u(bits),
            FloorKind::Spill if machine.overlap_transfers => 1,
            FloorKind::Spill => u(machine.block_transfer_clocks),
        }
    }

    /// The kind's name in reports (`add`, `mul`, …).
    pub fn name(self) -> &'static str {
        match self {
            FloorKind::Add { .. } => "add",
            FloorKind::Compare { .. } => "compare",
            FloorKind::PerBit { .. } => "select",
            FloorKind::Copy { .. } => "copy",
            FloorKind::ConstMul { .. } => "constant multiply",
            FloorKind::Mul { .. } => "multiply",
            FloorKind::Square { .. } => "square",
            FloorKind::Div { .. } => "divide",
            FloorKind::Sqrt { .. } => "square root",
            FloorKind::Cordic { .. } => "cordic",
            FloorKind::Qee { .. } => "qee load",
            FloorKind::Spill => "spill transfer",
        }
    }

    /// The kind with its widths, as reports show it (`multiply 12×9`).
    pub fn describe(self) -> String {
        let name = self.name();
        match self {
            FloorKind::Add { n }
            | FloorKind::Compare { n }
            | FloorKind::PerBit { n }
            | FloorKind::Copy { n }
            | FloorKind::Square { n }
            | FloorKind::Sqrt { n } => format!("{name} {n}"),
            FloorKind::ConstMul { digits, n } => format!("{name} {digits}·{n}"),
            FloorKind::Mul { n, m } => format!("{name} {n}×{m}"),
            FloorKind::Div { q, n } => format!("{name} {q}/{n}"),
            FloorKind::Cordic { iters, n, z } => format!("{name} {iters}·({n},{n},{z})"),
            FloorKind::Qee { bits } => format!("{name} {bits}"),
            FloorKind::Spill => name.to_string(),
        }
    }
}

/// One operation the lowering emitted, with the span its code is attributed to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FloorOp {
    pub span: Span,
    pub kind: FloorKind,
}

/// The floor of `ops` on `machine`.
pub fn total(ops: &[FloorOp], machine: &Machine) -> u64 {
    ops.iter().map(|o| o.kind.clocks(machine)).sum()
}

/// `actual / floor`, or `None` for a zero floor (code whose every operation is free at its
/// floor: copies, carry moves).
pub fn ratio(actual: u64, floor: u64) -> Option<f64> {
    (floor > 0).then(|| actual as f64 / floor as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::back::pxpl::serial::{Serial, Src, Term};
    use crate::back::pxpl::vprog::Role;

    fn kinds(s: &Serial) -> Vec<FloorKind> {
        s.floors.iter().map(|o| o.kind).collect()
    }

    #[test]
    fn the_primitives_record_their_operations_once() {
        let mut s = Serial::new();
        let x = s.field("x", 10, true, Role::Input);
        let y = s.field("y", 7, false, Role::Input);
        let (x, y) = (Src::field(x, 10, true), Src::field(y, 7, false));
        let d = s.field("d", 11, true, Role::Value);
        s.add(d, 11, x, y, false, 0);
        s.copy(d, 11, x);
        s.less_into_carry(x, Src::Const(3));
        // 8 = 2³: bits 0..3 of `x` do not decide `x < 8`.
        s.less_into_carry(x, Src::Const(8));
        // 7 < x is 8 ≤ x: bits 0..3 again.
        s.less_into_carry(Src::Const(7), x);
        s.accumulate("p", &[Term::prod(x, y, 0)], 0, 17, true, false);
        s.accumulate("q", &[Term::prod(x, x, 0)], 0, 20, false, false);
        // 7 = 8 − 1: two canonical signed digits.
        s.accumulate("k", &[Term::prod(x, Src::Const(7), 0)], 0, 14, true, false);
        s.accumulate("c", &[Term::lin(Src::Const(5), 0)], 0, 4, false, false);
        assert_eq!(
            kinds(&s),
            vec![
                FloorKind::Add { n: 11 },
                FloorKind::Copy { n: 11 },
                FloorKind::Compare { n: 10 },
                FloorKind::Compare { n: 7 },
                FloorKind::Compare { n: 7 },
                FloorKind::Mul { n: 10, m: 7 },
                FloorKind::Square { n: 10 },
                FloorKind::ConstMul { digits: 2, n: 10 },
            ]
        );
        // CORDIC's additions are its own floor, not recorded again.
        let before = s.floors.len();
        s.atan2("a", x, y, 10, 6, 12);
        assert_eq!(
            kinds(&s)[before..],
            [FloorKind::Cordic {
                iters: 6,
                n: 10,
                z: 12
            }]
        );
        s.add(d, 4, x, y, false, 0);
        assert_eq!(kinds(&s).last(), Some(&FloorKind::Add { n: 4 }));
    }

    #[test]
    fn floors_follow_the_definitions() {
        let m = Machine::default();
        assert_eq!(FloorKind::Add { n: 12 }.clocks(&m), 12);
        assert_eq!(FloorKind::Copy { n: 12 }.clocks(&m), 0);
        assert_eq!(FloorKind::ConstMul { digits: 3, n: 10 }.clocks(&m), 30);
        assert_eq!(FloorKind::Mul { n: 12, m: 9 }.clocks(&m), 108);
        assert_eq!(FloorKind::Square { n: 10 }.clocks(&m), 55);
        assert_eq!(FloorKind::Div { q: 10, n: 12 }.clocks(&m), 120);
        assert_eq!(FloorKind::Sqrt { n: 9 }.clocks(&m), 21);
        assert_eq!(
            FloorKind::Cordic {
                iters: 4,
                n: 10,
                z: 8
            }
            .clocks(&m),
            112
        );
        assert_eq!(
            FloorKind::Qee { bits: 24 }.clocks(&m),
            u64::from(m.qee_setup_clocks) + 24
        );
        assert_eq!(
            FloorKind::Spill.clocks(&Machine {
                overlap_transfers: true,
                ..m.clone()
            }),
            1
        );
        assert_eq!(
            FloorKind::Spill.clocks(&m),
            u64::from(m.block_transfer_clocks)
        );
        assert_eq!(ratio(30, 0), None);
        assert_eq!(ratio(30, 20), Some(1.5));
    }
}
