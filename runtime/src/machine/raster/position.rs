//! The loaded `P` per pixel: when a shading program loads the eye-space position instead of
//! deriving it (`back::pxpl::eye`, warning W0900), the geometry pass computes it with a
//! bit-serial routine of the pxpl backend (`back::pxpl::serial`) and charges it to raster
//! time.
//!
//! **Why once per region, not per primitive.** The CPU reference's `P` is
//! `View::eye_position` of the pixel's centre and `depth = code/(2^24 − 1)`, the z-buffer's
//! visible code: a function of the pixel and that code alone, with the view's constants. So
//! after every primitive of the region is rasterized (and the windows are stored), one routine
//! per material that loads `P` runs under `E = (material id == m)` on the final z-buffer —
//! the cost of a divide per pixel once per region instead of once per primitive.
//!
//! **The formulation** (the cheapest exact one: one divide, two products). With
//! `M = 2^24 − 1`, `d = near·far·M / W` where `W = far·M − code·(far − near)` is affine in
//! the code; `P = (sx·d, sy·d, −d)` with the eye slopes `sx`, `sy` affine in the pixel. The
//! graphics processor rounds the constants once: `Wi = A − B·code` with
//! `A = round(far·M·2^a)`, `B = round((far − near)·2^a)`, `Wd = ⌊Wi/2^s⌋`,
//! `Q = ⌊K/Wd⌋` with `K = round(near·far·M·2^(a−s+G))` (so `Q ≈ d·2^G`, `G` the fraction
//! bits of the widest component plus [`GUARD_BITS`]); `P.z = round(−Q/2^(G−F))`; the slope
//! `sx·2^f = α·(X − xr) + c` with `X − xr` from the QEE (exact) and the wide constants
//! `α = round(∂sx/∂X·2^f)`, `c = round(sx(xr)·2^f)`; `P.x = round(sx·Q/2^(f+G−F))`, and
//! likewise `P.y`. [`PositionPlan::model`] is the same integer arithmetic on the CPU.
//!
//! **The bound** ([`PositionPlan::bound_lsb`], per component, in LSBs of its field, from
//! the exact value): ½ for the final rounding, plus `d_max·2^F·ε_W` from `W`'s rounding
//! (`ε_W` its relative error: the constants' `½ + ½·code` and the drop's `2^s`, over
//! `2^a·near·M`), `2^-g` from the divide's floor, and for `x`, `y` the slope's rounding
//! `(½·|X − xr| + ½)·d_max·2^F/2^f`. `a`, `s` and `f` are chosen so each term is at most
//! 1/16 LSB: the bound is below 1, so the decoded raw is the CPU's or one away from it
//! (the CPU rounds the exact value too) — [`PositionPlan::cpu_diff_lsb`].
//!
//! **Where it works.** The routine may use every bit below the frame's reserve in the
//! enabled pixels; bits of the G-buffer it touches are stored to scratch blocks first and
//! loaded back after (block moves are ungated: a reload restores every pixel), except the
//! on-chip `P` fields themselves, which it writes directly. A component kept in a
//! backing-store block is made in the free bits above the G-buffers, then written by a
//! load–modify–store of its block through a 32-bit window. The z-buffer's code is copied
//! into the routine's input under the enable (the routine never touches the reserve).

use ppsl_compiler::analysis::Format;
use ppsl_compiler::analysis::round::half_up_to;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::arch::isa::{Addr, Alu, Dst, Instr, Program, SrcB, tt};
use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::back::pxpl::serial::{Serial, Src, Term};
use ppsl_compiler::back::pxpl::vprog::{Role, VProgram};
use ppsl_compiler::ir::View;

use super::FrameLayout;
use super::emit;
use super::place::{Pins, append, place, touched};
use super::sphere_pixel::{plane_load, stream, unsigned};
use crate::geometry::bin::PixelRect;
use crate::raster::setup::{DEPTH_BITS, DEPTH_MAX};
use crate::raster::sphere::monomials;

/// Guard fraction bits of `Q = d·2^G` below the widest component's.
pub const GUARD_BITS: u32 = 4;

/// Each rounding term of the bound is held to at most this many LSBs.
const TERM_LSB: f64 = 1.0 / 16.0;

