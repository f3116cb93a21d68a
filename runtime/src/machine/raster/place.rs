//! Placing a bit-serial routine of the pxpl backend (`back::pxpl::serial` on virtual fields)
//! into real bits of pixel memory, for the per-pixel parts of the geometry pass (a sphere's
//! depth and normal): the backend's allocator maps the routine onto as many bits as the
//! pool holds, then one bijection takes those bits to the pool's real bits so that chosen
//! fields land where the frame needs them — outputs on their G-buffer bits, inputs where an
//! earlier routine left them — and every bit the routine writes *unmasked* (the entry-mask
//! bit of masked product rows) on a bit no other primitive's G-buffer uses: the rest of the
//! routine writes under the enable, so pixels it does not cover keep everything.
//!
//! An input whose allocated bit an output reuses cannot stay where it is: it is copied (under
//! the enable) to the output's real bit before the routine runs ([`Placed::copies`]).

use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Addr, Dst, Instr, Program, SrcB};
use ppsl_compiler::back::pxpl::alloc::allocate;
use ppsl_compiler::back::pxpl::vprog::VProgram;

/// A routine in real bits.
#[derive(Debug, Clone)]
pub struct Placed {
    pub program: Program,
    /// Per virtual field, its real bits (empty for a field never used).
    pub fields: Vec<Vec<Addr>>,
    /// `(from, to)`: single-bit copies to run, under the enable, before the program.
    pub copies: Vec<(Addr, Addr)>,
    /// The most bits live at once.
    pub peak_bits: u32,
}

/// Where a routine's fields must go: `(field, real bits)` of outputs and inputs.
pub struct Pins<'a> {
    pub outputs: &'a [(usize, Vec<Addr>)],
    pub inputs: &'a [(usize, Vec<Addr>)],
}

/// Places `v` into the real bits `pool` (distinct, below the frame's reserve); `safe` says
/// which real bits an unmasked write may change. `Err` says why not (too few bits, or an
/// unmasked write that could only land on an unsafe bit).
pub fn place(
    v: &VProgram,
    machine: &Machine,
    pool: &[Addr],
    pins: &Pins<'_>,
    safe: &dyn Fn(Addr) -> bool,
) -> Result<Placed, String> {
    let mem = pool.len();
    let space = Machine {
        memory_bits: mem as u32,
        ..machine.clone()
    };
    let alloc = allocate(v, &space).map_err(|e| {
        let live: Vec<String> = e
            .live
            .iter()
            .take(4)
            .map(|(name, bits)| format!("{name} {bits}"))
            .collect();
        format!(
            "its per-pixel routine needs {} bits at once ({}, …) and {} are free",
            e.peak_bits,
            live.join(", "),
            mem
        )
    })?;
    let mut pi: Vec<Option<Addr>> = vec![None; mem];
    let mut used = vec![false; usize::from(Addr::MAX) + 1];
    let mut copies = Vec::new();
    let bits_of = |f: usize| alloc.placement.get(f).cloned().unwrap_or_default();
    for (f, real) in pins.outputs {
        for (&p, &r) in bits_of(*f).iter().zip(real) {
            match pi[p as usize] {
                None => {
                    pi[p as usize] = Some(r);
                    used[r as usize] = true;
                }
                Some(q) if q == r => {}
                Some(_) => return Err("two outputs share a bit".into()),
            }
        }
    }
    for (f, real) in pins.inputs {
        for (&p, &r) in bits_of(*f).iter().zip(real) {
            match pi[p as usize] {
                None => {
                    pi[p as usize] = Some(r);
                    used[r as usize] = true;
                }
                Some(q) if q == r => {}
                Some(q) => copies.push((r, q)),
            }
        }
    }
    // Bits written unmasked: on safe real bits only.
    let mut next_safe = pool.iter().copied().filter(|&r| safe(r));
    for instr in &alloc.program.instrs {
        let Instr::Alu(alu) = instr else { continue };
        let Dst::Mem(p) = alu.d else { continue };
        if !alu.unmasked {
            continue;
        }
        match pi[p as usize] {
            Some(r) if safe(r) => {}
            Some(_) => return Err("an unmasked write lands on a G-buffer bit".into()),
            None => {
                let r = next_safe
                    .by_ref()
                    .find(|&r| !used[r as usize])
                    .ok_or("no free bit outside the G-buffers for an unmasked write")?;
                pi[p as usize] = Some(r);
                used[r as usize] = true;
            }
        }
    }
    let mut free = pool.iter().copied().filter(|&r| !used[r as usize]);
    for slot in &mut pi {
        if slot.is_none() {
            *slot = free.next();
        }
    }
    let map = |a: Addr| -> Result<Addr, String> {
        pi.get(a as usize)
            .copied()
            .flatten()
            .ok_or_else(|| format!("bit {a} has no real bit"))
    };
    let mut program = alloc.program.clone();
    for instr in &mut program.instrs {
        match instr {
            Instr::Alu(alu) => {
                if alu.reads_a() {
                    alu.a = map(alu.a)?;
                } else {
                    alu.a = 0;
                }
                if let SrcB::Mem(b) = alu.b {
                    alu.b = SrcB::Mem(map(b)?);
                }
                if let Dst::Mem(d) = alu.d {
                    alu.d = Dst::Mem(map(d)?);
                }
            }
            Instr::LoadQee(_) => {}
            Instr::StoreBlock { .. } | Instr::LoadBlock { .. } => {
                return Err("the routine spills to the backing store".into());
            }
        }
    }
    program.fields.clear();
    let fields = alloc
        .placement
        .iter()
        .map(|bits| bits.iter().map(|&p| map(p)).collect::<Result<Vec<_>, _>>())
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Placed {
        program,
        fields,
        copies,
        peak_bits: alloc.peak_bits,
    })
}

