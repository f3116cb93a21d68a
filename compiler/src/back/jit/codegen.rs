//! Lowering a surface to one Cranelift function that shades a whole run of pixels:
//!
//! ```text
//! fn(inputs: *const *const f32, outputs: *const *mut f32, uniforms: *const u32, n: i64,
//!    textures: *const c_void)
//! ```
//!
//! The entry block loads the plane pointers, computes every uniform and constant value once,
//! in scalar f32 (and i64 for `int`s), and stores the splatted vectors that the loop reads in
//! a stack slot; then a loop shades `4 · groups` pixels per iteration with `f32x4` lanes (the
//! body unrolled into two to four independent groups, [`groups_for`]), and a scalar loop
//! shades the rest. Each pixel index is below `n`, which the safe caller checked against every
//! plane's length. Varying conditions are lane masks and a `Select` on them is a `bitselect`;
//! uniform conditions stay scalar. A `pow` with a uniform exponent is a loop over the
//! exponent's bits inside the pixel loop, shared by all groups.
//!
//! Every built-in computes its f64 meaning ([`crate::ir::builtins::eval`]) with the same
//! formula in f32 (no fused multiply-adds, no reassociation), except `sin` and `cos`, which are
//! polynomials (see [`Gen::sin_cos`]) and `sample`, which calls back into Rust.

use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::types::{F32, F32X4, I8, I32, I32X4, I64};
use cranelift_codegen::ir::{
    BlockArg, FuncRef, InstBuilder, MemFlagsData, StackSlot, StackSlotData, StackSlotKind,
    Type as CType, Value as CValue,
};
use cranelift_frontend::{FunctionBuilder, Variable};

use super::layout::{InputPlane, JitLayout};
use crate::ir::{
    BinaryOp, Builtin, ConstValue, Expr, Handle, ParamKind, Surface, Type, UnaryOp, Uniformity,
    Value,
};

/// Pixels per SIMD value.
const LANES: i64 = 4;

/// SIMD values per varying component in one vector iteration, by the size of the loop body:
/// the loop is unrolled so that independent chains hide the latency of divides, square roots
/// and `pow`'s squarings (the values of one IR value are emitted together for every group).
/// Small bodies unroll by four, large ones by two, to bound code size and compile time.
fn groups_for(varying_values: usize) -> usize {
    match varying_values {
        0..=32 => 4,
        33..=64 => 3,
        _ => 2,
    }
}

/// How vector code reads a uniform value.
#[derive(Debug, Clone)]
enum Splat {
    /// Float components: byte offsets of their splatted vectors in the uniform-vector slot.
    F(Vec<i32>),
    /// A bool: the byte offset of its lane mask.
    B(i32),
    /// An int or a texture index: the scalar itself.
    Scalar(Jv),
}

/// Scalar code (the uniform prelude and the tail loop) or four pixels per instruction.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Width {
    One,
    Four,
}

impl Width {
    fn float(self) -> CType {
        match self {
            Width::One => F32,
            Width::Four => F32X4,
        }
    }

    fn int(self) -> CType {
        match self {
            Width::One => I32,
            Width::Four => I32X4,
        }
    }
}

/// A lowered IR value.
#[derive(Debug, Clone)]
enum Jv {
    /// Float components (`F32`, or `F32X4` in vector code).
    F(Vec<CValue>),
    /// An `int`: a scalar `I64` (ints are never varying).
    I(CValue),
    /// A `bool`: an `I8` 0/1 in scalar code, an `I32X4` all-ones/zeros lane mask in vector
    /// code.
    B(CValue),
    /// A texture table index, `I32`.
    Tex(CValue),
}

impl Jv {
    fn floats(&self) -> &[CValue] {
        match self {
            Jv::F(v) => v,
            _ => unreachable!("validated IR: a float operand"),
        }
    }

    fn scalar(&self) -> CValue {
        match self {
            Jv::I(v) | Jv::B(v) | Jv::Tex(v) => *v,
            Jv::F(v) => v[0],
        }
    }
}

/// Pointers the generated function receives.
pub(super) struct Entry {
    pub inputs: CValue,
    pub outputs: CValue,
    pub uniforms: CValue,
    pub count: CValue,
    pub textures: CValue,
}

struct Gen<'a, 'f> {
    fb: &'a mut FunctionBuilder<'f>,
    surface: &'a Surface,
    layout: &'a JitLayout,
    ptr: CType,
    /// Which values the output depends on.
    live: Vec<bool>,
    /// Per value: the index of its last live user (`usize::MAX` for the output).
    last_use: Vec<usize>,
    /// Scalar lowering of uniform and constant values (computed in the entry block).
    uni: Vec<Option<Jv>>,
    /// Where vector code finds the uniform values it reads: float and bool values splatted
    /// into the uniform-vector stack slot (see [`Gen::prelude`]), ints and textures as
    /// their scalars.
    splat: Vec<Option<Splat>>,
    /// The splatted uniform vectors, 16 bytes each.
    vector_slot: Option<StackSlot>,
    planes: Vec<CValue>,
    outputs: Vec<CValue>,
    uniforms: CValue,
    textures: CValue,
    /// The byte offset of the current pixel (or first of a vector iteration's pixels) in
    /// every plane.
    offset: Option<CValue>,
    /// In vector code, which group of [`LANES`] pixels of the iteration is being emitted.
    group: usize,
    /// Groups per vector iteration ([`groups_for`]).
    groups: usize,
    sample: Option<FuncRef>,
    sample_slot: Option<StackSlot>,
}

/// Emits the body of the function into `fb`, whose entry block has the five parameters.
pub(super) fn build(
    fb: &mut FunctionBuilder,
    surface: &Surface,
    layout: &JitLayout,
    ptr: CType,
    entry: Entry,
    sample: Option<FuncRef>,
) {
    let n = surface.values.len();
    let live = crate::ir::dce::live_values(surface);
    let mut last_use = vec![0usize; n];
    for (h, v) in surface.values.iter() {
        if live[h.index()] {
            for op in v.expr.operands() {
                last_use[op.index()] = last_use[op.index()].max(h.index());
            }
        }
    }
    last_use[surface.output.index()] = usize::MAX;
    let varying_values = surface
        .values
        .iter()
        .filter(|(h, v)| live[h.index()] && v.uniformity == Uniformity::Varying)
        .count();
    let word = ptr.bytes() as i32;
    let flags = MemFlagsData::trusted();
    let planes = (0..layout.inputs.len())
        .map(|k| fb.ins().load(ptr, flags, entry.inputs, k as i32 * word))
        .collect();
    let outputs = (0..layout.outputs)
        .map(|k| fb.ins().load(ptr, flags, entry.outputs, k as i32 * word))
        .collect();
    let mut g = Gen {
        fb,
        surface,
        layout,
        ptr,
        live,
        last_use,
        uni: vec![None; n],
        splat: vec![None; n],
        vector_slot: None,
        planes,
        outputs,
        uniforms: entry.uniforms,
        textures: entry.textures,
        offset: None,
        group: 0,
        groups: groups_for(varying_values),
        sample,
        sample_slot: None,
    };
    g.prelude();
    g.loops(entry.count);
}

