//! The micro-instruction set of the modeled Pixel-Planes 5 and its costs.
//!
//! Every pixel processor (PE) has memory bits `M[0..memory_bits)`, a carry bit `C` and an
//! enable bit `E`. One ALU micro-instruction per clock, broadcast to all PEs:
//!
//! * operand `A = M[a]`;
//! * operand `B` = a memory bit `M[b]`, the QEE's current bit for this pixel, or a constant
//!   bit sent with the instruction;
//! * result `r = f(A, B, C)` and new carry `g(A, B, C)`, where `f` and `g` are 3-input truth
//!   tables (as in the Connection Machine PE): bit `4·A + 2·B + C` of the table is the output;
//! * `r` goes to `M[d]`, to `E`, or nowhere; the new carry always goes to `C`.
//!
//! Writes to `M`, `E` and `C` happen only in enabled PEs unless the instruction is marked
//! unmasked. (ASSUMPTION: the model gates writes to `E` like the others, so a masked write of
//! `r` to `E` computes `E & r` — nested conditionals narrow the enable set for free — and an
//! unmasked one loads `E` outright, e.g. to re-enable every PE.)
//!
//! Controller operations: loading the QEE with the six coefficients of one expression
//! `Ax + By + C + Dx² + Exy + Fy²` (exact integers; the QEE then streams the value's
//! two's-complement bits least significant first, one bit per ALU instruction that reads
//! operand `B = QEE`, after its setup clocks), and backing-store block transfers between
//! `M[base..base+block_bits)` and store block `k` (not gated by `E`).
//!
//! ASSUMPTION: the QEE stream advances by one bit each time an instruction consumes it; an
//! expression delivers at most the `bits` it was loaded with (≤ the machine's word width).
//! A [`Program`] is validated statically against a [`Machine`] (every address, block and QEE
//! read is known before running), and its clocks are known without running it
//! ([`Machine::program_clocks`]).

use super::machine::Machine;

/// A memory bit address within one PE.
pub type Addr = u16;

/// Well-known truth tables. Bit `4·A + 2·B + C` of a table is its output.
pub mod tt {
    /// Constant 0.
    pub const ZERO: u8 = 0x00;
    /// Constant 1.
    pub const ONE: u8 = 0xff;
    /// Operand A.
    pub const A: u8 = 0xf0;
    /// Operand B.
    pub const B: u8 = 0xcc;
    /// The carry C (as `g`: carry unchanged).
    pub const C: u8 = 0xaa;
    /// Not A.
    pub const NOT_A: u8 = 0x0f;
    /// A and B.
    pub const AND: u8 = 0xc0;
    /// A or B.
    pub const OR: u8 = 0xfc;
    /// A xor B.
    pub const XOR: u8 = 0x3c;
    /// A and not B.
    pub const ANDN: u8 = 0x30;
    /// Sum bit of a full adder, A ⊕ B ⊕ C.
    pub const SUM: u8 = 0x96;
    /// Carry of a full adder, majority(A, B, C).
    pub const CARRY: u8 = 0xe8;
    /// Difference bit of A − B with C = "no borrow": A ⊕ ¬B ⊕ C.
    pub const DIFF: u8 = 0x69;
    /// Carry of A + ¬B + C, i.e. "no borrow" out of A − B.
    pub const NO_BORROW: u8 = 0xb2;
    /// Select: C ? A : B.
    pub const SEL: u8 = 0xe4;

    /// Evaluates a truth table on one bit each of A, B, C.
    pub fn eval(table: u8, a: bool, b: bool, c: bool) -> bool {
        (table >> ((a as u8) << 2 | (b as u8) << 1 | c as u8)) & 1 == 1
    }
}

/// Operand B of an ALU instruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SrcB {
    /// Memory bit `M[b]`.
    Mem(Addr),
    /// The QEE's next bit for this pixel.
    Qee,
    /// A constant bit sent with the instruction (how uniform values reach the PEs).
    Const(bool),
}

/// Where the result `r` of an ALU instruction goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dst {
    /// Memory bit `M[d]`.
    Mem(Addr),
    /// The enable register.
    Enable,
    /// Nowhere (the instruction only updates the carry).
    None,
}

