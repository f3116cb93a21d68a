//! The Phong fixture: docs/language.md's first shader, Phong with one infinite light and
//! ambient, as IR built by hand ([`phong_surface`], the same program sema makes of the
//! source; the backends' unit tests use it, as they cannot wait for sema) and as plain Rust
//! over structure-of-arrays f32 slices ([`phong_native`]: the same formulas in the same
//! order, no fast-math, no bounds checks inside the loop), the JIT benchmark's yardstick.

use crate::ir::builder::Builder;
use crate::ir::{BinaryOp, Builtin, ConstValue, Expr, Param, ParamKind, ParamRange, Surface, Type};
use crate::span::Span;

/// Phong's uniforms, as f32.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhongUniforms {
    pub light_dir: [f32; 3],
    pub eye: [f32; 3],
    pub light: f32,
    pub amb: f32,
    pub spec: u32,
}

impl Default for PhongUniforms {
    /// docs/language.md's defaults.
    fn default() -> Self {
        PhongUniforms {
            light_dir: [0.0, 0.0, 1.0],
            eye: [0.0, 0.0, -1.0],
            light: 0.9,
            amb: 0.1,
            spec: 128,
        }
    }
}

/// Pixels per block of the hand-written Rust: two SSE vectors per operation, enough to hide
/// the latency of the divides and square roots.
const BLOCK: usize = 8;

/// docs/language.md's Phong in Rust: `n = normalize(N)`, `r = reflect(E, n)`,
/// `diffuse = max(dot(L, n), 0)`, `highlight = pow(max(dot(L, r), 0), spec)`,
/// `out = (amb + diffuse·light)·kd + highlight·light·ks`.
///
/// Written the way one writes such a loop for speed in Rust without `target-cpu` flags or
/// intrinsics: blocks of [`BLOCK`] pixels in fixed-size arrays, branch-free per pixel so that
/// LLVM vectorizes every inner loop, and `pow` with the exponent's bits (the same for every
/// pixel) in the outer loop and the pixels in the inner one. The same formulas in the same
/// order as the IR's meaning, no fast-math.
pub fn phong_native(
    normal: [&[f32]; 3],
    kd: &[f32],
    ks: &[f32],
    out: &mut [f32],
    u: &PhongUniforms,
) {
    let n = out.len();
    // Re-slicing to one length lets the compiler drop the bounds checks in the loop.
    let (nx, ny, nz) = (&normal[0][..n], &normal[1][..n], &normal[2][..n]);
    let (kd, ks) = (&kd[..n], &ks[..n]);
    let full = n - n % BLOCK;
    let (body, tail) = out.split_at_mut(full);
    fn block(p: &[f32], b: usize) -> &[f32; BLOCK] {
        p[b..b + BLOCK].try_into().expect("a block is BLOCK pixels")
    }
    for (k, o) in body.chunks_exact_mut(BLOCK).enumerate() {
        let b = k * BLOCK;
        let o: &mut [f32; BLOCK] = o.try_into().expect("a block is BLOCK pixels");
        let planes = [
            block(nx, b),
            block(ny, b),
            block(nz, b),
            block(kd, b),
            block(ks, b),
        ];
        phong_block(planes, o, u);
    }
    if !tail.is_empty() {
        // The last pixels, padded to a block with zeros (a zero normal is defined).
        let pad = |p: &[f32]| {
            let mut a = [0.0f32; BLOCK];
            a[..tail.len()].copy_from_slice(&p[full..]);
            a
        };
        let planes = [pad(nx), pad(ny), pad(nz), pad(kd), pad(ks)];
        let mut o = [0.0f32; BLOCK];
        phong_block(
            [&planes[0], &planes[1], &planes[2], &planes[3], &planes[4]],
            &mut o,
            u,
        );
        let m = tail.len();
        tail.copy_from_slice(&o[..m]);
    }
}