impl Gen<'_, '_> {
    fn is_varying(&self, h: Handle<Value>) -> bool {
        self.surface.values[h].uniformity == Uniformity::Varying
    }

    /// Computes the uniform values, then the vector forms of those vector code reads.
    ///
    /// The vector forms are stored in a stack slot and loaded where vector code uses them
    /// (x86 folds such a load into the instruction that uses it). Splats kept as SSA values
    /// would be sunk into the loop by Cranelift's optimizer, one broadcast per use per
    /// iteration, and would compete for the sixteen vector registers.
    fn prelude(&mut self) {
        // Before the uniform values: a `sample` of uniform coordinates is one of them.
        if self.sample.is_some() {
            self.sample_slot = Some(self.fb.create_sized_stack_slot(StackSlotData::new(
                StackSlotKind::ExplicitSlot,
                (3 * LANES * 4) as u32,
                4,
            )));
        }
        for (h, v) in self.surface.values.iter() {
            if self.live[h.index()] && v.uniformity != Uniformity::Varying {
                let jv = self.emit(h, Width::One, &[]);
                self.uni[h.index()] = Some(jv);
            }
        }
        let output = self.surface.output;
        let mut wanted = Vec::new();
        for (h, v) in self.surface.values.iter() {
            let mut operands = if self.live[h.index()] && v.uniformity == Uniformity::Varying {
                v.expr.operands()
            } else {
                Vec::new()
            };
            if h == output {
                // A uniform output is stored by vector code too.
                operands.push(h);
            }
            for op in operands {
                // Float literals are constant-pool vectors where they are used (see `get`).
                let literal = matches!(self.surface.values[op].expr, Expr::Literal(c) if c.ty().is_float_like());
                if !self.is_varying(op) && !literal && !wanted.contains(&op) {
                    wanted.push(op);
                }
            }
        }
        let mut bytes = 0i32;
        let mut stores: Vec<(i32, CValue)> = Vec::new();
        for op in wanted {
            let scalar = self.uni[op.index()].clone().expect("computed above");
            let splat = match scalar {
                Jv::F(components) => Splat::F(
                    components
                        .into_iter()
                        .map(|x| {
                            let wide = self.fb.ins().splat(F32X4, x);
                            stores.push((bytes, wide));
                            bytes += 16;
                            bytes - 16
                        })
                        .collect(),
                ),
                Jv::B(c) => {
                    let ones = self.fb.ins().iconst(I32, -1);
                    let zero = self.fb.ins().iconst(I32, 0);
                    let m = self.fb.ins().select(c, ones, zero);
                    stores.push((bytes, self.fb.ins().splat(I32X4, m)));
                    bytes += 16;
                    Splat::B(bytes - 16)
                }
                other => Splat::Scalar(other),
            };
            self.splat[op.index()] = Some(splat);
        }
        if bytes > 0 {
            let slot = self.fb.create_sized_stack_slot(StackSlotData::new(
                StackSlotKind::ExplicitSlot,
                bytes as u32,
                4,
            ));
            for (offset, v) in stores {
                self.fb.ins().stack_store(self.ptr, v, slot, offset);
            }
            self.vector_slot = Some(slot);
        }
    }

    /// The vector loop, then the scalar tail loop.
    fn loops(&mut self, count: CValue) {
        let index = self.fb.declare_var(I64);
        let zero = self.fb.ins().iconst(I64, 0);
        self.fb.def_var(index, zero);
        let exit = self.fb.create_block();
        self.run_loop(Width::Four, index, count, exit);
        self.fb.switch_to_block(exit);
        self.fb.seal_block(exit);
        self.fb.ins().return_(&[]);
    }

    /// `while index + step <= count { shade(index); index += step }` for both widths.
    fn run_loop(
        &mut self,
        width: Width,
        index: Variable,
        count: CValue,
        exit: cranelift_codegen::ir::Block,
    ) {
        let step = match width {
            Width::One => 1,
            Width::Four => LANES * self.groups as i64,
        };
        let header = self.fb.create_block();
        let body = self.fb.create_block();
        let after = self.fb.create_block();
        self.fb.ins().jump(header, &[]);
        self.fb.switch_to_block(header);
        let i = self.fb.use_var(index);
        let end = self.fb.ins().iadd_imm_s(i, step);
        let fits = self.fb.ins().icmp(IntCC::SignedLessThanOrEqual, end, count);
        self.fb.ins().brif(fits, body, &[], after, &[]);
        self.fb.switch_to_block(body);
        self.fb.seal_block(body);
        let i = self.fb.use_var(index);
        self.offset = Some(self.fb.ins().ishl_imm_u(i, 2));
        self.shade(width);
        let i = self.fb.use_var(index);
        let next = self.fb.ins().iadd_imm_s(i, step);
        self.fb.def_var(index, next);
        self.fb.ins().jump(header, &[]);
        self.fb.seal_block(header);
        self.fb.switch_to_block(after);
        self.fb.seal_block(after);
        match width {
            Width::Four => self.run_loop(Width::One, index, count, exit),
            Width::One => {
                self.fb.ins().jump(exit, &[]);
            }
        }
    }