/// The graphics processor's constants for `P` over one region (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct PositionPlan {
    /// `A`, `B`: `Wi = A − B·code`.
    pub a: i128,
    pub b: i128,
    /// `s`: `Wd = ⌊Wi/2^s⌋`, `w_bits` wide.
    pub w_drop: u32,
    pub w_bits: u16,
    /// `K`: `Q = ⌊K/Wd⌋ ≈ d·2^q_frac`, `q_bits` wide.
    pub k: i128,
    pub q_frac: u32,
    pub q_bits: u16,
    /// Per screen axis: `(α, c)` of `s·2^slope_frac = α·(X − xr) + c` (`Y − yr` for y).
    pub slopes: [(i128, i128); 2],
    pub slope_frac: u32,
    pub slope_bits: u16,
    /// The reference pixel of the slopes' planes.
    pub reference: (i64, i64),
    /// Per component of `P` the routine makes, its format.
    pub formats: [Option<Format>; 3],
    /// Per component, the bound on its raw's distance from the exact value, in its LSBs.
    pub bound_lsb: [f64; 3],
}

/// Bits of a non-negative integer.
fn bits(v: i128) -> u16 {
    (128 - v.max(0).leading_zeros()) as u16
}

/// `⌊(x + 2^(drop−1))/2^drop⌋` (`x` for `drop` 0): the routine's half-up rounding, the
/// fixed-point semantics' own (`drop` is below 128: the model's values are `i128`).
fn round_drop(x: i128, drop: u32) -> i128 {
    half_up_to(x, u8::try_from(drop).unwrap_or(u8::MAX), 0)
}

impl PositionPlan {
    /// The plan for the components with `formats` over `r` (the region within the array)
    /// under `view`; `Err` says why not.
    pub fn new(view: &View, r: &PixelRect, formats: [Option<Format>; 3]) -> Result<Self, String> {
        let (near, far) = (view.near, view.far);
        if !(near > 0.0 && far > near && far.is_finite()) || r.is_empty() {
            return Err("its view's depth range is not a positive interval".into());
        }
        let f_max = formats
            .iter()
            .flatten()
            .map(|f| u32::from(f.frac_bits))
            .max()
            .ok_or("no component of `P` is wanted")?;
        let m = f64::from(DEPTH_MAX);
        let unit = 2f64.powi(f_max as i32);
        // ε_W ≤ (½·(M + 1) + 2^s + ½)/(2^a·near·M) with 2^s ≤ M/4: at most
        // 0.76/(2^a·near); held to TERM_LSB/(far·2^F).
        let s = DEPTH_BITS - 2;
        let a = (0.76 * far * unit / (near * TERM_LSB))
            .log2()
            .ceil()
            .max(0.0) as u32;
        if a + 31 > 100 {
            return Err("its view's depth range needs constants wider than 100 bits".into());
        }
        let a_const = (far * m * 2f64.powi(a as i32)).round() as i128;
        let b_const = ((far - near) * 2f64.powi(a as i32)).round() as i128;
        let w_bits = bits(a_const >> s);
        let e_w = 0.5 * (m + 1.0) + 2f64.powi(s as i32) + 0.5;
        let eps_w = e_w / (2f64.powi(a as i32) * near * m - e_w);
        let q_frac = f_max + GUARD_BITS;
        let k = (near * far * m * 2f64.powi((a - s + q_frac) as i32)).round() as i128;
        let q_max = far * 2f64.powi(q_frac as i32) * (1.0 + 2.0 * eps_w) + 2.0;
        let q_bits = bits(q_max.ceil() as i128) + 1;
        // The quotient's error in its own units: W's relative error, the constants' f64
        // rounding (K's ½ and the f64 products' 2^-50), the floor.
        let e_q = far * 2f64.powi(q_frac as i32) * (eps_w + 1e-14) + 1.0;
        // The slopes.
        let (xr, yr) = ((r.x0 + r.x1 - 1) / 2, (r.y0 + r.y1 - 1) / 2);
        let mono = monomials(r, xr, yr);
        let (mx, my) = (mono[0] as f64, mono[1] as f64);
        let e_s = 0.5 * (mx.max(my) + 1.0) + 1e-3;
        let slope_frac = (e_s * far * unit / TERM_LSB).log2().ceil() as u32;
        let sc = 2f64.powi(slope_frac as i32);
        let at = |x: i64, y: i64| view.eye_slope([x as f64 + 0.5, y as f64 + 0.5]);
        let [sx0, sy0] = at(xr, yr);
        let [sx1, _] = at(xr + 1, yr);
        let [_, sy1] = at(xr, yr + 1);
        let slopes = [
            (
                ((sx1 - sx0) * sc).round() as i128,
                (sx0 * sc).round() as i128,
            ),
            (
                ((sy1 - sy0) * sc).round() as i128,
                (sy0 * sc).round() as i128,
            ),
        ];
        let s_max = [
            sx0.abs() + (sx1 - sx0).abs() * mx,
            sy0.abs() + (sy1 - sy0).abs() * my,
        ];
        let slope_bits = bits((s_max[0].max(s_max[1]) * sc).ceil() as i128 + 2) + 1;
        let mut bound_lsb = [0.0; 3];
        for (c, f) in formats.iter().enumerate() {
            let Some(f) = f else { continue };
            let fu = 2f64.powi(i32::from(f.frac_bits));
            let lsb_of_q = 2f64.powi((q_frac - u32::from(f.frac_bits)) as i32);
            let (b, reach) = if c == 2 {
                (0.5 + e_q / lsb_of_q, far)
            } else {
                let sm = s_max[c];
                (
                    0.5 + sm * e_q / lsb_of_q + e_s * far * fu / sc + e_s * e_q / (sc * lsb_of_q),
                    sm * far,
                )
            };
            // The value and its error within the format, as the CPU's saturating rounding
            // never comes into play.
            if (reach * fu + b + 1.0) >= f.max_raw() as f64 {
                return Err(format!(
                    "component {} of `P` reaches {reach:.3}, beyond its field's range",
                    ["x", "y", "z"][c]
                ));
            }
            bound_lsb[c] = b;
        }
        Ok(PositionPlan {
            a: a_const,
            b: b_const,
            w_drop: s,
            w_bits,
            k,
            q_frac,
            q_bits,
            slopes,
            slope_frac,
            slope_bits,
            reference: (xr, yr),
            formats,
            bound_lsb,
        })
    }

