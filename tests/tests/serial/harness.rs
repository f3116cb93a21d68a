//! Runs a primitive's program (over virtual fields, which the test places at their own
//! addresses: every field is fresh, so no allocation is needed) on the simulator over every
//! pixel of a region at once, one test case per pixel, from random memory and carry, and
//! checks the contract beyond the result: input fields never change, disabled pixels keep
//! every bit (but the saved-enable bit the accumulator clears everywhere), the enable
//! register is restored, and the clocks the simulator ran are the program's.

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::Addr;
use ppsl_compiler::back::pxpl::serial::{Serial, Src};
use ppsl_compiler::back::pxpl::vprog::Role;
use ppsl_compiler::interp::random::Rng;
use ppsl_runtime::machine::Simulator;

/// An input field of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct In {
    pub start: Addr,
    pub width: u16,
    pub signed: bool,
}

impl In {
    pub fn src(self) -> Src {
        Src::field(self.start, self.width, self.signed)
    }

    /// The smallest and largest value.
    pub fn range(self) -> (i128, i128) {
        let w = u32::from(self.width);
        match (self.width, self.signed) {
            (0, _) => (0, 0),
            (_, true) => (-(1i128 << (w - 1)), (1i128 << (w - 1)) - 1),
            (_, false) => (0, (1i128 << w) - 1),
        }
    }
}

/// A fresh emitter with input fields of the given `(width, signed)`, placed first.
pub fn emitter(fields: &[(u16, bool)]) -> (Serial, Vec<In>) {
    let mut s = Serial::new();
    let ins = fields
        .iter()
        .enumerate()
        .map(|(i, &(width, signed))| In {
            start: s.field(format!("in{i}"), width, signed, Role::Input),
            width,
            signed,
        })
        .collect();
    (s, ins)
}

/// A value of a field: uniform bits, or (one time in four) an edge value.
pub fn value(rng: &mut Rng, f: In) -> i64 {
    let (lo, hi) = f.range();
    match rng.next_u64() % 16 {
        0 => lo as i64,
        1 => hi as i64,
        2 => 0,
        3 => i64::from(!f.signed) * 2 - 1,
        _ => wrap(rng.next_u64() as i64 as i128, f.width, f.signed) as i64,
    }
}

/// `v` modulo 2^width, read with the signedness.
pub fn wrap(v: i128, width: u16, signed: bool) -> i128 {
    let w = u32::from(width);
    if w == 0 {
        return 0;
    }
    let m = v.rem_euclid(1i128 << w);
    if signed && m >= 1i128 << (w - 1) {
        m - (1i128 << w)
    } else {
        m
    }
}

/// What one run produced.
pub struct Outcome {
    /// The result per pixel, `None` where the pixel was disabled.
    pub got: Vec<Option<i128>>,
    pub clocks: u64,
}

/// A machine of `side × side` PEs with room for every virtual bit of `s`.
pub fn machine(s: &Serial, side: u32) -> Machine {
    Machine {
        array_width: side,
        array_height: side,
        memory_bits: s.v.virtual_bits().max(64).next_multiple_of(64),
        ..Machine::default()
    }
}

/// Reads an operand per pixel: a field's value times `2^shift` (floored), or a constant.
fn read(sim: &Simulator, r: Src, n: usize) -> Vec<i128> {
    match r {
        Src::Const(k) => vec![k; n],
        Src::Field {
            start,
            width,
            signed,
            shift,
        } => {
            assert!(width <= 64, "results up to 64 bits");
            let vals = if width == 0 {
                vec![0; n]
            } else {
                sim.read_field(u32::from(start), u32::from(width), signed)
                    .unwrap()
            };
            vals.iter()
                .map(|&v| {
                    let v = if signed {
                        i128::from(v)
                    } else {
                        i128::from(v as u64) & ((1i128 << width) - 1)
                    };
                    if shift >= 0 { v << shift } else { v >> -shift }
                })
                .collect()
        }
    }
}

fn snapshot(sim: &Simulator, mem: u32) -> Vec<Vec<i64>> {
    (0..mem)
        .step_by(64)
        .map(|s| sim.read_field(s, (mem - s).min(64), false).unwrap())
        .collect()
}