    /// The varying values of one iteration, and the output stores. Vector code emits each
    /// IR value for every group before the next value, so that the groups' independent
    /// instructions interleave.
    fn shade(&mut self, width: Width) {
        let groups = match width {
            Width::One => 1,
            Width::Four => self.groups,
        };
        let n = self.surface.values.len();
        let mut cur: Vec<Vec<Option<Jv>>> = vec![vec![None; n]; groups];
        let output = self.surface.output;
        for (h, v) in self.surface.values.iter() {
            if !self.live[h.index()] || v.uniformity != Uniformity::Varying || self.is_plane_read(h)
            {
                continue;
            }
            self.load_operands(h, width, &mut cur);
            if groups > 1 && self.is_uniform_pow(h) {
                // One exponent loop for every group.
                let results = self.pow_groups(h, &mut cur);
                for (g, r) in results.into_iter().enumerate() {
                    cur[g][h.index()] = Some(r);
                }
                continue;
            }
            for (g, cur) in cur.iter_mut().enumerate() {
                self.group = g;
                let jv = self.emit(h, width, cur);
                cur[h.index()] = Some(jv);
            }
        }
        let offset = self.offset.expect("inside a loop");
        for (g, cur) in cur.iter_mut().enumerate() {
            self.group = g;
            if self.is_plane_read(output) && cur[output.index()].is_none() {
                let jv = self.emit(output, width, cur);
                cur[output.index()] = Some(jv);
            }
            let out = self.get(output, width, cur);
            let at = self.group_bytes();
            for (k, &c) in out.floats().iter().enumerate() {
                let addr = self.fb.ins().iadd(self.outputs[k], offset);
                self.fb
                    .ins()
                    .store(MemFlagsData::new().with_notrap(), c, addr, at);
            }
        }
        self.group = 0;
    }

    /// A value that is a read of input planes (a varying parameter, a built-in input, a
    /// derivative). Vector code loads these at their first use, not in arena order, so that
    /// they do not occupy registers from the top of the loop on.
    fn is_plane_read(&self, h: Handle<Value>) -> bool {
        let v = &self.surface.values[h];
        v.uniformity == Uniformity::Varying
            && matches!(
                v.expr,
                Expr::Param(_) | Expr::Input(_) | Expr::Derivative { .. }
            )
    }

    /// Loads the plane reads among `h`'s operands that are not loaded yet, in every group.
    fn load_operands(&mut self, h: Handle<Value>, width: Width, cur: &mut [Vec<Option<Jv>>]) {
        for op in self.surface.values[h].expr.operands() {
            if self.is_plane_read(op) {
                for (g, cur) in cur.iter_mut().enumerate() {
                    if cur[op.index()].is_none() {
                        self.group = g;
                        let jv = self.emit(op, width, cur);
                        cur[op.index()] = Some(jv);
                    }
                }
            }
        }
        self.group = 0;
    }

    /// The byte offset of the current group within the iteration's pixels.
    fn group_bytes(&self) -> i32 {
        (self.group as i64 * LANES * 4) as i32
    }

    /// A varying `pow` whose exponent is not a literal (a uniform: a loop over its bits).
    fn is_uniform_pow(&self, h: Handle<Value>) -> bool {
        match &self.surface.values[h].expr {
            Expr::Call {
                fun: Builtin::Pow,
                args,
            } => !matches!(
                self.surface.values[args[1]].expr,
                Expr::Literal(ConstValue::Int(_))
            ),
            _ => false,
        }
    }

    /// A uniform-exponent `pow` for every group at once: one loop over the exponent's bits
    /// whose body squares and multiplies every group's components.
    ///
    /// The varying values that are used after the `pow` are stored to a stack slot before the
    /// loop and loaded after it (plane reads are simply read again later): nothing but the
    /// loop's own values is live across the loop, so the register allocator has no reason to
    /// shuffle them inside it.
    fn pow_groups(&mut self, h: Handle<Value>, cur: &mut [Vec<Option<Jv>>]) -> Vec<Jv> {
        let Expr::Call { args, .. } = &self.surface.values[h].expr else {
            unreachable!("checked by is_uniform_pow")
        };
        let (base, exponent) = (args[0], args[1]);
        let mut xs = Vec::new();
        for (g, cur) in cur.iter().enumerate() {
            self.group = g;
            xs.extend_from_slice(self.get(base, Width::Four, cur).floats());
        }
        self.group = 0;
        let n = self.get(exponent, Width::Four, &cur[0]).scalar();
        let mut spilled: Vec<(usize, usize, Jv)> = Vec::new();
        for (g, cur) in cur.iter_mut().enumerate() {
            for (v, slot) in cur.iter_mut().enumerate() {
                if slot.is_some() && self.last_use[v] > h.index() {
                    let jv = slot.take().expect("checked");
                    if !self.is_plane_read(Handle::new(v)) {
                        spilled.push((g, v, jv));
                    }
                }
            }
        }
        let vectors: usize = spilled.iter().map(|(_, _, jv)| jv_vectors(jv)).sum();
        let spill_slot = (vectors > 0).then(|| {
            self.fb.create_sized_stack_slot(StackSlotData::new(
                StackSlotKind::ExplicitSlot,
                (vectors * 16) as u32,
                4,
            ))
        });
        let mut at = 0i32;
        for (_, _, jv) in &spilled {
            for v in jv_values(jv) {
                let slot = spill_slot.expect("made above");
                self.fb.ins().stack_store(self.ptr, v, slot, at);
                at += 16;
            }
        }
        let m = xs.len() / cur.len();
        let all = self.pow_loop(Width::Four, &xs, n);
        let mut at = 0i32;
        for (g, v, jv) in spilled {
            let slot = spill_slot.expect("made above");
            let mut load = |g: &mut Self, ty: CType| {
                at += 16;
                g.fb.ins().stack_load(g.ptr, ty, slot, at - 16)
            };
            let reloaded = match jv {
                Jv::F(c) => Jv::F(c.iter().map(|_| load(self, F32X4)).collect()),
                Jv::B(_) => Jv::B(load(self, I32X4)),
                other => other,
            };
            cur[g][v] = Some(reloaded);
        }
        all.chunks(m).map(|c| Jv::F(c.to_vec())).collect()
    }

    fn get(&mut self, h: Handle<Value>, width: Width, cur: &[Option<Jv>]) -> Jv {
        if self.is_varying(h) {
            return cur[h.index()]
                .clone()
                .expect("operands precede their users");
        }
        if width == Width::One {
            return self.uni[h.index()]
                .clone()
                .expect("computed in the prelude");
        }
        if let Expr::Literal(c) = self.surface.values[h].expr
            && c.ty().is_float_like()
        {
            let components = c.components();
            return Jv::F(
                components
                    .iter()
                    .map(|&x| self.fconst(width, x as f32))
                    .collect(),
            );
        }
        let slot = self.vector_slot;
        let load = |g: &mut Self, ty: CType, offset: i32| {
            let slot = slot.expect("the prelude made the uniform-vector slot");
            g.fb.ins().stack_load(g.ptr, ty, slot, offset)
        };
        match self.splat[h.index()]
            .clone()
            .expect("the prelude splatted it")
        {
            Splat::F(offsets) => Jv::F(offsets.iter().map(|&o| load(self, F32X4, o)).collect()),
            Splat::B(offset) => Jv::B(load(self, I32X4, offset)),
            Splat::Scalar(jv) => jv,
        }
    }