    /// The most the decoded raw of component `c` can differ from the CPU reference's
    /// (which rounds the exact value to nearest): `⌊bound + ½⌋`.
    pub fn cpu_diff_lsb(&self, c: usize) -> u32 {
        (self.bound_lsb[c] + 0.5).floor() as u32
    }

    /// The raws the routine leaves at pixel `(x, y)` (absolute) with z-buffer code `code`:
    /// its integer arithmetic on the CPU.
    pub fn model(&self, x: i64, y: i64, code: u32) -> [Option<i64>; 3] {
        let w = (self.a - self.b * i128::from(code)) >> self.w_drop;
        let q = self.k / w.max(1);
        let j = [x - self.reference.0, y - self.reference.1];
        let mut out = [None; 3];
        for (c, f) in self.formats.iter().enumerate() {
            let Some(f) = f else { continue };
            let drop = self.q_frac - u32::from(f.frac_bits);
            let raw = if c == 2 {
                round_drop(-q, drop)
            } else {
                let (alpha, c0) = self.slopes[c];
                let s = alpha * i128::from(j[c]) + c0;
                round_drop(s * q, drop + self.slope_frac)
            };
            out[c] = Some(raw as i64);
        }
        out
    }

    /// The routine over `r`: its program on virtual fields, the code's input field and per
    /// component its output field.
    pub fn routine(&self, r: &PixelRect) -> (VProgram, usize, [Option<usize>; 3]) {
        let mut s = Serial::new();
        let code_bits = DEPTH_BITS as u16;
        let code = s.field("code", code_bits, false, Role::Input);
        let input = s.v.fields.len() - 1;
        // The entry-mask bit of the products' masked rows is written unmasked: made first and
        // kept to the end so that no output shares it.
        let fields_before = s.v.fields.len();
        s.entry_mask();
        if let Some(f) = s.v.fields.get_mut(fields_before) {
            f.role = Role::Output;
        }
        let wsum = s.accumulate(
            "W",
            &[
                Term::lin(Src::Const(self.a), 0),
                Term::prod(Src::field(code, code_bits, false), Src::Const(self.b), 0).negated(),
            ],
            i64::from(self.w_drop),
            self.w_bits,
            false,
            false,
        );
        let wd = unsigned(wsum, self.w_bits);
        let q = s.div_floor("d", Src::Const(self.k), wd, self.w_bits, self.q_bits);
        let mut outputs = [None; 3];
        let output = |s: &mut Serial, name: &str, x: Src, f: Format| {
            let w = f.width() as u16;
            let o = s.field(name, w, true, Role::Output);
            let index = s.v.fields.len() - 1;
            s.copy(o, w, x);
            index
        };
        for c in 0..2 {
            let Some(f) = self.formats[c] else { continue };
            let axis = ["x", "y"][c];
            let plane = if c == 0 { [1, 0, 0] } else { [0, 1, 0] };
            let j = stream(
                &mut s,
                &format!("{} − {axis}r", axis.to_uppercase()),
                plane_load(plane, self.reference, r),
            );
            let (alpha, c0) = self.slopes[c];
            let slope = s.accumulate(
                &format!("s{axis}"),
                &[
                    Term::prod(j, Src::Const(alpha), 0),
                    Term::lin(Src::Const(c0), 0),
                ],
                0,
                self.slope_bits,
                true,
                false,
            );
            let drop = self.q_frac - u32::from(f.frac_bits) + self.slope_frac;
            let v = s.accumulate(
                &format!("P.{axis}"),
                &[Term::prod(slope, q, 0)],
                i64::from(drop),
                f.width() as u16,
                true,
                true,
            );
            outputs[c] = Some(output(&mut s, &format!("P.{axis} out"), v, f));
        }
        // z last: it needs only the quotient, and its output is then live the shortest.
        if let Some(f) = self.formats[2] {
            let drop = self.q_frac - u32::from(f.frac_bits);
            let z = s.accumulate(
                "P.z",
                &[Term::lin(q, 0).negated()],
                i64::from(drop),
                f.width() as u16,
                true,
                true,
            );
            outputs[2] = Some(output(&mut s, "P.z out", z, f));
        }
        s.finish();
        (s.v, input, outputs)
    }
}