/// [`BLOCK`] pixels of [`phong_native`] (planes `N.x N.y N.z kd ks`).
#[inline(always)]
fn phong_block(planes: [&[f32; BLOCK]; 5], out: &mut [f32; BLOCK], u: &PhongUniforms) {
    let [nx, ny, nz, kd, ks] = planes;
    let [lx, ly, lz] = u.light_dir;
    let [ex, ey, ez] = u.eye;
    let mut lit = [0.0f32; BLOCK];
    let mut base = [0.0f32; BLOCK];
    for j in 0..BLOCK {
        let (x, y, z) = (nx[j], ny[j], nz[j]);
        let len = (x * x + y * y + z * z).sqrt();
        let (x, y, z) = if len > 0.0 {
            (x / len, y / len, z / len)
        } else {
            (0.0, 0.0, 0.0)
        };
        let d = 2.0 * (x * ex + y * ey + z * ez);
        let (rx, ry, rz) = (ex - d * x, ey - d * y, ez - d * z);
        let diffuse = max(lx * x + ly * y + lz * z, 0.0);
        lit[j] = (u.amb + diffuse * u.light) * kd[j];
        base[j] = max(lx * rx + ly * ry + lz * rz, 0.0);
    }
    // pow(base, spec) by repeated squaring; 1 · b is b exactly, and the last squaring is
    // unused, so both are skipped.
    let mut highlight = [1.0f32; BLOCK];
    let mut first = true;
    let mut k = u.spec;
    while k > 0 {
        if k & 1 == 1 {
            if first {
                highlight = base;
                first = false;
            } else {
                for j in 0..BLOCK {
                    highlight[j] *= base[j];
                }
            }
        }
        k >>= 1;
        if k > 0 {
            for b in &mut base {
                *b *= *b;
            }
        }
    }
    for j in 0..BLOCK {
        out[j] = lit[j] + highlight[j] * u.light * ks[j];
    }
}

/// `max` as the IR means it (a NaN operand yields the other).
#[inline(always)]
fn max(a: f32, b: f32) -> f32 {
    if a > b || b.is_nan() { a } else { b }
}

/// docs/language.md's Phong as IR (parameters N, kd, ks varying; L, E, light, amb, spec uniform).
pub fn phong_surface() -> Surface {
    let s = Span::default();
    let param = |name: &str, kind, ty, range, default| Param {
        name: name.to_string(),
        span: s,
        kind,
        ty,
        range,
        perspective: false,
        default,
    };
    let unit = Some(ParamRange::Unit);
    let unit_interval = Some(ParamRange::Interval { lo: 0.0, hi: 1.0 });
    let (v, u) = (ParamKind::Varying, ParamKind::Uniform);
    let params = vec![
        param(
            "N",
            v,
            Type::Vec3,
            Some(ParamRange::Interval { lo: -1.0, hi: 1.0 }),
            None,
        ),
        param(
            "kd",
            v,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.8)),
        ),
        param(
            "ks",
            v,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.5)),
        ),
        param(
            "L",
            u,
            Type::Vec3,
            unit,
            Some(ConstValue::Vec3([0.0, 0.0, 1.0])),
        ),
        param(
            "E",
            u,
            Type::Vec3,
            unit,
            Some(ConstValue::Vec3([0.0, 0.0, -1.0])),
        ),
        param(
            "light",
            u,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.9)),
        ),
        param(
            "amb",
            u,
            Type::Float,
            unit_interval,
            Some(ConstValue::Float(0.1)),
        ),
        param("spec", u, Type::Int, None, Some(ConstValue::Int(128))),
    ];
    let mut b = Builder::new(params);
    let p: Vec<_> = (0..8).map(|i| b.emit(Expr::Param(i), s)).collect();
    let call = |b: &mut Builder, fun, args| b.emit(Expr::Call { fun, args }, s);
    let bin = |b: &mut Builder, op, lhs, rhs| b.emit(Expr::Binary { op, lhs, rhs }, s);
    let n = call(&mut b, Builtin::Normalize, vec![p[0]]);
    let r = call(&mut b, Builtin::Reflect, vec![p[4], n]);
    let ln = call(&mut b, Builtin::Dot, vec![p[3], n]);
    let zero = b.float(0.0, s);
    let diffuse = call(&mut b, Builtin::Max, vec![ln, zero]);
    let lr = call(&mut b, Builtin::Dot, vec![p[3], r]);
    let lr = call(&mut b, Builtin::Max, vec![lr, zero]);
    let highlight = call(&mut b, Builtin::Pow, vec![lr, p[7]]);
    let dl = bin(&mut b, BinaryOp::Mul, diffuse, p[5]);
    let lit = bin(&mut b, BinaryOp::Add, p[6], dl);
    let lit = bin(&mut b, BinaryOp::Mul, lit, p[1]);
    let hl = bin(&mut b, BinaryOp::Mul, highlight, p[5]);
    let hl = bin(&mut b, BinaryOp::Mul, hl, p[2]);
    let out = bin(&mut b, BinaryOp::Add, lit, hl);
    b.finish("phong".into(), s, Type::Float, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{Accuracy, analyze};
    use crate::ir::View;
    use crate::ir::binding::Binding;
    use crate::ir::specialize::specialize;

    #[test]
    fn the_fixture_analyzes_at_its_defaults() {
        let surface = phong_surface();
        let binding = Binding::new(&surface, &[]).unwrap();
        let spec = specialize(&surface, &binding);
        analyze(&spec, &View::default(), Accuracy::default()).unwrap();
    }
}