    /// A float constant; in vector code a constant-pool vector, which x86 reads as a memory
    /// operand of the instruction that uses it (emit one per use: no register is held).
    fn fconst(&mut self, width: Width, x: f32) -> CValue {
        match width {
            Width::One => self.fb.ins().f32const(x),
            Width::Four => {
                let bytes: Vec<u8> = std::iter::repeat_n(x.to_le_bytes(), LANES as usize)
                    .flatten()
                    .collect();
                let c = self.fb.func.dfg.constants.insert(bytes.into());
                self.fb.ins().vconst(F32X4, c)
            }
        }
    }

    fn iconst_w(&mut self, width: Width, x: i64) -> CValue {
        let c = self.fb.ins().iconst(I32, x);
        match width {
            Width::One => c,
            Width::Four => self.fb.ins().splat(I32X4, c),
        }
    }

    /// `cond ? a : b` for floats, with a scalar 0/1 or a lane-mask condition.
    fn fsel(&mut self, width: Width, cond: CValue, a: CValue, b: CValue) -> CValue {
        match width {
            Width::One => self.fb.ins().select(cond, a, b),
            Width::Four => {
                let mask = self.fb.ins().bitcast(F32X4, MemFlagsData::new(), cond);
                self.fb.ins().bitselect(mask, a, b)
            }
        }
    }

    /// `cond ? a : 0`: in vector code one `and` with the lane mask.
    fn fmask(&mut self, width: Width, cond: CValue, a: CValue) -> CValue {
        match width {
            Width::One => {
                let zero = self.fconst(width, 0.0);
                self.fb.ins().select(cond, a, zero)
            }
            Width::Four => {
                let mask = self.fb.ins().bitcast(F32X4, MemFlagsData::new(), cond);
                self.fb.ins().band(mask, a)
            }
        }
    }

    fn fcmp(&mut self, cc: FloatCC, a: CValue, b: CValue) -> CValue {
        self.fb.ins().fcmp(cc, a, b)
    }

    /// The load of plane `plane` at the current pixel(s).
    fn load_plane(&mut self, width: Width, plane: InputPlane) -> CValue {
        let k = self
            .layout
            .plane_index(plane)
            .expect("the layout has a plane for every input the surface reads");
        let addr = self
            .fb
            .ins()
            .iadd(self.planes[k], self.offset.expect("in a loop"));
        let at = self.group_bytes();
        self.fb
            .ins()
            .load(width.float(), MemFlagsData::new().with_notrap(), addr, at)
    }

    fn emit(&mut self, h: Handle<Value>, width: Width, cur: &[Option<Jv>]) -> Jv {
        let surface = self.surface;
        let value = &surface.values[h];
        let ty = value.ty;
        let op = |g: &mut Self, x: Handle<Value>| g.get(x, width, cur);
        match &value.expr {
            Expr::Literal(c) => self.literal(c),
            Expr::Param(p) => {
                let param = &surface.params[*p];
                match param.kind {
                    ParamKind::Varying => Jv::F(
                        (0..ty.components() as u8)
                            .map(|component| {
                                self.load_plane(
                                    width,
                                    InputPlane::Varying {
                                        param: *p,
                                        component,
                                    },
                                )
                            })
                            .collect(),
                    ),
                    ParamKind::Uniform => self.load_uniform(*p, ty),
                }
            }
            Expr::Input(input) => Jv::F(
                (0..ty.components() as u8)
                    .map(|component| {
                        self.load_plane(
                            width,
                            InputPlane::Input {
                                input: *input,
                                component,
                            },
                        )
                    })
                    .collect(),
            ),
            Expr::Derivative { param, axis } => Jv::F(
                (0..ty.components() as u8)
                    .map(|component| {
                        self.load_plane(
                            width,
                            InputPlane::Derivative {
                                param: *param,
                                axis: *axis,
                                component,
                            },
                        )
                    })
                    .collect(),
            ),
            Expr::Compose(parts) => Jv::F(parts.iter().map(|p| op(self, *p).floats()[0]).collect()),
            Expr::Splat { value: v, size } => {
                let x = op(self, *v).floats()[0];
                Jv::F(vec![x; *size as usize])
            }
            Expr::Extract { vector, index } => {
                Jv::F(vec![op(self, *vector).floats()[*index as usize]])
            }
            Expr::Unary { op: u, arg } => {
                let a = op(self, *arg);
                match (u, a) {
                    (UnaryOp::Neg, Jv::I(x)) => Jv::I(self.fb.ins().ineg(x)),
                    (UnaryOp::Neg, Jv::F(v)) => {
                        Jv::F(v.into_iter().map(|x| self.fb.ins().fneg(x)).collect())
                    }
                    (UnaryOp::Not, Jv::B(c)) => Jv::B(match width {
                        Width::One => self.fb.ins().bxor_imm_s(c, 1),
                        Width::Four => self.fb.ins().bnot(c),
                    }),
                    (UnaryOp::IntToFloat, Jv::I(x)) => {
                        Jv::F(vec![self.fb.ins().fcvt_from_sint(F32, x)])
                    }
                    _ => unreachable!("validated IR: unary operand types"),
                }
            }
            Expr::Binary { op: b, lhs, rhs } => {
                let (l, r) = (op(self, *lhs), op(self, *rhs));
                self.binary(width, *b, l, r)
            }
            Expr::Select {
                cond,
                accept,
                reject,
            } => {
                let (c, a, r) = (
                    op(self, *cond).scalar(),
                    op(self, *accept),
                    op(self, *reject),
                );
                // In vector code a uniform condition has been widened to a lane mask too.
                match (a, r) {
                    (Jv::F(a), Jv::F(r)) => Jv::F(
                        a.iter()
                            .zip(&r)
                            .map(|(&x, &y)| self.fsel(width, c, x, y))
                            .collect(),
                    ),
                    (Jv::B(x), Jv::B(y)) => Jv::B(match width {
                        Width::One => self.fb.ins().select(c, x, y),
                        Width::Four => self.fb.ins().bitselect(c, x, y),
                    }),
                    (Jv::I(x), Jv::I(y)) => Jv::I(self.fb.ins().select(c, x, y)),
                    _ => unreachable!("validated IR: select arms of one type"),
                }
            }
            Expr::Call { fun, args } => {
                let never_nan: Vec<bool> = args.iter().map(|&a| self.never_nan(a)).collect();
                let args: Vec<Jv> = args.iter().map(|a| op(self, *a)).collect();
                let exponent = match &value.expr {
                    Expr::Call { args: a, .. } if *fun == Builtin::Pow => {
                        match surface.values[a[1]].expr {
                            Expr::Literal(ConstValue::Int(n)) => Some(n),
                            _ => None,
                        }
                    }
                    _ => None,
                };
                Jv::F(self.call(width, *fun, &args, &never_nan, exponent))
            }
        }
    }

