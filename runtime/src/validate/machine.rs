//! The machine oracle comparison, shared by `ppsl validate` and the tests: a region's inputs
//! run on the simulator, and each pixel's stored codes are judged against the exact
//! fixed-point evaluator (bit for bit) and the f64 interpreter (within the compiler's stated
//! bound, with marginal pixels re-evaluated at the machine's comparison outcomes and
//! out-of-domain pixels counted apart; docs/design.md "Validation").

use ppsl_compiler::analysis::fixed::{components, eval_pixel};
use ppsl_compiler::analysis::{Plan, RawInputs, RealInputs, quantize_inputs};
use ppsl_compiler::back::pxpl::MachineProgram;
use ppsl_compiler::interp::{self, Interpreter, error_lsb};
use ppsl_compiler::ir::binding::Binding;

/// What one pixel showed.
#[derive(Debug, Clone, PartialEq)]
pub struct PixelVerdict {
    /// The stored codes equal the exact evaluator's.
    pub exact: bool,
    /// Some ill-conditioned built-in's operand lies below its accuracy limit: not judged.
    pub out_of_domain: bool,
    /// Some comparison lay within its stated error (judged with forced outcomes).
    pub marginal: bool,
    /// Per output channel, `|q − 2^bits·clamp(v)|` in LSBs (empty when out of domain).
    pub error_lsb: Vec<f64>,
}

impl PixelVerdict {
    /// Whether some channel's error exceeds the plan's bound.
    pub fn violates(&self, plan: &Plan) -> bool {
        self.error_lsb
            .iter()
            .zip(&plan.output.lsb)
            .any(|(e, b)| *e > b + 1e-9)
    }
}

/// Judges machine results against the oracles for one compiled program.
pub struct MachineJudge<'p> {
    program: &'p MachineProgram,
    interp: Interpreter,
    binding: Binding,
}

impl<'p> MachineJudge<'p> {
    /// `None` when the specialized surface does not bind with its defaults (it always
    /// should: specialization folded every uniform).
    pub fn new(program: &'p MachineProgram) -> Option<Self> {
        let binding = Binding::new(&program.plan.surface, &[]).ok()?;
        Some(MachineJudge {
            program,
            interp: Interpreter::new(&program.plan.surface),
            binding,
        })
    }

    pub fn plan(&self) -> &Plan {
        &self.program.plan
    }

    /// The raw integers the geometry pass would store for each pixel.
    pub fn quantize(&self, pixels: &[RealInputs]) -> Vec<RawInputs> {
        pixels
            .iter()
            .map(|px| quantize_inputs(&self.program.plan, px))
            .collect()
    }

    /// The interpreter's flat varyings of a pixel's inputs.
    fn varyings(&self, px: &RealInputs) -> Vec<f64> {
        let layout = self.interp.layout();
        let mut flat = vec![0.0; layout.varying_len];
        for (id, values) in px.params.iter().enumerate() {
            if let Some(off) = layout.varying_offsets.get(id).copied().flatten() {
                flat[off..off + values.len()].copy_from_slice(values);
            }
        }
        flat
    }

    /// The f64 interpreter's output channels (unclamped) at a pixel's inputs.
    pub fn oracle(&self, px: &RealInputs) -> Vec<f64> {
        let flat = self.varyings(px);
        let ipx = interp::PixelInputs {
            varyings: &flat,
            screen: px.screen,
            depth: px.depth,
            view: self.program.plan.view,
            derivatives: &[],
        };
        self.interp
            .eval(&self.binding, &ipx, &self.program.textures)
    }

    /// How far, in output LSBs, the oracle's stored codes move between two pixels' inputs
    /// (the largest channel's difference of `clamp(v)·(2^bits − 1)`): what a G-buffer within
    /// its bound of the CPU's inputs can move the right answer by.
    pub fn oracle_shift_lsb(&self, a: &RealInputs, b: &RealInputs) -> f64 {
        let max = f64::from((1u32 << self.program.plan.target.output_bits) - 1);
        let code = |x: f64| {
            if x.is_nan() {
                0.0
            } else {
                x.clamp(0.0, 1.0) * max
            }
        };
        self.oracle(a)
            .iter()
            .zip(self.oracle(b))
            .map(|(&x, y)| (code(x) - code(y)).abs())
            .fold(0.0, f64::max)
    }