/// What one material's `P` cost in a region.
#[derive(Debug, Clone, PartialEq)]
pub struct PositionStats {
    /// Clocks of the whole step: the select, the saves and reloads, the routine, the block
    /// writes.
    pub clocks: u64,
    /// Scratch blocks the G-buffer's touched bits were saved to.
    pub saved_blocks: usize,
    /// Components written through a load–modify–store of their block.
    pub block_components: usize,
    pub bound_lsb: [f64; 3],
}

/// One component of the loaded `P` in a material's layout: its format and where it goes
/// (a backing-store block's bit when `block` is set).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub component: usize,
    pub format: Format,
    pub start: Addr,
    pub width: u16,
    pub block: Option<u16>,
}

/// Whether `program` loads `P`.
pub fn loads_position(program: &MachineProgram) -> bool {
    program.gbuffer.entries.iter().any(|e| e.builtin)
}

/// The components of `P` `program` loads.
pub fn targets(program: &MachineProgram) -> Result<Vec<Target>, String> {
    let mut targets: Vec<Target> = Vec::new();
    for e in program.gbuffer.entries.iter().filter(|e| e.builtin) {
        if e.component > 2 || targets.iter().any(|t| t.component == e.component) {
            return Err(format!("`{}` is not one component of `P`", e.name));
        }
        targets.push(Target {
            component: e.component,
            format: e.format,
            start: e.start,
            width: e.width,
            block: e.block,
        });
    }
    Ok(targets)
}

