//! A shader's difference picture (`ppsl validate FILE --diff OUT.png`): which pixels the
//! contact sheet ([`super::diff`]) shows and how they are laid out so the picture means
//! something. A surface with a normal-like `vec3` varying (named `N` or `normal`, or else its
//! first `unit` vec3 varying) is drawn over a screen-filling sphere: each pixel of one region
//! gets the sphere's view-space normal there (fitted to the varying's range), every other
//! varying its default or, without one, the middle of its range (`unit` vectors the diagonal
//! direction); those pixels run through every oracle again ([`super::validate_samples`]).
//! Any other surface shows validation's own random pixels sorted by error, worst first.
//! The sheet says which layout it is, and its caption gives the validation's figures too.

use image::{Rgb, RgbImage};
use ppsl_compiler::analysis::Accuracy;
use ppsl_compiler::arch::Machine;
use ppsl_compiler::interp::random::UNDECLARED_RANGE;
use ppsl_compiler::interp::{InputLayout, PixelSample, TextureTable};
use ppsl_compiler::ir::binding::Binding;
use ppsl_compiler::ir::{ConstValue, Param, ParamKind, ParamRange, Surface, Type};

use super::diff::{Cell, EMPTY, ErrorMap, Panel, Sheet};
use super::{Report, screen_of, validate_samples};

/// The varying the sphere's normals go to, when the surface has one.
pub fn normal_varying(surface: &Surface) -> Option<&Param> {
    let vec3s = || {
        surface
            .params
            .iter()
            .filter(|p| p.kind == ParamKind::Varying && p.ty == Type::Vec3)
    };
    vec3s()
        .find(|p| p.name == "N" || p.name.eq_ignore_ascii_case("normal"))
        .or_else(|| vec3s().find(|p| p.range == Some(ParamRange::Unit)))
}

/// The contact sheet of `report`, `None` when the machine did not run. A sphere layout runs
/// its own pixels through every oracle.
pub fn sheet(
    surface: &Surface,
    binding: &Binding,
    textures: &TextureTable,
    machine: &Machine,
    target: Accuracy,
    report: &Report,
) -> Option<Sheet> {
    if report.machine_skipped.is_some() || report.verdicts.is_empty() {
        return None;
    }
    let summary = summary_line(report);
    if let Some(n) = normal_varying(surface) {
        let (samples, inside) = sphere_samples(surface, n, machine);
        let run = validate_samples(
            surface,
            binding,
            textures,
            machine,
            target,
            &samples,
            &|_, _, _| {},
        );
        if run.machine_skipped.is_none() && !run.verdicts.is_empty() {
            let order: Vec<Option<usize>> = inside
                .iter()
                .enumerate()
                .map(|(i, &on)| on.then_some(i))
                .collect();
            let (w, h) = (machine.array_width, machine.array_height);
            let on = inside.iter().filter(|&&b| b).count();
            let layout = format!(
                "pixels: a sphere of `{}` (view-space normals), other varyings at defaults or mid-range; {on} on the sphere",
                n.name
            );
            return Some(build(
                &run,
                &order,
                (w, h),
                format!("validate `{}`: a sphere of `{}`", surface.name, n.name),
                vec![
                    figures_line(&run, "sphere run (off it, N faces the eye)"),
                    layout,
                    summary,
                ],
            ));
        }
    }
    let (w, h) = report.region;
    let shown = report.verdicts.len().min((w * h) as usize);
    let order = sorted_by_error(report);
    let (gw, gh) = grid(shown, w);
    let layout = format!(
        "pixels: the {shown} worst of validation's {}, sorted by error (worst top-left, row by row)",
        report.pixels
    );
    let order: Vec<Option<usize>> = order.into_iter().take(shown).map(Some).collect();
    Some(build(
        report,
        &order,
        (gw, gh),
        format!("validate `{}`: pixels sorted by error", surface.name),
        vec![figures_line(report, "shown"), layout],
    ))
}