/// One ALU micro-instruction (one clock).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Alu {
    /// Truth table of the result `r = f(A, B, C)`.
    pub f: u8,
    /// Truth table of the new carry `g(A, B, C)`; [`tt::C`] leaves the carry unchanged.
    pub g: u8,
    /// Address of operand A.
    pub a: Addr,
    /// Operand B.
    pub b: SrcB,
    /// Destination of `r`.
    pub d: Dst,
    /// Write in every PE, ignoring the enable register.
    pub unmasked: bool,
}

impl Alu {
    /// An instruction with the given tables and operands, masked.
    pub fn new(f: u8, g: u8, d: Dst, a: Addr, b: SrcB) -> Self {
        Alu {
            f,
            g,
            a,
            b,
            d,
            unmasked: false,
        }
    }

    /// The same instruction, unmasked.
    pub fn unmasked(self) -> Self {
        Alu {
            unmasked: true,
            ..self
        }
    }

    /// Whether the instruction reads operand A (its tables depend on A).
    pub fn reads_a(&self) -> bool {
        depends(self.f, 4) && self.d != Dst::None || depends(self.g, 4)
    }

    /// Whether the instruction reads operand B.
    pub fn reads_b(&self) -> bool {
        depends(self.f, 2) && self.d != Dst::None || depends(self.g, 2)
    }

    /// The memory bits the instruction reads (A, B) and writes (its destination).
    pub fn memory_accesses(&self) -> ([Option<Addr>; 2], Option<Addr>) {
        let a = self.reads_a().then_some(self.a);
        let b = match self.b {
            SrcB::Mem(b) if self.reads_b() => Some(b),
            _ => None,
        };
        let d = match self.d {
            Dst::Mem(d) => Some(d),
            _ => None,
        };
        ([a, b], d)
    }

    /// Whether the instruction reads or writes a memory bit in `range`.
    pub fn touches(&self, range: std::ops::Range<u32>) -> bool {
        let (reads, write) = self.memory_accesses();
        reads
            .into_iter()
            .chain([write])
            .flatten()
            .any(|a| range.contains(&u32::from(a)))
    }
}

/// Whether a truth table's output depends on the input whose index bit is `bit` (4 = A,
/// 2 = B, 1 = C).
fn depends(table: u8, bit: u8) -> bool {
    (0..8u8)
        .filter(|i| i & bit == 0)
        .any(|i| (table >> i) & 1 != (table >> (i | bit)) & 1)
}

/// The coefficients of one QEE expression `Ax + By + C + Dx² + Exy + Fy²` and how many of
/// its bits the QEE delivers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct QeeLoad {
    /// `[A, B, C, D, E, F]`.
    pub coeffs: [i64; 6],
    /// Bits delivered, least significant first (1..=machine's `qee_word_bits`): bit `k` of the
    /// two's-complement value for `k < bits`. Values outside the signed `bits`-bit range
    /// are delivered modulo 2^bits.
    pub bits: u8,
}

impl QeeLoad {
    /// A linear expression `Ax + By + C`.
    pub fn linear(a: i64, b: i64, c: i64, bits: u8) -> Self {
        QeeLoad {
            coeffs: [a, b, c, 0, 0, 0],
            bits,
        }
    }

    /// The value at integer pixel coordinates (x, y), modulo 2^128 (the QEE delivers at most
    /// 64 low bits, and those are exact whatever the coefficients).
    pub fn value(&self, x: i64, y: i64) -> i128 {
        let [a, b, c, d, e, f] = self.coeffs.map(i128::from);
        let (x, y) = (i128::from(x), i128::from(y));
        a.wrapping_mul(x)
            .wrapping_add(b.wrapping_mul(y))
            .wrapping_add(c)
            .wrapping_add(d.wrapping_mul(x).wrapping_mul(x))
            .wrapping_add(e.wrapping_mul(x).wrapping_mul(y))
            .wrapping_add(f.wrapping_mul(y).wrapping_mul(y))
    }
}