/// Emits the `P` components `targets` of the pixels whose material id is `id`, over `r` (the
/// region within the array), after the region's primitives and the windows' stores:
/// `gbuffer_end` is the first bit above every material's on-chip G-buffer (nothing lives
/// from there to the reserve any more), `scratch_block` the first backing-store block no
/// layout uses.
#[allow(clippy::too_many_arguments)]
pub fn emit_position(
    p: &mut Program,
    targets: &[Target],
    id: i64,
    view: &View,
    r: &PixelRect,
    layout: &FrameLayout,
    gbuffer_end: Addr,
    scratch_block: u16,
    machine: &Machine,
) -> Result<PositionStats, String> {
    let mut formats = [None; 3];
    for t in targets {
        if t.format.width() != u32::from(t.width) || !t.format.signed {
            return Err(format!(
                "component {} of `P` is not a signed field of its format",
                t.component
            ));
        }
        formats[t.component] = Some(t.format);
    }
    let plan = PositionPlan::new(view, r, formats)?;
    let (v, input, outputs) = plan.routine(r);
    let top = layout.depth_start;
    // Outputs: on-chip components on their own bits; block components at the top of the
    // free bits, where nothing else lives.
    let mut finals: Vec<Addr> = Vec::new();
    let mut temps: Vec<Addr> = Vec::new();
    let mut pins: Vec<(usize, Vec<Addr>)> = Vec::new();
    let mut temp_top = top;
    let mut block_writes: Vec<(u16, Addr, Vec<Addr>)> = Vec::new();
    for t in targets {
        let Some(o) = outputs[t.component] else {
            continue;
        };
        let real: Vec<Addr> = match t.block {
            None => {
                let bits: Vec<Addr> = (t.start..t.start + t.width).collect();
                finals.extend(&bits);
                bits
            }
            Some(b) => {
                if temp_top < gbuffer_end + t.width {
                    return Err(format!(
                        "component {} of `P` is kept in backing-store block {b} and finds no \
                         room above the G-buffers (bit {gbuffer_end}) to be made in",
                        t.component
                    ));
                }
                temp_top -= t.width;
                let bits: Vec<Addr> = (temp_top..temp_top + t.width).collect();
                temps.extend(&bits);
                block_writes.push((b, t.start, bits.clone()));
                bits
            }
        };
        pins.push((o, real));
    }
    // Every bit below the reserve: the free bits above the G-buffers first, then the
    // G-buffer's from its bottom, so the fewest blocks need saving.
    // A G-buffer bit the routine may use must lie in a 32-bit span clear of `P`'s own
    // fields (which are never saved and reloaded).
    let bb = machine.block_bits as u16;
    let span_at = |a: Addr| {
        (a.saturating_sub(bb.saturating_sub(1))..=a)
            .rev()
            .find(|&s| s + bb <= top && (s..s + bb).all(|x| !finals.contains(&x)))
    };
    let pool: Vec<Addr> = (gbuffer_end..top)
        .chain((0..gbuffer_end.min(top)).filter(|&a| finals.contains(&a) || span_at(a).is_some()))
        .collect();
    let keep = |a: Addr| finals.contains(&a) || temps.contains(&a);
    let placed = place(
        &v,
        machine,
        &pool,
        &Pins {
            outputs: &pins,
            inputs: &[],
        },
        &|a| !keep(a),
    )
    .map_err(|e| format!("the loaded `P`: {e}"))?;
    let mut work = Program::new();
    for (i, &to) in placed.fields[input].iter().enumerate() {
        work.alu(Alu::new(
            tt::A,
            tt::C,
            Dst::Mem(to),
            layout.depth_start + i as Addr,
            SrcB::Const(false),
        ));
    }
    append(&mut work, &placed.program);
    // Block components: a 32-bit window for the load–modify–store, on no output's bits.
    let mut window = None;
    if !block_writes.is_empty() {
        let base = (0..=top.saturating_sub(bb))
            .rev()
            .filter(|&b| b >= gbuffer_end)
            .chain(0..=top.saturating_sub(bb))
            .find(|&b| (b..b + bb).all(|a| !keep(a)))
            .filter(|_| bb > 0 && bb <= top)
            .ok_or("the loaded `P` finds no window for its backing-store block")?;
        window = Some(base);
        for (block, start, from) in &block_writes {
            work.instrs.push(Instr::LoadBlock {
                base,
                block: *block,
            });
            for (i, &f) in from.iter().enumerate() {
                work.alu(Alu::new(
                    tt::A,
                    tt::C,
                    Dst::Mem(base + start + i as Addr),
                    f,
                    SrcB::Const(false),
                ));
            }
            work.instrs.push(Instr::StoreBlock {
                base,
                block: *block,
            });
        }
    }
    // The G-buffer bits the work touches (other than `P`'s own) saved around it.
    let mut needed: Vec<Addr> = touched(&work)
        .chain(window.into_iter().flat_map(|b| b..b + bb))
        .filter(|&a| a < gbuffer_end.min(top) && !finals.contains(&a))
        .collect();
    needed.sort_unstable();
    needed.dedup();
    let mut spans: Vec<Addr> = Vec::new();
    for &a in &needed {
        if spans.iter().any(|&s| (s..s + bb).contains(&a)) {
            continue;
        }
        let base = span_at(a).ok_or_else(|| {
            format!(
                "the loaded `P`'s routine needs bit {a} of the G-buffer, whose 32-bit span \
                     cannot be saved without its own fields"
            )
        })?;
        spans.push(base);
    }
    if u32::from(scratch_block) + spans.len() as u32 > machine.store_blocks() {
        return Err("the loaded `P` has too few backing-store blocks to save the G-buffer".into());
    }
    let mut step = Program::new();
    step.comment(format!("the loaded `P` of material {id} per pixel"));
    emit::select_value(
        &mut step,
        layout.material_start,
        u32::from(layout.material_bits),
        id,
    );
    for (i, &base) in spans.iter().enumerate() {
        step.instrs.push(Instr::StoreBlock {
            base,
            block: scratch_block + i as u16,
        });
    }
    append(&mut step, &work);
    for (i, &base) in spans.iter().enumerate() {
        step.instrs.push(Instr::LoadBlock {
            base,
            block: scratch_block + i as u16,
        });
    }
    let clocks = machine.program_clocks(&step);
    append(p, &step);
    Ok(PositionStats {
        clocks,
        saved_blocks: spans.len(),
        block_components: block_writes.len(),
        bound_lsb: plan.bound_lsb,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The integer model is within its bound of the exact `P` and at most `cpu_diff_lsb` from
    /// the CPU's rounding of it, over every corner and a spread of pixels and codes, for the
    /// default camera and a shallow one.
    #[test]
    fn the_model_is_within_its_bound_of_the_cpus_p() {
        let format = Format {
            signed: true,
            int_bits: 7,
            frac_bits: 20,
        };
        for view in [
            View::default(),
            View {
                near: 1.0,
                far: 25.0,
                width: 320,
                height: 240,
                fov_y_deg: 40.0,
            },
        ] {
            for r in [
                PixelRect {
                    x0: 0,
                    y0: 0,
                    x1: 128,
                    y1: 128,
                },
                PixelRect {
                    x0: 128,
                    y0: 128,
                    x1: 256,
                    y1: 200,
                },
            ] {
                let plan = PositionPlan::new(&view, &r, [Some(format); 3]).unwrap();
                assert!(
                    plan.bound_lsb.iter().all(|&b| b < 1.0),
                    "{:?}",
                    plan.bound_lsb
                );
                let mut worst = [0.0f64; 3];
                let codes = (0..DEPTH_MAX)
                    .step_by(4099)
                    .chain([1, DEPTH_MAX - 1, DEPTH_MAX]);
                for code in codes {
                    for (x, y) in [(r.x0, r.y0), (r.x1 - 1, r.y1 - 1), (r.x0 + 37, r.y1 - 5)] {
                        let screen = [x as f64 + 0.5, y as f64 + 0.5];
                        let depth = f64::from(code) / f64::from(DEPTH_MAX);
                        let exact = view.eye_position(screen, depth);
                        let got = plan.model(x, y, code);
                        for c in 0..3 {
                            let raw = got[c].unwrap();
                            let e = (raw as f64 - exact[c] * 2f64.powi(20)).abs();
                            worst[c] = worst[c].max(e);
                            assert!(e <= plan.bound_lsb[c], "{c}: {e} at {x},{y} code {code}");
                            let cpu = format.quantize(exact[c]);
                            assert!(raw.abs_diff(cpu) <= u64::from(plan.cpu_diff_lsb(c)));
                        }
                    }
                }
                assert!(
                    worst.iter().all(|&w| w > 0.3),
                    "the bound is approached: {worst:?}"
                );
            }
        }
    }

    /// The routine on the simulator, run as the geometry pass runs it (a region with other
    /// materials' pixels, a G-buffer pattern everywhere, one component kept in a block): in
    /// the material's pixels each component is [`PositionPlan::model`]'s raw bit for bit;
    /// every other bit below the G-buffer's end, in every pixel, and the reserve are as
    /// they were, and the block's other bits too.
    #[test]
    fn the_routine_is_its_model_and_keeps_every_other_bit() {
        use crate::machine::Simulator;
        let machine = Machine {
            array_width: 16,
            array_height: 16,
            ..Machine::default()
        };
        let layout = FrameLayout::new(&machine, 3);
        let format = Format {
            signed: true,
            int_bits: 7,
            frac_bits: 20,
        };
        let (gbuffer_end, block) = (120u16, 2u16);
        let targets = [
            Target {
                component: 0,
                format,
                start: 40,
                width: 28,
                block: None,
            },
            Target {
                component: 1,
                format,
                start: 3,
                width: 28,
                block: Some(block),
            },
            Target {
                component: 2,
                format,
                start: 80,
                width: 28,
                block: None,
            },
        ];
        let r = PixelRect {
            x0: 640,
            y0: 480,
            x1: 656,
            y1: 496,
        };
        let view = View::default();
        let mut p = Program::new();
        let stats = emit_position(
            &mut p,
            &targets,
            2,
            &view,
            &r,
            &layout,
            gbuffer_end,
            block + 1,
            &machine,
        )
        .unwrap();
        emit::enable_all(&mut p);
        p.validate(&machine).unwrap();
        assert_eq!(stats.clocks, machine.program_clocks(&p) - 1);
        let n = machine.pixels();
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let mut sim = Simulator::new(&machine);
        sim.set_origin(r.x0, r.y0);
        let bb = machine.block_bits;
        let block_before: Vec<i64> = (0..n).map(|_| (next() & 0xffff_ffff) as i64).collect();
        sim.write_field(0, bb, &block_before).unwrap();
        let mut store = Program::new();
        store.instrs.push(Instr::StoreBlock { base: 0, block });
        sim.run(&store).unwrap();
        let words = u32::from(layout.depth_start).div_ceil(64);
        let mut before = Vec::new();
        for w in 0..words {
            let width = (u32::from(layout.depth_start) - 64 * w).min(64);
            let v: Vec<i64> = (0..n).map(|_| next() as i64).collect();
            sim.write_field(64 * w, width, &v).unwrap();
            before.push(sim.read_field(64 * w, width, false).unwrap());
        }
        let codes: Vec<i64> = (0..n)
            .map(|i| match i % 7 {
                0 => 0,
                1 => i64::from(DEPTH_MAX),
                _ => (next() % u64::from(DEPTH_MAX)) as i64,
            })
            .collect();
        let ids: Vec<i64> = (0..n).map(|_| (next() % 4) as i64).collect();
        sim.write_field(u32::from(layout.depth_start), DEPTH_BITS, &codes)
            .unwrap();
        sim.write_field(
            u32::from(layout.material_start),
            u32::from(layout.material_bits),
            &ids,
        )
        .unwrap();
        sim.run(&p).unwrap();
        let plan = PositionPlan::new(&view, &r, [Some(format); 3]).unwrap();
        let px = sim.read_field(40, 28, true).unwrap();
        let pz = sim.read_field(80, 28, true).unwrap();
        let py = sim
            .read_store_field(u32::from(block) * bb + 3, 28, true)
            .unwrap();
        let block_after = sim
            .read_store_field(u32::from(block) * bb, bb, false)
            .unwrap();
        let aw = machine.array_width as usize;
        let mut checked = 0;
        for i in 0..n {
            let (x, y) = (r.x0 + (i % aw) as i64, r.y0 + (i / aw) as i64);
            let mine = ids[i] == 2;
            if mine {
                let want = plan.model(x, y, codes[i] as u32);
                assert_eq!([px[i], py[i], pz[i]], want.map(Option::unwrap), "pixel {i}");
                checked += 1;
            }
            let keep_mask = if mine { !(((1i64 << 28) - 1) << 3) } else { !0 };
            let mask32 = keep_mask & 0xffff_ffff;
            assert_eq!(
                block_after[i] & mask32,
                block_before[i] & mask32,
                "block bits of pixel {i}"
            );
            for a in 0..u32::from(gbuffer_end) {
                let in_p = (40..68).contains(&a) || (80..108).contains(&a);
                if mine && in_p {
                    continue;
                }
                let (w, b) = ((a / 64) as usize, a % 64);
                let got = sim.read_field(a, 1, false).unwrap()[i];
                assert_eq!(got, (before[w][i] >> b) & 1, "bit {a} of pixel {i}");
            }
        }
        assert!(checked > 20);
        assert_eq!(
            sim.read_field(u32::from(layout.depth_start), DEPTH_BITS, false)
                .unwrap(),
            codes
        );
        assert_eq!(stats.block_components, 1);
        assert!(stats.bound_lsb.iter().all(|&b| b < 1.0));
    }
}