    /// Judges pixel `p` of the stored `codes` (outer: channel; inner: pixel).
    pub fn judge(
        &self,
        px: &RealInputs,
        raw: &RawInputs,
        codes: &[Vec<u32>],
        p: usize,
    ) -> PixelVerdict {
        let plan = &self.program.plan;
        let exact_raws = eval_pixel(plan, raw);
        let want = plan.output_codes(&exact_raws);
        let got: Vec<u32> = codes.iter().map(|c| c[p]).collect();
        let flat = self.varyings(px);
        let ipx = interp::PixelInputs {
            varyings: &flat,
            screen: px.screen,
            depth: px.depth,
            view: plan.view,
            derivatives: &[],
        };
        let trace = self
            .interp
            .trace(&self.binding, &ipx, &self.program.textures);
        let oracle = per_value(plan, &trace);
        let mut verdict = PixelVerdict {
            exact: got == want,
            out_of_domain: false,
            marginal: false,
            error_lsb: Vec::new(),
        };
        if plan.out_of_domain(&oracle) {
            verdict.out_of_domain = true;
            return verdict;
        }
        let mut marginal = plan.marginal(&oracle);
        let v = if marginal.is_empty() {
            trace.output().to_vec()
        } else {
            verdict.marginal = true;
            // Forcing one decision can bring a later comparison's operands within its error
            // (a `select` that now passes the other side): judge again on the forced
            // evaluation until no new marginal comparison appears. Each round adds one at
            // least, so there are at most as many rounds as comparisons.
            loop {
                let forced: Vec<_> = marginal
                    .iter()
                    .map(|&h| {
                        // The machine's value: a comparison's outcome, or every component of
                        // a `floor`, `fract` or `step` (a bool's format has no fraction bits).
                        let f = plan.formats[h.index()];
                        let raws = components(plan, &exact_raws, h);
                        (h, raws.iter().map(|&r| f.value(r)).collect::<Vec<f64>>())
                    })
                    .collect();
                let t =
                    self.interp
                        .trace_forced(&self.binding, &ipx, &self.program.textures, &forced);
                let more: Vec<_> = plan
                    .marginal(&per_value(plan, &t))
                    .into_iter()
                    .filter(|h| !marginal.contains(h))
                    .collect();
                if more.is_empty() {
                    break t.output().to_vec();
                }
                marginal.extend(more);
            }
        };
        let bits = u32::from(plan.target.output_bits);
        verdict.error_lsb = got
            .iter()
            .zip(&v)
            .map(|(&q, &x)| error_lsb(q, x, bits))
            .collect();
        verdict
    }
}

/// Every value's components in a trace of the plan's surface, by value index.
fn per_value(plan: &Plan, trace: &interp::Trace) -> Vec<Vec<f64>> {
    plan.surface
        .values
        .handles()
        .map(|h| trace.value(h).to_vec())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ppsl_compiler::analysis::Accuracy;
    use ppsl_compiler::arch::Machine;
    use ppsl_compiler::back::pxpl::compile_machine;
    use ppsl_compiler::ir::View;

    /// `x` a quarter unit above 0.5 rounds to 0.5 on the machine, which then takes the other
    /// side of the `select`; the forced oracle's `step` then compares 0.75 with `y` a quarter
    /// unit below it — marginal only after the first decision is forced. Judged with the
    /// first decision alone, the pixel would be off by the full swing.
    #[test]
    fn a_comparison_made_marginal_by_a_forced_one_is_forced_too() {
        let c = ppsl_compiler::driver::compile_source(
            "t.ppsl",
            "surface s(varying x: float in [0, 1], varying y: float in [0, 1]) -> float {\n\
             let a = select(0.75, 0.25, x > 0.5);\n\
             return step(a, y);\n}",
        );
        let surface = c.module.expect("compiles").surfaces.remove(0);
        let binding = Binding::new(&surface, &[]).expect("defaults");
        let mp = compile_machine(
            &surface,
            &binding,
            &Machine::default(),
            &View::default(),
            Accuracy::default(),
        )
        .expect("machine program");
        let judge = MachineJudge::new(&mp).expect("binds");
        let plan = judge.plan();
        let param = |name: &str| {
            let p = plan
                .surface
                .params
                .iter()
                .position(|p| p.name == name)
                .expect("param");
            let h = plan
                .surface
                .values
                .handles()
                .find(|&h| plan.surface.values[h].expr == ppsl_compiler::ir::Expr::Param(p))
                .expect("read");
            (p, plan.formats[h.index()].ulp())
        };
        let ((x, ux), (y, uy)) = (param("x"), param("y"));
        let mut params = vec![Vec::new(); plan.surface.params.len()];
        params[x] = vec![0.5 + ux / 4.0];
        params[y] = vec![0.75 - uy / 4.0];
        let pixel = RealInputs {
            params,
            screen: [0.5, 0.5],
            depth: 0.5,
            samples: Vec::new(),
        };
        let raw = quantize_inputs(plan, &pixel);
        // The machine's codes are the exact evaluator's (the simulator matches it bit for bit).
        let codes: Vec<Vec<u32>> = plan
            .output_codes(&eval_pixel(plan, &raw))
            .into_iter()
            .map(|c| vec![c])
            .collect();
        assert_eq!(
            codes,
            [vec![255]],
            "the machine takes x as 0.5 and y as 0.75"
        );
        let verdict = judge.judge(&pixel, &raw, &codes, 0);
        assert!(verdict.marginal);
        assert!(!verdict.violates(plan), "{verdict:?}");
    }
}