    fn literal(&mut self, c: &ConstValue) -> Jv {
        match *c {
            ConstValue::Bool(b) => Jv::B(self.fb.ins().iconst(I8, b as i64)),
            ConstValue::Int(i) => Jv::I(self.fb.ins().iconst(I64, i)),
            other => Jv::F(
                other
                    .components()
                    .iter()
                    .map(|&x| self.fb.ins().f32const(x as f32))
                    .collect(),
            ),
        }
    }

    fn load_uniform(&mut self, p: usize, ty: Type) -> Jv {
        let base = self.layout.uniform_offsets[p].expect("a uniform has a slot") as i32 * 4;
        let flags = MemFlagsData::trusted().with_readonly();
        match ty {
            Type::Int => {
                let w = self.fb.ins().load(I32, flags, self.uniforms, base);
                Jv::I(self.fb.ins().sextend(I64, w))
            }
            Type::Bool => {
                let w = self.fb.ins().load(I32, flags, self.uniforms, base);
                Jv::B(self.fb.ins().icmp_imm_s(IntCC::NotEqual, w, 0))
            }
            Type::Texture => Jv::Tex(self.fb.ins().load(I32, flags, self.uniforms, base)),
            _ => Jv::F(
                (0..ty.components() as i32)
                    .map(|k| self.fb.ins().load(F32, flags, self.uniforms, base + 4 * k))
                    .collect(),
            ),
        }
    }

    fn binary(&mut self, width: Width, op: BinaryOp, l: Jv, r: Jv) -> Jv {
        match (l, r) {
            (Jv::I(a), Jv::I(b)) => match op {
                BinaryOp::Add => Jv::I(self.fb.ins().iadd(a, b)),
                BinaryOp::Sub => Jv::I(self.fb.ins().isub(a, b)),
                BinaryOp::Mul => Jv::I(self.fb.ins().imul(a, b)),
                BinaryOp::Div => Jv::I(self.int_div(a, b)),
                _ => {
                    let cc = match op {
                        BinaryOp::Lt => IntCC::SignedLessThan,
                        BinaryOp::Le => IntCC::SignedLessThanOrEqual,
                        BinaryOp::Gt => IntCC::SignedGreaterThan,
                        BinaryOp::Ge => IntCC::SignedGreaterThanOrEqual,
                        BinaryOp::Eq => IntCC::Equal,
                        _ => IntCC::NotEqual,
                    };
                    Jv::B(self.fb.ins().icmp(cc, a, b))
                }
            },
            (Jv::B(a), Jv::B(b)) => Jv::B(match op {
                BinaryOp::And => self.fb.ins().band(a, b),
                BinaryOp::Or => self.fb.ins().bor(a, b),
                BinaryOp::Eq => self.bool_eq(width, a, b),
                _ => {
                    let e = self.bool_eq(width, a, b);
                    match width {
                        Width::One => self.fb.ins().bxor_imm_s(e, 1),
                        Width::Four => self.fb.ins().bnot(e),
                    }
                }
            }),
            (Jv::F(a), Jv::F(b)) => {
                if op.is_comparison() {
                    let cc = match op {
                        BinaryOp::Lt => FloatCC::LessThan,
                        BinaryOp::Le => FloatCC::LessThanOrEqual,
                        BinaryOp::Gt => FloatCC::GreaterThan,
                        BinaryOp::Ge => FloatCC::GreaterThanOrEqual,
                        BinaryOp::Eq => FloatCC::Equal,
                        _ => FloatCC::NotEqual,
                    };
                    return Jv::B(self.fcmp(cc, a[0], b[0]));
                }
                Jv::F(
                    a.iter()
                        .zip(&b)
                        .map(|(&x, &y)| match op {
                            BinaryOp::Add => self.fb.ins().fadd(x, y),
                            BinaryOp::Sub => self.fb.ins().fsub(x, y),
                            BinaryOp::Mul => self.fb.ins().fmul(x, y),
                            _ => self.fb.ins().fdiv(x, y),
                        })
                        .collect(),
                )
            }
            _ => unreachable!("validated IR: binary operands of one type"),
        }
    }

    fn bool_eq(&mut self, width: Width, a: CValue, b: CValue) -> CValue {
        let _ = width;
        self.fb.ins().icmp(IntCC::Equal, a, b)
    }

    /// Integer division as the IR defines it: truncating, by zero 0, wrapping at the minimum.
    fn int_div(&mut self, a: CValue, b: CValue) -> CValue {
        let fb = &mut *self.fb;
        let zero = fb.ins().iconst(I64, 0);
        let one = fb.ins().iconst(I64, 1);
        let is_zero = fb.ins().icmp_imm_s(IntCC::Equal, b, 0);
        let is_minus_one = fb.ins().icmp_imm_s(IntCC::Equal, b, -1);
        let risky = fb.ins().bor(is_zero, is_minus_one);
        let safe = fb.ins().select(risky, one, b);
        let q = fb.ins().sdiv(a, safe);
        let neg = fb.ins().ineg(a);
        let q = fb.ins().select(is_minus_one, neg, q);
        fb.ins().select(is_zero, zero, q)
    }

    /// `min` with f64 semantics: a NaN operand yields the other one. When `b` is never NaN
    /// that is `a < b ? a : b`, which x86 has as one instruction (`minps`/`minss`).
    fn fmin(&mut self, width: Width, a: CValue, b: CValue, b_never_nan: bool) -> CValue {
        let lt = self.fcmp(FloatCC::LessThan, a, b);
        if b_never_nan {
            return self.fsel(width, lt, a, b);
        }
        let b_nan = self.fcmp(FloatCC::Unordered, b, b);
        let pick_a = self.fb.ins().bor(lt, b_nan);
        self.fsel(width, pick_a, a, b)
    }

    /// `max` with f64 semantics: a NaN operand yields the other one. When `b` is never NaN
    /// that is `b < a ? a : b` (`maxps`/`maxss`).
    fn fmax(&mut self, width: Width, a: CValue, b: CValue, b_never_nan: bool) -> CValue {
        if b_never_nan {
            let lt = self.fcmp(FloatCC::LessThan, b, a);
            return self.fsel(width, lt, a, b);
        }
        let gt = self.fcmp(FloatCC::GreaterThan, a, b);
        let b_nan = self.fcmp(FloatCC::Unordered, b, b);
        let pick_a = self.fb.ins().bor(gt, b_nan);
        self.fsel(width, pick_a, a, b)
    }