/// The sheet of `report`'s pixels placed by `order` (place → pixel index) on a `w × h` grid.
fn build(
    report: &Report,
    order: &[Option<usize>],
    (w, h): (u32, u32),
    title: String,
    caption: Vec<String>,
) -> Sheet {
    let bits = u32::from(report.output_bits);
    let peak = f64::from((1u32 << bits.min(31)) - 1);
    let mut machine = RgbImage::from_pixel(w.max(1), h.max(1), EMPTY);
    let mut jit = machine.clone();
    let mut cells = vec![Cell::Empty; (w * h) as usize];
    for (place, pixel) in order.iter().enumerate().take((w * h) as usize) {
        let Some(i) = *pixel else { continue };
        let (x, y) = (place as u32 % w, place as u32 / w);
        let codes: Vec<f64> = report
            .machine_codes
            .iter()
            .map(|c| c.get(i).map_or(0.0, |&q| f64::from(q).min(peak) / peak))
            .collect();
        machine.put_pixel(x, y, rgb(&codes));
        let values: Vec<f64> = report
            .jit_outputs
            .iter()
            .map(|c| c.get(i).map_or(0.0, |&v| f64::from(v)))
            .collect();
        jit.put_pixel(x, y, rgb(&values));
        cells[place] = cell(report, i);
    }
    let bound = report.bounds.iter().copied().fold(0.0, f64::max);
    Sheet {
        title,
        panels: vec![
            Panel {
                title: format!("machine ({bits}-bit codes)"),
                image: machine,
            },
            Panel {
                title: "JIT (f32)".into(),
                image: jit,
            },
        ],
        error_title: "error vs f64, output LSBs".into(),
        errors: ErrorMap::new(w, h, cells),
        bound,
        caption,
    }
}

/// Channel values in [0, 1] as a colour: one channel gray, three RGB (two: red and green).
fn rgb(v: &[f64]) -> Rgb<u8> {
    let byte = |x: f64| {
        if x.is_nan() {
            0
        } else {
            (x.clamp(0.0, 1.0) * 255.0).round() as u8
        }
    };
    match v {
        [] => EMPTY,
        [g] => Rgb([byte(*g); 3]),
        [r, g] => Rgb([byte(*r), byte(*g), 0]),
        [r, g, b, ..] => Rgb([byte(*r), byte(*g), byte(*b)]),
    }
}

/// Pixel `i`'s cell: its worst channel's error, over when some channel is over its bound.
fn cell(report: &Report, i: usize) -> Cell {
    let Some(v) = report.verdicts.get(i) else {
        return Cell::Empty;
    };
    if v.out_of_domain {
        return Cell::OutOfDomain;
    }
    let lsb = v.error_lsb.iter().copied().fold(0.0, f64::max);
    let over = v
        .error_lsb
        .iter()
        .zip(&report.bounds)
        .any(|(e, b)| e.is_nan() || *e > b + 1e-9);
    Cell::Error { lsb, over }
}

/// Pixel indices worst first: over the bound before within it, then by error; out-of-domain
/// pixels last; ties in input order.
pub fn sorted_by_error(report: &Report) -> Vec<usize> {
    let key = |i: usize| match cell(report, i) {
        Cell::Error { lsb, over } => (over, if lsb.is_nan() { f64::INFINITY } else { lsb }),
        _ => (false, -1.0),
    };
    let mut order: Vec<usize> = (0..report.verdicts.len()).collect();
    order.sort_by(|&a, &b| {
        let (ka, kb) = (key(a), key(b));
        kb.0.cmp(&ka.0).then(kb.1.total_cmp(&ka.1)).then(a.cmp(&b))
    });
    order
}

/// The grid `n` sorted pixels fill: square-ish, at most `max_w` wide.
pub fn grid(n: usize, max_w: u32) -> (u32, u32) {
    let w = ((n as f64).sqrt().ceil() as u32).clamp(1, max_w.max(1));
    (w, (n as u32).div_ceil(w).max(1))
}

/// The figures of the pixels shown: output, bits, bound, max error, violations.
fn figures_line(run: &Report, what: &str) -> String {
    let outputs: Vec<String> = run
        .outputs
        .iter()
        .map(|o| {
            format!(
                "`{}` bound {} max {:.3} LSB",
                o.name,
                crate::picture::legend::number(o.bound_lsb),
                o.max_error_lsb
            )
        })
        .collect();
    let over: usize = run.outputs.iter().map(|o| o.violations).sum();
    let ood = run.outputs.first().map_or(0, |o| o.out_of_domain);
    format!(
        "{what}: {} pixels, {}-bit; {}; {over} over, {ood} out of domain, {} sim/exact mismatches",
        run.pixels,
        run.output_bits,
        outputs.join(", "),
        run.exact_mismatches
    )
}

/// Validation's own verdict, for a sheet drawn on other pixels.
fn summary_line(report: &Report) -> String {
    let over: usize = report.outputs.iter().map(|o| o.violations).sum();
    let max = report
        .outputs
        .iter()
        .map(|o| o.max_error_lsb)
        .fold(0.0, f64::max);
    format!(
        "validation ({} pixels: corners + random): max {max:.3} LSB, {over} over, {} mismatches; {}",
        report.pixels,
        report.exact_mismatches,
        if report.passed { "passed" } else { "FAILED" }
    )
}

