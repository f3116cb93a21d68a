//! Runs one routine on the simulator over every pixel of a region at once (each pixel is one
//! test case), checking the routine's contract beyond its result: disabled pixels keep their
//! destination bits, no bit outside the destination and the scratch range changes in any
//! pixel, the enable register is restored, scratch is all released, and the returned clock
//! count is the program's.

use ppsl_compiler::back::pxpl::routines::{BumpScratch, Emitter, Loc};
use ppsl_compiler::target::Machine;
use ppsl_compiler::target::isa::{Program, QeeLoad};
use ppsl_runtime::machine::{NaiveSimulator, Simulator};

/// A small deterministic generator (tests must not depend on ambient randomness).
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }
    pub fn next(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// A value of a field: uniform bits, or (one time in four) an edge value.
    pub fn value(&mut self, loc: Loc) -> i64 {
        if loc.width == 0 {
            return 0;
        }
        let (lo, hi) = loc.range();
        let r = self.next();
        match r % 16 {
            0 => lo as i64,
            1 => hi as i64,
            2 => 0,
            3 => {
                if loc.signed {
                    -1
                } else {
                    1
                }
            }
            _ => wrap(self.next() as i64 as i128, loc) as i64,
        }
    }
    pub fn flag(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

/// `v` modulo 2^width, read with the field's signedness.
pub fn wrap(v: i128, loc: Loc) -> i128 {
    let w = u32::from(loc.width);
    if w == 0 {
        return 0;
    }
    let m = v.rem_euclid(1i128 << w);
    if loc.signed && m >= 1i128 << (w - 1) {
        m - (1i128 << w)
    } else {
        m
    }
}

/// What one run produced.
pub struct Outcome {
    /// The destination per pixel, `None` where the pixel was disabled.
    pub dst: Vec<Option<i128>>,
    pub clocks: u64,
}

/// A run: inputs written into fields, the rest of memory random.
pub struct Run<'a> {
    pub machine: &'a Machine,
    pub inputs: Vec<(Loc, Vec<i64>)>,
    pub dst: Loc,
    /// Scratch comes from `scratch_from..memory_bits`.
    pub scratch_from: u16,
    /// Per-pixel enable (all enabled when `None`).
    pub enable: Option<Vec<bool>>,
    pub seed: u64,
    /// Other fields the emitted code may write (like the destination, in enabled pixels).
    pub extra: Vec<Loc>,
}

/// Fills all memory with per-pixel garbage, fast: QEE quadratics with random coefficients
/// streamed into 32-bit slices (the routines must not depend on what they find there).
pub fn fill_garbage(sim: &mut Simulator, m: &Machine, seed: u64) {
    let mut rng = Rng::new(seed);
    let mut p = Program::new();
    let mut scratch = BumpScratch::new(0, 0);
    let mut e = Emitter::new(&mut p, m, &mut scratch);
    for s in (0..m.memory_bits).step_by(32) {
        let width = (m.memory_bits - s).min(32) as u16;
        let coeffs = [(); 6].map(|_| (rng.next() >> 20) as i64 - (1 << 43));
        e.mov_from_qee(Loc::unsigned(s as u16, width), QeeLoad { coeffs, bits: 32 });
    }
    sim.run(&p).unwrap();
}

fn snapshot(sim: &Simulator, mem: u32) -> Vec<Vec<i64>> {
    (0..mem)
        .step_by(64)
        .map(|s| sim.read_field(s, (mem - s).min(64), false).unwrap())
        .collect()
}

fn bit_mask(lo: u32, hi: u32, chunk: u32) -> u64 {
    // bits of [lo, hi) that fall in chunk [64c, 64c + 64)
    let (c0, c1) = (chunk * 64, chunk * 64 + 64);
    let (a, b) = (lo.max(c0), hi.min(c1));
    if a >= b {
        0
    } else {
        let n = b - a;
        let m = if n == 64 { !0 } else { (1u64 << n) - 1 };
        m << (a - c0)
    }
}

impl Run<'_> {
    /// Emits with `emit` (which returns the clocks the routine reported), runs and checks.
    pub fn go(self, emit: impl FnOnce(&mut Emitter) -> u64) -> Outcome {
        let m = self.machine;
        let mem = m.memory_bits;
        let n = m.pixels();
        let mut sim = Simulator::new(m);
        fill_garbage(&mut sim, m, self.seed);
        for (loc, vals) in &self.inputs {
            if loc.width > 0 {
                sim.write_field(u32::from(loc.start), u32::from(loc.width), vals)
                    .unwrap();
            }
        }
        let enable = self.enable.clone().unwrap_or_else(|| vec![true; n]);
        sim.write_enable(&enable).unwrap();
        // Bits from `scratch_from` up may change; only those below are compared.
        let kept = u32::from(self.scratch_from);
        let before = snapshot(&sim, kept);

        let mut program = Program::new();
        let mut scratch = BumpScratch::new(self.scratch_from, mem);
        let clocks = {
            let mut e = Emitter::new(&mut program, m, &mut scratch);
            emit(&mut e)
        };
        assert_eq!(scratch.live_bits(), 0, "scratch not released");
        assert_eq!(clocks, m.program_clocks(&program), "reported clocks");
        program.validate(m).unwrap();
        let ran = sim.run(&program).unwrap();
        assert_eq!(ran, clocks);

        let after = snapshot(&sim, kept);
        let d = self.dst;
        for (c, (b, a)) in before.iter().zip(&after).enumerate() {
            let c = c as u32;
            let scratch_mask = bit_mask(kept, mem, c);
            let dst_mask = self
                .extra
                .iter()
                .chain(std::iter::once(&d))
                .fold(0, |m, l| m | bit_mask(u32::from(l.start), l.end(), c));
            for p in 0..n {
                let free = if enable[p] {
                    scratch_mask | dst_mask
                } else {
                    scratch_mask
                };
                let diff = (b[p] ^ a[p]) as u64 & !free;
                assert!(
                    diff == 0,
                    "pixel {p} (enabled {}): bits {diff:#x} of m{}.. changed outside the destination",
                    enable[p],
                    c * 64
                );
            }
        }
        assert_eq!(sim.read_enable(), enable, "enable register not restored");
        let vals = if d.width > 0 {
            sim.read_field(u32::from(d.start), u32::from(d.width), d.signed)
                .unwrap()
        } else {
            vec![0; n]
        };
        Outcome {
            dst: vals
                .iter()
                .zip(&enable)
                .map(|(&v, &e)| {
                    // a 64-bit unsigned field comes back as its bit pattern
                    let v = if d.signed {
                        i128::from(v)
                    } else {
                        i128::from(v as u64)
                    };
                    e.then_some(v)
                })
                .collect(),
            clocks,
        }
    }
}