    /// Whether `h` is NaN in no pixel: a literal, or splats and components of literals.
    fn never_nan(&self, h: Handle<Value>) -> bool {
        match &self.surface.values[h].expr {
            Expr::Literal(c) => c.components().iter().all(|x| !x.is_nan()),
            Expr::Splat { value, .. } => self.never_nan(*value),
            Expr::Extract { vector, .. } => self.never_nan(*vector),
            Expr::Compose(parts) => parts.iter().all(|&p| self.never_nan(p)),
            _ => false,
        }
    }

    fn dot(&mut self, a: &[CValue], b: &[CValue]) -> CValue {
        let mut sum = self.fb.ins().fmul(a[0], b[0]);
        for k in 1..a.len() {
            let p = self.fb.ins().fmul(a[k], b[k]);
            sum = self.fb.ins().fadd(sum, p);
        }
        sum
    }

    fn call(
        &mut self,
        width: Width,
        fun: Builtin,
        args: &[Jv],
        never_nan: &[bool],
        exponent: Option<i64>,
    ) -> Vec<CValue> {
        let f = |k: usize| args[k].floats().to_vec();
        let each1 = |g: &mut Self, op: &dyn Fn(&mut Self, CValue) -> CValue| {
            f(0).into_iter().map(|x| op(g, x)).collect::<Vec<_>>()
        };
        match fun {
            Builtin::Abs => each1(self, &|g, x| g.fb.ins().fabs(x)),
            Builtin::Floor => each1(self, &|g, x| g.fb.ins().floor(x)),
            Builtin::Fract => each1(self, &|g, x| {
                let fl = g.fb.ins().floor(x);
                g.fb.ins().fsub(x, fl)
            }),
            Builtin::Sqrt => each1(self, &|g, x| g.sqrt0(width, x)),
            Builtin::InverseSqrt => each1(self, &|g, x| {
                let one = g.fconst(width, 1.0);
                let s = g.fb.ins().sqrt(x);
                g.fb.ins().fdiv(one, s)
            }),
            Builtin::Sin => each1(self, &|g, x| g.sin_cos(width, x, false)),
            Builtin::Cos => each1(self, &|g, x| g.sin_cos(width, x, true)),
            Builtin::Min | Builtin::Max | Builtin::Step => {
                let (a, b) = (f(0), f(1));
                a.iter()
                    .zip(&b)
                    .map(|(&x, &y)| match fun {
                        Builtin::Min => self.fmin(width, x, y, never_nan[1]),
                        Builtin::Max => self.fmax(width, x, y, never_nan[1]),
                        _ => {
                            // step(edge = x, value = y)
                            let below = self.fcmp(FloatCC::LessThan, y, x);
                            let zero = self.fconst(width, 0.0);
                            let one = self.fconst(width, 1.0);
                            self.fsel(width, below, zero, one)
                        }
                    })
                    .collect()
            }
            Builtin::Clamp => {
                let (x, lo, hi) = (f(0), f(1), f(2));
                (0..x.len())
                    .map(|k| {
                        let m = self.fmax(width, x[k], lo[k], never_nan[1]);
                        self.fmin(width, m, hi[k], never_nan[2])
                    })
                    .collect()
            }
            Builtin::Mix => {
                let (a, b, t) = (f(0), f(1), f(2));
                (0..a.len())
                    .map(|k| {
                        let d = self.fb.ins().fsub(b[k], a[k]);
                        let s = self.fb.ins().fmul(t[k], d);
                        self.fb.ins().fadd(a[k], s)
                    })
                    .collect()
            }
            Builtin::Smoothstep => {
                let (e0, e1, x) = (f(0), f(1), f(2));
                (0..x.len())
                    .map(|k| self.smoothstep(width, e0[k], e1[k], x[k]))
                    .collect()
            }
            Builtin::Pow => {
                let x = f(0);
                match exponent {
                    Some(n) => self.pow_const(width, &x, n),
                    None => {
                        let n = args[1].scalar();
                        self.pow_loop(width, &x, n)
                    }
                }
            }
            Builtin::Dot => {
                let (a, b) = (f(0), f(1));
                vec![self.dot(&a, &b)]
            }
            Builtin::Length => {
                let a = f(0);
                let d = self.dot(&a, &a);
                vec![self.fb.ins().sqrt(d)]
            }
            Builtin::Normalize => {
                let a = f(0);
                let d = self.dot(&a, &a);
                let len = self.fb.ins().sqrt(d);
                let zero = self.fconst(width, 0.0);
                let positive = self.fcmp(FloatCC::GreaterThan, len, zero);
                a.iter()
                    .map(|&x| {
                        let q = self.fb.ins().fdiv(x, len);
                        self.fmask(width, positive, q)
                    })
                    .collect()
            }
            Builtin::Reflect => {
                let (i, n) = (f(0), f(1));
                let d = self.dot(&n, &i);
                let two = self.fconst(width, 2.0);
                let d = self.fb.ins().fmul(two, d);
                i.iter()
                    .zip(&n)
                    .map(|(&a, &b)| {
                        let p = self.fb.ins().fmul(d, b);
                        self.fb.ins().fsub(a, p)
                    })
                    .collect()
            }
            Builtin::Cross => {
                let (a, b) = (f(0), f(1));
                let mut term = |i: usize, j: usize| {
                    let p = self.fb.ins().fmul(a[i], b[j]);
                    let q = self.fb.ins().fmul(a[j], b[i]);
                    self.fb.ins().fsub(p, q)
                };
                vec![term(1, 2), term(2, 0), term(0, 1)]
            }
            Builtin::Sample => self.sample(width, args),
        }
    }

    /// `sqrt(x)` for `x > 0`, else 0.
    fn sqrt0(&mut self, width: Width, x: CValue) -> CValue {
        let zero = self.fconst(width, 0.0);
        let positive = self.fcmp(FloatCC::GreaterThan, x, zero);
        let s = self.fb.ins().sqrt(x);
        self.fmask(width, positive, s)
    }