/// One operation of a program: an ALU instruction or a controller operation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Instr {
    /// One ALU micro-instruction.
    Alu(Alu),
    /// Load the QEE with expression `Program::qee[index]`.
    LoadQee(u32),
    /// Copy `M[base..base+block_bits)` to backing-store block `block`.
    StoreBlock { base: Addr, block: u16 },
    /// Copy backing-store block `block` to `M[base..base+block_bits)`.
    LoadBlock { base: Addr, block: u16 },
}

/// A named bit field of pixel memory (for listings, dumps and the G-buffer layout).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Field {
    pub name: String,
    /// First (least significant) bit.
    pub start: Addr,
    /// Width in bits (1..=64).
    pub width: u16,
    /// Two's complement (else unsigned).
    pub signed: bool,
}

/// A label or comment placed in a program's text form.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub enum NoteKind {
    /// `name:` on a line of its own before instruction `at`.
    Label(String),
    /// `; text` on a line of its own before instruction `at`.
    Comment(String),
    /// `; text` at the end of instruction `at`'s line.
    Trailing(String),
}

/// A label or comment attached to an instruction index (`at == len` means after the last).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Note {
    pub at: u32,
    pub kind: NoteKind,
}

/// A microcode program: a straight line of operations (control flow on uniforms is resolved
/// by the controller, on varyings by enable masking), plus the QEE expressions it loads and
/// the notes and fields that make its listing readable.
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct Program {
    pub instrs: Vec<Instr>,
    /// Expressions referenced by [`Instr::LoadQee`].
    pub qee: Vec<QeeLoad>,
    /// Labels and comments, in text order (non-decreasing `at`).
    pub notes: Vec<Note>,
    /// Named bit fields.
    pub fields: Vec<Field>,
}

/// Why a program cannot run on a machine.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("instruction {index}: {message}")]
pub struct ProgramError {
    /// Index into `Program::instrs` (or `instrs.len()` for problems not tied to one).
    pub index: usize,
    pub message: String,
}

impl Program {
    /// An empty program.
    pub fn new() -> Self {
        Program::default()
    }

    /// Appends an ALU instruction.
    pub fn alu(&mut self, alu: Alu) -> &mut Self {
        self.instrs.push(Instr::Alu(alu));
        self
    }

    /// Appends a QEE load of `load`.
    pub fn load_qee(&mut self, load: QeeLoad) -> &mut Self {
        self.instrs.push(Instr::LoadQee(self.qee.len() as u32));
        self.qee.push(load);
        self
    }

    /// Appends a label before the next instruction.
    pub fn label(&mut self, name: impl Into<String>) -> &mut Self {
        self.note(NoteKind::Label(name.into()))
    }

    /// Appends a comment line before the next instruction.
    pub fn comment(&mut self, text: impl Into<String>) -> &mut Self {
        self.note(NoteKind::Comment(text.into()))
    }

    /// Attaches a trailing comment to the last instruction.
    pub fn trailing(&mut self, text: impl Into<String>) -> &mut Self {
        let at = self.instrs.len().saturating_sub(1) as u32;
        self.notes.push(Note {
            at,
            kind: NoteKind::Trailing(text.into()),
        });
        self
    }

    fn note(&mut self, kind: NoteKind) -> &mut Self {
        self.notes.push(Note {
            at: self.instrs.len() as u32,
            kind,
        });
        self
    }

    /// Looks up a field by name.
    pub fn field(&self, name: &str) -> Option<&Field> {
        self.fields.iter().find(|f| f.name == name)
    }

    /// ALU instructions in the program.
    pub fn alu_count(&self) -> usize {
        self.instrs
            .iter()
            .filter(|i| matches!(i, Instr::Alu(_)))
            .count()
    }