/// Appends `other` to `p` (its QEE expressions and notes moved along).
pub fn append(p: &mut Program, other: &Program) {
    let (at, qee) = (p.instrs.len() as u32, p.qee.len() as u32);
    p.instrs.extend(other.instrs.iter().map(|i| match i {
        Instr::LoadQee(k) => Instr::LoadQee(k + qee),
        other => *other,
    }));
    p.qee.extend(other.qee.iter().cloned());
    p.notes.extend(other.notes.iter().map(|n| {
        let mut n = n.clone();
        n.at += at;
        n
    }));
}

/// The memory bits a program reads or writes (a B operand counted wherever it is named).
pub(crate) fn touched(p: &Program) -> impl Iterator<Item = Addr> + '_ {
    p.instrs.iter().flat_map(|i| {
        let mut bits = [None; 3];
        if let Instr::Alu(a) = i {
            if a.reads_a() {
                bits[0] = Some(a.a);
            }
            if let SrcB::Mem(b) = a.b {
                bits[1] = Some(b);
            }
            if let Dst::Mem(d) = a.d {
                bits[2] = Some(d);
            }
        }
        bits.into_iter().flatten()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::machine::Simulator;
    use ppsl_compiler::back::pxpl::serial::{Serial, Src, Term};
    use ppsl_compiler::back::pxpl::vprog::Role;

    /// A routine `out = x·x + 3` (a product: masked rows, an unmasked entry-mask bit) with
    /// its input pinned high and its output pinned low, in a pool smaller than memory: the
    /// fields land on their pins, unmasked writes only on safe bits, and run on the
    /// simulator it computes the value in enabled pixels and leaves the others' bits alone.
    #[test]
    fn a_routine_lands_on_its_pins_and_writes_only_under_the_enable() {
        let machine = Machine {
            array_width: 8,
            array_height: 8,
            ..Machine::default()
        };
        let mut s = Serial::new();
        let x = s.field("x", 6, false, Role::Input);
        let xs = Src::field(x, 6, false);
        let sum = s.accumulate(
            "x²+3",
            &[Term::prod(xs, xs, 0), Term::lin(Src::Const(3), 0)],
            0,
            13,
            false,
            false,
        );
        let out = s.field("out", 13, false, Role::Output);
        let out_index = s.v.fields.len() - 1;
        s.copy(out, 13, sum);
        s.finish();
        let pool: Vec<Addr> = (0..60).chain(100..106).collect();
        let input_bits: Vec<Addr> = (100..106).collect();
        let output_bits: Vec<Addr> = (20..33).collect();
        let pins = Pins {
            outputs: &[(out_index, output_bits.clone())],
            inputs: &[(0, input_bits.clone())],
        };
        let safe = |b: Addr| b >= 40;
        let placed = place(&s.v, &machine, &pool, &pins, &safe).unwrap();
        assert_eq!(placed.fields[out_index], output_bits);
        for instr in &placed.program.instrs {
            if let Instr::Alu(a) = instr
                && let Dst::Mem(d) = a.d
            {
                assert!(pool.contains(&d), "m{d} is outside the pool");
                assert!(!a.unmasked || safe(d), "unmasked write to m{d}");
            }
        }
        let mut sim = Simulator::new(&machine);
        let n = machine.pixels();
        let xs: Vec<i64> = (0..n as i64).map(|i| i % 64).collect();
        sim.write_field(100, 6, &xs).unwrap();
        // A pattern under the output's bits, and the enable on even pixels only.
        sim.write_field(20, 13, &vec![0x1555; n]).unwrap();
        sim.write_field(
            150,
            1,
            &(0..n as i64).map(|i| 1 - i % 2).collect::<Vec<_>>(),
        )
        .unwrap();
        let mut p = Program::new();
        p.alu(ppsl_compiler::arch::isa::Alu::new(
            ppsl_compiler::arch::isa::tt::A,
            ppsl_compiler::arch::isa::tt::C,
            Dst::Enable,
            150,
            SrcB::Const(false),
        ));
        for &(from, to) in &placed.copies {
            p.alu(ppsl_compiler::arch::isa::Alu::new(
                ppsl_compiler::arch::isa::tt::A,
                ppsl_compiler::arch::isa::tt::C,
                Dst::Mem(to),
                from,
                SrcB::Const(false),
            ));
        }
        append(&mut p, &placed.program);
        sim.run(&p).unwrap();
        let got = sim.read_field(20, 13, false).unwrap();
        for (i, (&g, &x)) in got.iter().zip(&xs).enumerate() {
            let want = if i % 2 == 0 { x * x + 3 } else { 0x1555 };
            assert_eq!(g, want, "pixel {i}");
        }
    }
}