    fn smoothstep(&mut self, width: Width, e0: CValue, e1: CValue, x: CValue) -> CValue {
        let zero = self.fconst(width, 0.0);
        let one = self.fconst(width, 1.0);
        let num = self.fb.ins().fsub(x, e0);
        let den = self.fb.ins().fsub(e1, e0);
        let t = self.fb.ins().fdiv(num, den);
        // clamp(t, 0, 1) as f64::clamp does it (NaN stays NaN).
        let below = self.fcmp(FloatCC::LessThan, t, zero);
        let t = self.fsel(width, below, zero, t);
        let above = self.fcmp(FloatCC::GreaterThan, t, one);
        let t = self.fsel(width, above, one, t);
        let t2 = self.fb.ins().fmul(t, t);
        let two = self.fconst(width, 2.0);
        let three = self.fconst(width, 3.0);
        let tt = self.fb.ins().fmul(two, t);
        let w = self.fb.ins().fsub(three, tt);
        let smooth = self.fb.ins().fmul(t2, w);
        // e1 <= e0: a step at e0.
        let degenerate = self.fcmp(FloatCC::LessThanOrEqual, e1, e0);
        let under = self.fcmp(FloatCC::LessThan, x, e0);
        let step = self.fsel(width, under, zero, one);
        self.fsel(width, degenerate, step, smooth)
    }

    /// `x^n` for a constant `n`: the squarings of [`crate::ir::builtins::powi`], unrolled.
    fn pow_const(&mut self, width: Width, x: &[CValue], n: i64) -> Vec<CValue> {
        let mut n = n.max(0) as u64;
        let mut result: Vec<Option<CValue>> = vec![None; x.len()];
        let mut base = x.to_vec();
        while n > 0 {
            if n & 1 == 1 {
                for (r, &b) in result.iter_mut().zip(&base) {
                    // 1 · b is b exactly, so the first multiply can be skipped.
                    *r = Some(match *r {
                        None => b,
                        Some(r) => self.fb.ins().fmul(r, b),
                    });
                }
            }
            n >>= 1;
            if n > 0 {
                base = base.iter().map(|&b| self.fb.ins().fmul(b, b)).collect();
            }
        }
        result
            .into_iter()
            .map(|r| r.unwrap_or_else(|| self.fconst(width, 1.0)))
            .collect()
    }

    /// `x^n` for a uniform `n` (the same for every lane): the squarings and multiplies of
    /// [`pow_const`](Self::pow_const) in loops over the exponent's bits.
    ///
    /// The trailing zero bits of `n` cost only squarings, so they run first in a loop of
    /// nothing else (a power of two, the usual specular exponent, is all of it); the first
    /// set bit makes the result the current power (`1 · b` is `b` exactly), and every further
    /// bit squares and, when set, multiplies, with one uniform branch for all components.
    fn pow_loop(&mut self, width: Width, x: &[CValue], n: CValue) -> Vec<CValue> {
        let ft = width.float();
        let m = x.len();
        let params = |g: &mut Self, block, count: usize, int: bool| {
            for _ in 0..count {
                g.fb.append_block_param(block, ft);
            }
            if int {
                g.fb.append_block_param(block, I64);
            }
        };
        let args = |vs: &[CValue]| vs.iter().map(|&v| BlockArg::from(v)).collect::<Vec<_>>();
        let start = self.fb.create_block();
        let square_head = self.fb.create_block();
        let square_body = self.fb.create_block();
        let first = self.fb.create_block();
        let head = self.fb.create_block();
        let body = self.fb.create_block();
        let multiply = self.fb.create_block();
        let done = self.fb.create_block();
        params(self, square_head, m, true);
        params(self, head, 2 * m, true);
        params(self, multiply, 2 * m, true);
        params(self, done, m, false);

        // n ≤ 0: the result is 1 (a negative uniform exponent is treated as 0).
        let positive = self.fb.ins().icmp_imm_s(IntCC::SignedGreaterThan, n, 0);
        let one = self.fconst(width, 1.0);
        let ones = args(&vec![one; m]);
        self.fb.ins().brif(positive, start, &[], done, &ones);

        self.fb.switch_to_block(start);
        self.fb.seal_block(start);
        let zeros = self.fb.ins().ctz(n);
        let mut init = args(x);
        init.push(BlockArg::from(zeros));
        self.fb.ins().jump(square_head, &init);

        // The trailing zero bits: squarings only.
        self.fb.switch_to_block(square_head);
        let p = self.fb.block_params(square_head).to_vec();
        let (base, left) = (&p[..m], p[m]);
        self.fb.ins().brif(left, square_body, &[], first, &[]);
        self.fb.switch_to_block(square_body);
        self.fb.seal_block(square_body);
        let mut next: Vec<CValue> = base.iter().map(|&b| self.fb.ins().fmul(b, b)).collect();
        next.push(self.fb.ins().iadd_imm_s(left, -1));
        self.fb.ins().jump(square_head, &args(&next));
        self.fb.seal_block(square_head);

        // The lowest set bit: the result is the power reached.
        self.fb.switch_to_block(first);
        self.fb.seal_block(first);
        let shift = self.fb.ins().iadd_imm_s(zeros, 1);
        let rest = self.fb.ins().ushr(n, shift);
        let mut state: Vec<CValue> = base.to_vec();
        state.extend_from_slice(base);
        state.push(rest);
        self.fb.ins().jump(head, &args(&state));

        // The remaining bits: square, and multiply where the bit is set.
        self.fb.switch_to_block(head);
        let p = self.fb.block_params(head).to_vec();
        let (result, base, k) = (&p[..m], &p[m..2 * m], p[2 * m]);
        self.fb.ins().brif(k, body, &[], done, &args(result));
        self.fb.switch_to_block(body);
        self.fb.seal_block(body);
        let mut state: Vec<CValue> = result.to_vec();
        state.extend(base.iter().map(|&b| self.fb.ins().fmul(b, b)));
        let bit = self.fb.ins().band_imm_s(k, 1);
        state.push(self.fb.ins().ushr_imm_u(k, 1));
        let carried = args(&state);
        self.fb.ins().brif(bit, multiply, &carried, head, &carried);
        self.fb.switch_to_block(multiply);
        self.fb.seal_block(multiply);
        let p = self.fb.block_params(multiply).to_vec();
        let mut state: Vec<CValue> = (0..m).map(|j| self.fb.ins().fmul(p[j], p[m + j])).collect();
        state.extend_from_slice(&p[m..]);
        self.fb.ins().jump(head, &args(&state));
        self.fb.seal_block(head);

        self.fb.switch_to_block(done);
        self.fb.seal_block(done);
        self.fb.block_params(done).to_vec()
    }