    /// Checks the program against a machine: every address inside memory, every block move
    /// inside memory and the store, every QEE expression within the word width and never read
    /// past its bits or before a load, fields inside memory.
    pub fn validate(&self, m: &Machine) -> Result<(), ProgramError> {
        let mem = m.memory_bits as usize;
        let mut qee_left: Option<u32> = None;
        let err = |index: usize, message: String| Err(ProgramError { index, message });
        for (index, instr) in self.instrs.iter().enumerate() {
            match *instr {
                Instr::Alu(alu) => {
                    let check = |what: &str, addr: Addr| {
                        if (addr as usize) < mem {
                            Ok(())
                        } else {
                            err(
                                index,
                                format!(
                                    "{what} address m{addr} is outside memory (0..{})",
                                    m.memory_bits
                                ),
                            )
                        }
                    };
                    check("operand A", alu.a)?;
                    match alu.b {
                        SrcB::Mem(b) => check("operand B", b)?,
                        SrcB::Qee => match qee_left {
                            None => {
                                return err(index, "reads the QEE before any QEE load".into());
                            }
                            Some(0) => {
                                return err(
                                    index,
                                    "reads the QEE past the bits of its expression".into(),
                                );
                            }
                            Some(n) => qee_left = Some(n - 1),
                        },
                        SrcB::Const(_) => {}
                    }
                    if let Dst::Mem(d) = alu.d {
                        check("destination", d)?;
                    }
                }
                Instr::LoadQee(q) => {
                    let Some(load) = self.qee.get(q as usize) else {
                        return err(
                            index,
                            format!(
                                "QEE expression {q} does not exist ({} defined)",
                                self.qee.len()
                            ),
                        );
                    };
                    if load.bits == 0 || u32::from(load.bits) > m.qee_word_bits {
                        return err(
                            index,
                            format!(
                                "QEE expression of {} bits; the QEE delivers 1..={} bits",
                                load.bits, m.qee_word_bits
                            ),
                        );
                    }
                    let cb = m.qee_coeff_bits.min(64);
                    let (lo, hi) = (
                        i128::from(i64::MIN) >> (64 - cb),
                        i128::from(i64::MAX) >> (64 - cb),
                    );
                    if let Some(c) = load
                        .coeffs
                        .iter()
                        .find(|&&c| !(lo..=hi).contains(&i128::from(c)))
                    {
                        return err(
                            index,
                            format!(
                                "QEE coefficient {c} does not fit the machine's {cb}-bit \
                                 coefficients ({lo}..={hi})"
                            ),
                        );
                    }
                    qee_left = Some(u32::from(load.bits));
                }
                Instr::StoreBlock { base, block } | Instr::LoadBlock { base, block } => {
                    if base as usize + m.block_bits as usize > mem {
                        return err(
                            index,
                            format!(
                                "block m{base}..m{} is outside memory (0..{})",
                                base as usize + m.block_bits as usize,
                                m.memory_bits
                            ),
                        );
                    }
                    if u32::from(block) >= m.store_blocks() {
                        return err(
                            index,
                            format!(
                                "store block {block} is outside the backing store (0..{})",
                                m.store_blocks()
                            ),
                        );
                    }
                }
            }
        }
        let end = self.instrs.len();
        for f in &self.fields {
            if f.width == 0 || f.width > 64 || f.start as usize + f.width as usize > mem {
                return err(
                    end,
                    format!(
                        "field `{}` (m{}, {}) is not a 1..=64-bit range inside memory (0..{})",
                        f.name,
                        f.start,
                        crate::diag::plural(f.width, "bit"),
                        m.memory_bits
                    ),
                );
            }
        }
        if let Some(n) = self.notes.iter().find(|n| n.at as usize > end) {
            return err(end, format!("a note is placed at {} past the end", n.at));
        }
        Ok(())
    }
}

/// Clock accounting for a straight-line program, shared by the compiler (counting without
/// running) and the simulator (counting while running), so the two always agree.
///
/// With overlapped transfers the model interlocks: an ALU instruction that reads or writes a
/// bit of the block a transfer still moves waits until the transfer is done. So a program
/// means the same whether its transfers overlap or not (the simulator moves a block at once),
/// and the count is honest however the transfers are placed; placing them so nothing waits is
/// the compiler's work (`back/pxpl/transfers.rs`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Timing {
    /// Clocks so far.
    pub clock: u64,
    /// With overlapped transfers: the clock at which the transfer channel is free again.
    pub channel_free_at: u64,
    /// With overlapped transfers: the memory bits the last transfer moves.
    pub moving: std::ops::Range<u32>,
}