/// One region's pixels over a sphere filling it: `n` gets the normal where the sphere covers
/// the pixel (and the view direction elsewhere, drawn as empty), the other varyings their
/// defaults or midpoints. Also says which pixels the sphere covers.
pub fn sphere_samples(
    surface: &Surface,
    n: &Param,
    machine: &Machine,
) -> (Vec<PixelSample>, Vec<bool>) {
    let layout = InputLayout::of(surface);
    let view = ppsl_compiler::ir::View::default();
    let (w, h) = (machine.array_width.max(1), machine.array_height.max(1));
    let mut base = vec![0.0; layout.varying_len];
    for (p, off) in surface.params.iter().zip(&layout.varying_offsets) {
        if let Some(at) = *off {
            let k = p.ty.components();
            base[at..at + k].copy_from_slice(&resting(p)[..k]);
        }
    }
    let at = surface
        .params
        .iter()
        .position(|p| std::ptr::eq(p, n))
        .and_then(|i| layout.varying_offsets[i]);
    let mut samples = Vec::with_capacity((w * h) as usize);
    let mut inside = Vec::with_capacity((w * h) as usize);
    for i in 0..(w * h) as usize {
        let (x, y) = ((i as u32 % w) as f64, (i as u32 / w) as f64);
        let u = (x + 0.5) / f64::from(w) * 2.0 - 1.0;
        let v = 1.0 - (y + 0.5) / f64::from(h) * 2.0;
        let r2 = u * u + v * v;
        let on = r2 <= 1.0;
        let normal = if on {
            [u, v, (1.0 - r2).sqrt()]
        } else {
            [0.0, 0.0, 1.0]
        };
        let mut varyings = base.clone();
        if let Some(at) = at {
            varyings[at..at + 3].copy_from_slice(&fit_normal(n.range, normal));
        }
        samples.push(PixelSample {
            varyings,
            screen: screen_of(i, view, machine),
            depth: 0.5,
            derivatives: vec![0.0; layout.derivative_len],
        });
        inside.push(on);
    }
    (samples, inside)
}

/// A unit normal as a value of a varying with `range`: itself when the range holds it
/// (`unit`, an interval holding [-1, 1]), scaled to the middle length for `length in`, else
/// mapped from [-1, 1] onto the interval.
fn fit_normal(range: Option<ParamRange>, n: [f64; 3]) -> [f64; 3] {
    let (lo, hi) = match range {
        Some(ParamRange::Unit) => return n,
        Some(ParamRange::Length { lo, hi }) => {
            let len = (lo + hi) / 2.0;
            return n.map(|c| c * len);
        }
        Some(ParamRange::Interval { lo, hi }) => (lo, hi),
        None => UNDECLARED_RANGE,
    };
    if lo <= -1.0 && hi >= 1.0 {
        n
    } else {
        n.map(|c| lo + (c + 1.0) / 2.0 * (hi - lo))
    }
}