    /// `sin(x)` or `cos(x)` in f32: `x = k·π/2 + r` with `k = nearest(x·2/π)` and `r` by a
    /// three-part Cody–Waite reduction, then Cephes' `sinf`/`cosf` minimax polynomials on
    /// `|r| ≤ π/4`, chosen and signed by the quadrant `k mod 4`. Error: a few f32 ulps (about
    /// 2⁻²³ absolute) for `|x| ≤ 10⁴`; beyond, the reduction loses about `|x|·2⁻²⁴·2⁻¹⁰`
    /// (`k·π/2`'s low part is exact only while `k` fits 16 bits), and past `2³¹` the quadrant
    /// saturates. The tests check the 10⁴ range.
    fn sin_cos(&mut self, width: Width, x: CValue, cosine: bool) -> CValue {
        let c = |g: &mut Self, v: f32| g.fconst(width, v);
        let two_over_pi = c(self, std::f32::consts::FRAC_2_PI);
        let scaled = self.fb.ins().fmul(x, two_over_pi);
        let k = self.fb.ins().nearest(scaled);
        let mut r = x;
        for part in half_pi_parts() {
            let p = c(self, part);
            let kp = self.fb.ins().fmul(k, p);
            r = self.fb.ins().fsub(r, kp);
        }
        let mut q = self.fb.ins().fcvt_to_sint_sat(width.int(), k);
        if cosine {
            let one = self.iconst_w(width, 1);
            q = self.fb.ins().iadd(q, one);
        }
        let z = self.fb.ins().fmul(r, r);
        // sin(r) ≈ r + r·z·(S1 + z·(S2 + z·S3))
        let s3 = c(self, -1.951_529_589_1e-4_f64 as f32);
        let s2 = c(self, 8.332_160_873_6e-3_f64 as f32);
        let s1 = c(self, -1.666_665_461_1e-1_f64 as f32);
        let mut sp = self.fb.ins().fmul(s3, z);
        sp = self.fb.ins().fadd(sp, s2);
        sp = self.fb.ins().fmul(sp, z);
        sp = self.fb.ins().fadd(sp, s1);
        sp = self.fb.ins().fmul(sp, z);
        sp = self.fb.ins().fmul(sp, r);
        let sin_r = self.fb.ins().fadd(sp, r);
        // cos(r) ≈ 1 − z/2 + z²·(C1 + z·(C2 + z·C3))
        let c3 = c(self, 2.443_315_711_809_948e-5_f64 as f32);
        let c2 = c(self, -1.388_731_625_493_765e-3_f64 as f32);
        let c1 = c(self, 4.166_664_568_298_827e-2_f64 as f32);
        let half = c(self, 0.5);
        let one = c(self, 1.0);
        let mut cp = self.fb.ins().fmul(c3, z);
        cp = self.fb.ins().fadd(cp, c2);
        cp = self.fb.ins().fmul(cp, z);
        cp = self.fb.ins().fadd(cp, c1);
        cp = self.fb.ins().fmul(cp, z);
        cp = self.fb.ins().fmul(cp, z);
        let hz = self.fb.ins().fmul(half, z);
        let one_minus = self.fb.ins().fsub(one, hz);
        let cos_r = self.fb.ins().fadd(one_minus, cp);
        // Quadrant: odd k swaps sin and cos; k & 2 flips the sign.
        let one_i = self.iconst_w(width, 1);
        let zero_i = self.iconst_w(width, 0);
        let odd_bits = self.fb.ins().band(q, one_i);
        let odd = self.fb.ins().icmp(IntCC::NotEqual, odd_bits, zero_i);
        let value = self.fsel(width, odd, cos_r, sin_r);
        let two_i = self.iconst_w(width, 2);
        let sign = self.fb.ins().band(q, two_i);
        let sign = self.fb.ins().ishl_imm_u(sign, 30);
        let bits = self
            .fb
            .ins()
            .bitcast(width.int(), MemFlagsData::new(), value);
        let flipped = self.fb.ins().bxor(bits, sign);
        self.fb
            .ins()
            .bitcast(width.float(), MemFlagsData::new(), flipped)
    }

    /// `sample(tex, uv[, footprint])`: one call of [`super::sample::ppsl_jit_sample`] per
    /// lane, writing into a stack slot laid out component-major (`[c][lane]`).
    fn sample(&mut self, width: Width, args: &[Jv]) -> Vec<CValue> {
        let (Some(fun), Some(slot)) = (self.sample, self.sample_slot) else {
            unreachable!("a surface that samples declares the sample function")
        };
        let id = args[0].scalar();
        let uv = args[1].floats().to_vec();
        let footprint = match args.get(2) {
            Some(f) => f.floats().to_vec(),
            None => {
                let z = self.fconst(width, 0.0);
                vec![z, z]
            }
        };
        let lanes = match width {
            Width::One => 1,
            Width::Four => LANES as u8,
        };
        let stride = self.fb.ins().iconst(I32, lanes as i64);
        for lane in 0..lanes {
            let mut scalars = Vec::with_capacity(4);
            for &v in uv.iter().chain(&footprint) {
                scalars.push(match width {
                    Width::One => v,
                    Width::Four => self.fb.ins().extractlane(v, lane),
                });
            }
            let out = self.fb.ins().stack_addr(self.ptr, slot, lane as i32 * 4);
            let call_args = [
                self.textures,
                id,
                scalars[0],
                scalars[1],
                scalars[2],
                scalars[3],
                out,
                stride,
            ];
            self.fb.ins().call(fun, &call_args);
        }
        (0..3)
            .map(|c| {
                self.fb
                    .ins()
                    .stack_load(self.ptr, width.float(), slot, c * lanes as i32 * 4)
            })
            .collect()
    }
}

/// π/2 as three f32 parts for Cody–Waite reduction: the first two have few significant bits
/// (8 and 12), so that `k · part` is exact for `|k| < 2^12`, and their sum with the third is
/// π/2 to about 2⁻⁴⁵.
fn half_pi_parts() -> [f32; 3] {
    let pi2 = std::f64::consts::FRAC_PI_2;
    let p1 = 1.570_312_5_f32;
    let rest = (pi2 - p1 as f64) as f32;
    let p2 = f32::from_bits(rest.to_bits() & 0xFFFF_F000);
    let p3 = (pi2 - p1 as f64 - p2 as f64) as f32;
    [p1, p2, p3]
}

/// The SIMD values of a varying lowered value.
fn jv_values(jv: &Jv) -> Vec<CValue> {
    match jv {
        Jv::F(c) => c.clone(),
        Jv::B(m) => vec![*m],
        Jv::I(_) | Jv::Tex(_) => Vec::new(),
    }
}

fn jv_vectors(jv: &Jv) -> usize {
    jv_values(jv).len()
}