/// Every pixel's result equals `expect(pixel)` (wrapped to the destination) where enabled;
/// `expect` returning `None` skips a pixel (an unspecified case).
pub fn check(out: &Outcome, dst: Loc, what: &str, expect: impl Fn(usize) -> Option<i128>) {
    let mut checked = 0;
    for (p, got) in out.dst.iter().enumerate() {
        if let (Some(got), Some(want)) = (got, expect(p)) {
            let want = wrap(want, dst);
            assert_eq!(*got, want, "{what}: pixel {p}");
            checked += 1;
        }
    }
    assert!(checked > 0, "{what}: nothing checked");
}

/// Every combination of the values of some fields, in batches of at most `per_run`.
pub fn exhaustive(locs: &[Loc], per_run: usize) -> Vec<Vec<Vec<i64>>> {
    let ranges: Vec<(i128, i128)> = locs.iter().map(Loc::range).collect();
    let total: usize = ranges
        .iter()
        .map(|(lo, hi)| (hi - lo + 1) as usize)
        .product();
    let mut batches = Vec::new();
    let mut i = 0;
    while i < total {
        let k = per_run.min(total - i);
        let mut cols: Vec<Vec<i64>> = vec![Vec::with_capacity(per_run); locs.len()];
        for idx in i..i + k {
            let mut r = idx;
            for (f, (lo, hi)) in ranges.iter().enumerate() {
                let span = (hi - lo + 1) as usize;
                cols[f].push((*lo + (r % span) as i128) as i64);
                r /= span;
            }
        }
        // Pad to the full region by repeating the first case.
        for col in &mut cols {
            let first = col[0];
            col.resize(per_run, first);
        }
        batches.push(cols);
        i += k;
    }
    batches
}

/// Runs the same program on the fast and the naive simulator from the same random memory
/// and requires identical memory and enable afterwards.
pub fn cross_check(machine: &Machine, program: &Program, seed: u64) {
    let mem = machine.memory_bits;
    let n = machine.pixels();
    let mut fast = Simulator::new(machine);
    let mut naive = NaiveSimulator::new(machine);
    let mut rng = Rng::new(seed);
    for s in (0..mem).step_by(64) {
        let vals: Vec<i64> = (0..n).map(|_| rng.next() as i64).collect();
        fast.write_field(s, (mem - s).min(64), &vals).unwrap();
        naive.write_field(s, (mem - s).min(64), &vals).unwrap();
    }
    let en: Vec<bool> = (0..n).map(|_| rng.flag(70)).collect();
    fast.write_enable(&en).unwrap();
    naive.write_enable(&en).unwrap();
    assert_eq!(fast.run(program).unwrap(), naive.run(program).unwrap());
    for s in (0..mem).step_by(64) {
        let w = (mem - s).min(64);
        assert_eq!(
            fast.read_field(s, w, false).unwrap(),
            naive.read_field(s, w, false).unwrap(),
            "memory m{s}.. differs"
        );
    }
    assert_eq!(fast.read_enable(), naive.read_enable());
}