/// Runs `s`'s program with `inputs` (one value per pixel per input field) and the enable
/// mask (all enabled when `None`), and reads `result`.
pub fn run(
    s: &Serial,
    m: &Machine,
    inputs: &[(In, Vec<i64>)],
    enable: Option<&[bool]>,
    result: Src,
    seed: u64,
) -> Outcome {
    let n = m.pixels();
    let mem = m.memory_bits;
    let program = &s.v.program;
    program.validate(m).unwrap();
    let mut sim = Simulator::new(m);
    let mut rng = Rng::new(seed);
    for b in (0..mem).step_by(64) {
        let vals: Vec<i64> = (0..n).map(|_| rng.next_u64() as i64).collect();
        sim.write_field(b, (mem - b).min(64), &vals).unwrap();
    }
    let carry: Vec<bool> = (0..n).map(|_| rng.next_u64() & 1 == 1).collect();
    sim.write_carry(&carry).unwrap();
    for (f, vals) in inputs {
        if f.width > 0 {
            sim.write_field(u32::from(f.start), u32::from(f.width), vals)
                .unwrap();
        }
    }
    let en: Vec<bool> = enable.map_or_else(|| vec![true; n], <[bool]>::to_vec);
    sim.write_enable(&en).unwrap();
    let before = snapshot(&sim, mem);
    let ran = sim.run(program).unwrap();
    assert_eq!(ran, m.program_clocks(program), "clocks");
    assert_eq!(sim.read_enable(), en, "enable register not restored");
    let after = snapshot(&sim, mem);
    // Bits an enabled pixel may change: every field but the inputs; a disabled one: only
    // the saved-enable bit.
    let mut free = vec![0u64; before.len()];
    let mut vis = vec![0u64; before.len()];
    for f in &s.v.fields {
        for a in f.start..f.start + f.width {
            let (c, b) = (usize::from(a) / 64, a % 64);
            if f.role != Role::Input {
                free[c] |= 1 << b;
            }
            if f.name == "enable at entry" {
                vis[c] |= 1 << b;
            }
        }
    }
    for (c, (b, a)) in before.iter().zip(&after).enumerate() {
        for p in 0..n {
            let mask = if en[p] { free[c] } else { vis[c] };
            let diff = (b[p] ^ a[p]) as u64 & !mask;
            assert!(
                diff == 0,
                "pixel {p} (enabled {}): bits {diff:#x} of m{}.. changed",
                en[p],
                c * 64
            );
        }
    }
    let got = read(&sim, result, n);
    Outcome {
        got: got
            .into_iter()
            .zip(&en)
            .map(|(v, &e)| e.then_some(v))
            .collect(),
        clocks: ran,
    }
}

/// Every enabled pixel's result equals `want(pixel)` (wrapped to `width`/`signed` when
/// given); `want` returning `None` skips a pixel (an unspecified case).
pub fn check(
    out: &Outcome,
    wrap_to: Option<(u16, bool)>,
    what: &str,
    want: impl Fn(usize) -> Option<i128>,
) {
    let mut checked = 0;
    for (p, got) in out.got.iter().enumerate() {
        if let (Some(got), Some(w)) = (got, want(p)) {
            let w = wrap_to.map_or(w, |(width, signed)| wrap(w, width, signed));
            let g = wrap_to.map_or(*got, |(width, signed)| wrap(*got, width, signed));
            assert_eq!(g, w, "{what}: pixel {p}");
            checked += 1;
        }
    }
    assert!(checked > 0, "{what}: nothing checked");
}

/// Every combination of the values of some fields, in batches of `per_run` (the last
/// padded by repeating its first case).
pub fn exhaustive(fields: &[In], per_run: usize) -> Vec<Vec<Vec<i64>>> {
    let ranges: Vec<(i128, i128)> = fields.iter().map(|f| f.range()).collect();
    let total: usize = ranges
        .iter()
        .map(|(lo, hi)| (hi - lo + 1) as usize)
        .product();
    let mut batches = Vec::new();
    let mut i = 0;
    while i < total {
        let k = per_run.min(total - i);
        let mut cols: Vec<Vec<i64>> = vec![Vec::with_capacity(per_run); fields.len()];
        for idx in i..i + k {
            let mut r = idx;
            for (f, (lo, hi)) in ranges.iter().enumerate() {
                let span = (hi - lo + 1) as usize;
                cols[f].push((*lo + (r % span) as i128) as i64);
                r /= span;
            }
        }
        for col in &mut cols {
            let first = col[0];
            col.resize(per_run, first);
        }
        batches.push(cols);
        i += k;
    }
    batches
}