/// A varying's value when it is not the sphere's: its default, else the middle of its range.
fn resting(p: &Param) -> [f64; 3] {
    match p.default {
        Some(ConstValue::Float(v)) => return [v; 3],
        Some(ConstValue::Vec2([a, b])) => return [a, b, 0.0],
        Some(ConstValue::Vec3(v)) => return v,
        _ => {}
    }
    let k = p.ty.components().max(1) as f64;
    match p.range {
        Some(ParamRange::Interval { lo, hi }) => [(lo + hi) / 2.0; 3],
        Some(ParamRange::Unit) if k > 1.0 => [1.0 / k.sqrt(); 3],
        Some(ParamRange::Length { lo, hi }) if k > 1.0 => [(lo + hi) / 2.0 / k.sqrt(); 3],
        _ => [(UNDECLARED_RANGE.0 + UNDECLARED_RANGE.1) / 2.0; 3],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::picture::legend::OVER;
    use crate::validate::{Options, validate};

    fn small_machine() -> Machine {
        Machine {
            array_width: 16,
            array_height: 16,
            ..Machine::default()
        }
    }

    fn surface(src: &str) -> Surface {
        let c = ppsl_compiler::driver::compile_source("t.ppsl", src);
        c.module.expect("compiles").surfaces.remove(0)
    }

    fn run(s: &Surface, machine: &Machine) -> (Binding, Report) {
        let binding = Binding::new(s, &[]).expect("defaults");
        let options = Options {
            random: 200,
            ..Options::default()
        };
        let table = TextureTable::default();
        let r = validate(s, &binding, &table, machine, Accuracy::default(), options);
        (binding, r)
    }

    const LIT: &str = "surface lit(varying N: vec3 unit, varying k: float in [0, 1]) -> float {\n\
                       return max(dot(N, vec3(0.0, 0.0, 1.0)), 0.0) * k;\n}";

    #[test]
    fn a_surface_with_a_normal_is_drawn_over_a_sphere() {
        let s = surface(LIT);
        let m = small_machine();
        let n = normal_varying(&s).expect("N");
        let (samples, inside) = sphere_samples(&s, n, &m);
        assert_eq!(samples.len(), 256);
        // Pixel (8, 8) is just right of and below the center: the normal faces the eye;
        // the corner pixel is off the sphere. `k` sits at the middle of its range.
        let c = &samples[8 * 16 + 8].varyings;
        assert_eq!(c[0], 1.0 / 16.0);
        assert_eq!(c[1], -1.0 / 16.0);
        assert!((c[0] * c[0] + c[1] * c[1] + c[2] * c[2] - 1.0).abs() < 1e-12);
        assert_eq!(c[3], 0.5);
        assert!(inside[8 * 16 + 8] && !inside[0]);
        assert_eq!(samples[17].screen, [1.5, 1.5]);

        let (binding, report) = run(&s, &m);
        let t = TextureTable::default();
        let sheet = sheet(&s, &binding, &t, &m, Accuracy::default(), &report).expect("ran");
        assert!(sheet.title.contains("a sphere of `N`"), "{}", sheet.title);
        assert_eq!((sheet.errors.width, sheet.errors.height), (16, 16));
        assert_eq!(sheet.errors.cells[0], Cell::Empty);
        assert!(matches!(
            sheet.errors.cells[8 * 16 + 8],
            Cell::Error { over: false, .. }
        ));
        // The machine's image is lit where the normal faces the light: the center at
        // k = 0.5 is mid-gray (code 127 or 128 of 255), the corner is empty.
        let centre = sheet.panels[0].image.get_pixel(8, 8).0[0];
        assert!((127..=128).contains(&centre), "{centre}");
        assert_eq!(*sheet.panels[0].image.get_pixel(0, 0), EMPTY);
        assert!(sheet.caption[1].contains("a sphere of `N`"));
    }

    #[test]
    fn other_surfaces_show_their_pixels_sorted_by_error_with_violations_magenta() {
        let s = surface("surface sq(varying q: float in [0, 1]) -> float {\n return q * q;\n}");
        assert!(normal_varying(&s).is_none());
        let m = small_machine();
        let (binding, mut report) = run(&s, &m);
        assert!(report.passed);
        // A violation planted on pixel 7 goes to the first place and shows magenta.
        let bound = report.bounds[0];
        report.verdicts[7].error_lsb = vec![bound + 3.0];
        let t = TextureTable::default();
        let sheet = sheet(&s, &binding, &t, &m, Accuracy::default(), &report).expect("ran");
        assert!(sheet.title.ends_with("pixels sorted by error"));
        assert_eq!(sorted_by_error(&report)[0], 7);
        assert_eq!(
            sheet.errors.cells[0],
            Cell::Error {
                lsb: bound + 3.0,
                over: true
            }
        );
        let lsbs: Vec<f64> = sheet.errors.cells[1..]
            .iter()
            .filter_map(|c| match c {
                Cell::Error { lsb, .. } => Some(*lsb),
                _ => None,
            })
            .collect();
        assert!(lsbs.windows(2).all(|w| w[0] >= w[1]), "worst first");
        assert_eq!(report.pixels, 204);
        assert_eq!(grid(204, 16), (15, 14));
        assert_eq!((sheet.errors.width, sheet.errors.height), (15, 14));
        let l = sheet.layout();
        let img = sheet.render();
        let map = l.panels[2];
        assert_eq!(*img.get_pixel(map.x as u32, map.y as u32), OVER);
    }

    #[test]
    fn normals_are_fitted_to_the_varying_range() {
        let n = [-1.0, 0.0, 1.0];
        assert_eq!(fit_normal(Some(ParamRange::Unit), n), n);
        let unit_box = Some(ParamRange::Interval { lo: 0.0, hi: 1.0 });
        assert_eq!(fit_normal(unit_box, n), [0.0, 0.5, 1.0]);
        let wide = Some(ParamRange::Interval { lo: -2.0, hi: 2.0 });
        assert_eq!(fit_normal(wide, n), n);
        let long = Some(ParamRange::Length { lo: 1.0, hi: 3.0 });
        assert_eq!(fit_normal(long, n), [-2.0, 0.0, 2.0]);
    }
}