impl Timing {
    /// Accounts one operation.
    pub fn step(&mut self, m: &Machine, instr: &Instr) {
        match instr {
            Instr::Alu(alu) => {
                if self.clock < self.channel_free_at && alu.touches(self.moving.clone()) {
                    self.clock = self.channel_free_at;
                }
                self.clock += 1;
            }
            Instr::LoadQee(_) => self.clock += u64::from(m.qee_setup_clocks),
            Instr::StoreBlock { base, .. } | Instr::LoadBlock { base, .. } => {
                let busy = u64::from(m.block_transfer_clocks);
                if m.overlap_transfers {
                    // Issue (one clock) once the channel is free; it then runs alone.
                    self.clock = self.clock.max(self.channel_free_at) + 1;
                    self.channel_free_at = self.clock + busy;
                    self.moving = u32::from(*base)..u32::from(*base) + m.block_bits;
                } else {
                    self.clock += busy;
                }
            }
        }
    }

    /// Clocks of the whole program, waiting for an outstanding transfer.
    pub fn finish(&self) -> u64 {
        self.clock.max(self.channel_free_at)
    }
}

impl Machine {
    /// Clocks one operation costs on its own (overlap ignored): 1 per ALU instruction,
    /// `qee_setup_clocks` per QEE load, `block_transfer_clocks` per backing-store block.
    pub fn instr_clocks(&self, instr: &Instr) -> u64 {
        match instr {
            Instr::Alu(_) => 1,
            Instr::LoadQee(_) => u64::from(self.qee_setup_clocks),
            Instr::StoreBlock { .. } | Instr::LoadBlock { .. } => {
                u64::from(self.block_transfer_clocks)
            }
        }
    }

    /// Clocks each instruction of `program` takes where it stands: its own, and what it waits
    /// for (an overlapped transfer's channel or block); the end's wait for the channel counts
    /// in the last. They sum to [`Machine::program_clocks`].
    pub fn clocks_in_place(&self, program: &Program) -> Vec<u64> {
        let mut t = Timing::default();
        let mut out: Vec<u64> = program
            .instrs
            .iter()
            .map(|i| {
                let before = t.clock;
                t.step(self, i);
                t.clock - before
            })
            .collect();
        if let Some(last) = out.last_mut() {
            *last += t.finish() - t.clock;
        }
        out
    }

    /// Clocks a whole program takes on this machine (the simulator's count, without running).
    pub fn program_clocks(&self, program: &Program) -> u64 {
        let mut t = Timing::default();
        for i in &program.instrs {
            t.step(self, i);
        }
        t.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truth_tables() {
        for i in 0..8u8 {
            let (a, b, c) = (i & 4 != 0, i & 2 != 0, i & 1 != 0);
            assert_eq!(tt::eval(tt::SUM, a, b, c), a ^ b ^ c);
            assert_eq!(tt::eval(tt::CARRY, a, b, c), (a & b) | (c & (a ^ b)));
            assert_eq!(tt::eval(tt::DIFF, a, b, c), a ^ !b ^ c);
            assert_eq!(tt::eval(tt::NO_BORROW, a, b, c), (a & !b) | (c & (a ^ !b)));
            assert_eq!(tt::eval(tt::SEL, a, b, c), if c { a } else { b });
            assert_eq!(tt::eval(tt::A, a, b, c), a);
            assert_eq!(tt::eval(tt::B, a, b, c), b);
            assert_eq!(tt::eval(tt::C, a, b, c), c);
            assert_eq!(tt::eval(tt::AND, a, b, c), a & b);
            assert_eq!(tt::eval(tt::OR, a, b, c), a | b);
            assert_eq!(tt::eval(tt::XOR, a, b, c), a ^ b);
            assert_eq!(tt::eval(tt::ANDN, a, b, c), a & !b);
            assert_eq!(tt::eval(tt::NOT_A, a, b, c), !a);
        }
    }

    #[test]
    fn validation_catches_bad_addresses() {
        let m = Machine::default();
        let mut p = Program::new();
        p.alu(Alu::new(tt::A, tt::C, Dst::Mem(208), 0, SrcB::Const(false)));
        assert!(p.validate(&m).is_err());
        let mut p = Program::new();
        p.alu(Alu::new(tt::B, tt::C, Dst::Mem(0), 0, SrcB::Qee));
        assert!(p.validate(&m).unwrap_err().message.contains("before"));
        let mut p = Program::new();
        p.load_qee(QeeLoad::linear(1, 0, 0, 1));
        p.alu(Alu::new(tt::B, tt::C, Dst::Mem(0), 0, SrcB::Qee));
        p.validate(&m).unwrap();
        p.alu(Alu::new(tt::B, tt::C, Dst::Mem(0), 0, SrcB::Qee));
        assert!(p.validate(&m).unwrap_err().message.contains("past"));
        let mut p = Program::new();
        p.instrs.push(Instr::StoreBlock {
            base: 180,
            block: 0,
        });
        assert!(p.validate(&m).is_err());
        let mut p = Program::new();
        p.instrs.push(Instr::LoadBlock {
            base: 0,
            block: 128,
        });
        assert!(p.validate(&m).is_err());
        let mut p = Program::new();
        p.instrs.push(Instr::LoadQee(0));
        assert!(p.validate(&m).is_err());
        // Coefficients: 32 bits two's complement by default.
        let mut p = Program::new();
        p.load_qee(QeeLoad::linear(
            i64::from(i32::MIN),
            i64::from(i32::MAX),
            0,
            8,
        ));
        p.validate(&m).unwrap();
        let mut p = Program::new();
        p.load_qee(QeeLoad::linear(1 << 31, 0, 0, 8));
        assert!(p.validate(&m).unwrap_err().message.contains("32-bit"));
    }

    #[test]
    fn clocks() {
        let mut m = Machine::default();
        let mut p = Program::new();
        p.load_qee(QeeLoad::linear(1, 0, 0, 24));
        for _ in 0..24 {
            p.alu(Alu::new(tt::B, tt::C, Dst::Mem(0), 0, SrcB::Qee));
        }
        assert_eq!(m.program_clocks(&p), 30);
        p.instrs.push(Instr::StoreBlock { base: 0, block: 0 });
        p.instrs.push(Instr::StoreBlock { base: 0, block: 1 });
        assert_eq!(m.program_clocks(&p), 30 + 128);
        m.overlap_transfers = true;
        assert_eq!(m.program_clocks(&p), 30 + 1 + 64 + 1 + 64);
    }

    /// Overlapped: ALU work beside a transfer is free, an instruction on the moving block
    /// waits for it (reading the A operand counts; a table that ignores A does not).
    #[test]
    fn overlapped_transfers_interlock_on_their_block() {
        let m = Machine {
            overlap_transfers: true,
            ..Machine::default()
        };
        let copy = |from: Addr, to: Addr| {
            Instr::Alu(Alu::new(tt::A, tt::C, Dst::Mem(to), from, SrcB::Const(false)).unmasked())
        };
        let mut p = Program::new();
        p.instrs.push(Instr::LoadBlock {
            base: 100,
            block: 0,
        });
        for i in 0..10 {
            p.instrs.push(copy(i, 50 + i));
        }
        assert_eq!(
            m.program_clocks(&p),
            1 + 64,
            "the end waits for the channel"
        );
        p.instrs.push(copy(131, 0));
        assert_eq!(m.program_clocks(&p), 1 + 64 + 1, "reads the block: waits");
        let mut q = Program::new();
        q.instrs.push(Instr::StoreBlock {
            base: 100,
            block: 0,
        });
        q.instrs.push(copy(99, 132));
        assert_eq!(m.program_clocks(&q), 1 + 1 + 63, "just outside the block");
        q.instrs.push(Instr::Alu(Alu::new(
            tt::B,
            tt::C,
            Dst::None,
            100,
            SrcB::Const(true),
        )));
        assert_eq!(m.program_clocks(&q), 1 + 1 + 63, "does not read A");
        q.instrs.push(copy(0, 100));
        assert_eq!(m.program_clocks(&q), 1 + 64 + 1, "writes the block: waits");
        let serial = Machine::default();
        assert_eq!(serial.program_clocks(&q), 64 + 3);
        assert_eq!(m.clocks_in_place(&q), [1, 1, 1, 63]);
        assert_eq!(serial.clocks_in_place(&q), [64, 1, 1, 1]);
    }
}
