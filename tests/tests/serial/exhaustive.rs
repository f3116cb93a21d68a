//! Exhaustive tests: every combination of operand values (up to 8 bits), one pixel each,
//! with every pixel enabled and again under a random enable mask.

use ppsl_compiler::arch::isa::QeeLoad;
use ppsl_compiler::back::pxpl::serial::{Bit, Serial, Src, Term};
use ppsl_compiler::back::pxpl::vprog::Role;
use ppsl_compiler::interp::random::Rng;

use crate::harness::{check, emitter, exhaustive, machine, run};

/// Emits `emit` over fresh input fields of the given formats, runs every combination of
/// their values (all enabled, then under a mask), checks `f` (wrapped to `wrap_to` when
/// given) and returns the clocks (the same for every run).
pub fn all(
    what: &str,
    fields: &[(u16, bool)],
    wrap_to: Option<(u16, bool)>,
    emit: impl FnOnce(&mut Serial, &[Src]) -> Src,
    f: impl Fn(&[i128]) -> Option<i128>,
) -> u64 {
    let (mut s, ins) = emitter(fields);
    let srcs: Vec<Src> = ins.iter().map(|i| i.src()).collect();
    let result = emit(&mut s, &srcs);
    s.finish();
    // The smallest region that holds every case at once (at most 128 × 128).
    let cases: u64 = ins.iter().map(|i| 1u64 << i.width).product();
    let side = [16, 32, 64, 128]
        .into_iter()
        .find(|&s| u64::from(s * s) >= cases)
        .unwrap_or(128);
    let m = machine(&s, side);
    let n = m.pixels();
    let mut rng = Rng::new(what.len() as u64);
    let mut clocks = None;
    for (i, cols) in exhaustive(&ins, n).into_iter().enumerate() {
        let inputs: Vec<_> = ins.iter().copied().zip(cols.iter().cloned()).collect();
        let mask: Vec<bool> = (0..n).map(|_| !rng.next_u64().is_multiple_of(4)).collect();
        for enable in [None, Some(&mask[..])] {
            let out = run(&s, &m, &inputs, enable, result, i as u64 + 1);
            check(&out, wrap_to, what, |p| {
                let v: Vec<i128> = cols.iter().map(|c| i128::from(c[p])).collect();
                f(&v)
            });
            assert!(clocks.is_none_or(|c| c == out.clocks));
            clocks = Some(out.clocks);
        }
    }
    clocks.expect("ran")
}

fn sh(v: i128, s: i32) -> i128 {
    if s >= 0 { v << s } else { v >> -s }
}

#[test]
fn add_and_subtract_with_shifts_and_drops() {
    for fields in [
        [(7, true), (7, true)],
        [(7, false), (6, true)],
        [(5, true), (8, false)],
    ] {
        for (sa, sb, drop) in [(0, 0, 0), (2, 0, 1), (0, 3, 2), (1, -1, 4), (-2, 0, 0)] {
            for (w, signed) in [(12, true), (5, false), (3, true)] {
                for subtract in [false, true] {
                    let what = format!("add {fields:?} {sa} {sb} >> {drop} → {w} {subtract}");
                    all(
                        &what,
                        &fields,
                        Some((w, signed)),
                        |s, x| {
                            let d = s.field("d", w, signed, Role::Value);
                            s.add(d, w, x[0].shifted(sa), x[1].shifted(sb), subtract, drop);
                            Src::field(d, w, signed)
                        },
                        |v| {
                            let (a, b) = (sh(v[0], sa), sh(v[1], sb));
                            Some(if subtract { a - b } else { a + b } >> drop)
                        },
                    );
                }
            }
        }
    }
}

fn flag(s: &mut Serial, invert: bool) -> Src {
    let d = s.field("flag", 1, false, Role::Value);
    s.store_carry(d, invert);
    Src::field(d, 1, false)
}

#[test]
fn comparisons_with_shifts_and_constants() {
    for (fields, sb) in [
        ([(7, true), (7, true)], 0),
        ([(7, false), (7, true)], 0),
        ([(7, true), (7, false)], 0),
        ([(7, false), (7, false)], 0),
        ([(5, true), (8, false)], 0),
        ([(7, true), (4, true)], 3),
        ([(6, false), (7, true)], -2),
    ] {
        for eq in [false, true] {
            let what = format!("cmp {fields:?} <<{sb} eq {eq}");
            all(
                &what,
                &fields,
                None,
                |s, x| {
                    if eq {
                        s.equal_into_carry(x[0], x[1].shifted(sb));
                    } else {
                        s.less_into_carry(x[0], x[1].shifted(sb));
                    }
                    flag(s, false)
                },
                |v| {
                    let y = sh(v[1], sb);
                    Some(i128::from(if eq { v[0] == y } else { v[0] < y }))
                },
            );
        }
        for k in [-300i128, -1, 0, 5, 64, 200] {
            let what = format!("cmp {fields:?} with #{k}");
            all(
                &what,
                &fields[..1],
                None,
                |s, x| {
                    s.less_into_carry(Src::Const(k), x[0]);
                    flag(s, true)
                },
                |v| Some(i128::from(k >= v[0])),
            );
        }
    }
}

/// `normalize`'s rounding: a quotient with one bit more, rounded half up in magnitude and
/// given the sign of another operand (or a constant one) in one carry chain.
#[test]
fn round_half_negate_rounds_the_magnitude_and_restores_the_sign() {
    for fields in [[(7, false), (6, true)], [(6, false), (7, true)]] {
        for (w, signed) in [(8, true), (5, true), (7, false)] {
            let c = all(
                "round_half_negate",
                &fields,
                Some((w, signed)),
                |s, x| {
                    let d = s.field("d", w, signed, Role::Value);
                    s.round_half_negate(d, w, x[0], x[1].bit(i64::from(u16::MAX)));
                    Src::field(d, w, signed)
                },
                |v| {
                    let m = (v[0] + 1) >> 1;
                    Some(if v[1] < 0 { -m } else { m })
                },
            );
            assert_eq!(c, u64::from(w) + 1, "{fields:?} → {w}");
            for k in [false, true] {
                all(
                    "round_half_negate by a constant sign",
                    &fields,
                    Some((w, signed)),
                    |s, x| {
                        let d = s.field("d", w, signed, Role::Value);
                        s.round_half_negate(d, w, x[0], Bit::K(k));
                        Src::field(d, w, signed)
                    },
                    |v| {
                        let m = (v[0] + 1) >> 1;
                        Some(if k { -m } else { m })
                    },
                );
            }
        }
    }
}

#[test]
fn selects_min_max_negate_copy_and_logic() {
    for fields in [
        [(7, true), (7, true)],
        [(7, false), (6, true)],
        [(4, true), (7, false)],
    ] {
        for (w, signed) in [(9, true), (6, false)] {
            let c = all(
                "min",
                &fields,
                Some((w, signed)),
                |s, x| {
                    s.less_into_carry(x[0], x[1]);
                    let d = s.field("d", w, signed, Role::Value);
                    s.select_by_carry(d, w, x[0], x[1]);
                    Src::field(d, w, signed)
                },
                |v| Some(v[0].min(v[1])),
            );
            assert!(c <= 2 * u64::from(w.max(8)) + 1);
            all(
                "select a constant",
                &fields,
                Some((w, signed)),
                |s, x| {
                    s.less_into_carry(x[1], x[0].shifted(1));
                    let d = s.field("d", w, signed, Role::Value);
                    s.select_by_carry(d, w, Src::Const(-5), x[1]);
                    Src::field(d, w, signed)
                },
                |v| Some(if v[1] < 2 * v[0] { -5 } else { v[1] }),
            );
            for by_other in [false, true] {
                all(
                    "cond_negate",
                    &fields,
                    Some((w, signed)),
                    |s, x| {
                        let d = s.field("d", w, signed, Role::Value);
                        let sign = x[usize::from(by_other)].bit(i64::from(u16::MAX));
                        s.cond_negate(d, w, x[0], sign);
                        Src::field(d, w, signed)
                    },
                    |v| {
                        Some(if v[usize::from(by_other)] < 0 {
                            -v[0]
                        } else {
                            v[0]
                        })
                    },
                );
            }
            all(
                "cond_negate by a constant sign",
                &fields,
                Some((w, signed)),
                |s, x| {
                    let d = s.field("d", w, signed, Role::Value);
                    s.cond_negate(d, w, x[0], Bit::K(true));
                    Src::field(d, w, signed)
                },
                |v| Some(-v[0]),
            );
            all(
                "copy shifted",
                &fields,
                Some((w, signed)),
                |s, x| {
                    let d = s.field("d", w, signed, Role::Value);
                    s.copy(d, w, x[0].shifted(-2));
                    Src::field(d, w, signed)
                },
                |v| Some(v[0] >> 2),
            );
            all(
                "xor",
                &fields,
                Some((w, signed)),
                |s, x| {
                    let d = s.field("d", w, signed, Role::Value);
                    s.bitwise(d, w, x[0], x[1].shifted(1), |a, b| a ^ b);
                    Src::field(d, w, signed)
                },
                |v| Some(v[0] ^ (v[1] << 1)),
            );
        }
    }
}

/// `floor((Σ + 2^(drop−1)·half_up) / 2^drop)`.
fn rounded(v: i128, drop: i64, half_up: bool) -> i128 {
    let bias = if half_up && drop > 0 {
        1i128 << (drop - 1)
    } else {
        0
    };
    (v + bias) >> drop
}

#[test]
fn products() {
    for fields in [
        [(8, true), (8, true)],
        [(8, false), (8, false)],
        [(8, true), (8, false)],
        [(8, false), (8, true)],
        [(5, true), (9, true)],
        [(9, false), (1, true)],
        [(10, true), (1, true)],
        [(11, false), (2, false)],
    ] {
        let full = i64::from(fields[0].0 + fields[1].0);
        for (drop, w, signed, half_up) in [
            (0, full as u16, true, false),
            (0, 6, true, false),
            (4, 12, true, true),
            (full - 5, 5, true, true),
            (3, 20, false, false),
        ] {
            let what = format!("mul {fields:?} >> {drop} → {w}");
            all(
                &what,
                &fields,
                Some((w, signed)),
                |s, x| s.accumulate("p", &[Term::prod(x[0], x[1], 0)], drop, w, signed, half_up),
                |v| Some(rounded(v[0] * v[1], drop, half_up)),
            );
        }
    }
}

#[test]
fn squares() {
    for a in [(8, true), (8, false), (1, true), (3, false)] {
        for (drop, w, signed) in [(0, 16, false), (3, 10, true), (6, 4, false)] {
            let what = format!("square {a:?} >> {drop} → {w}");
            all(
                &what,
                &[a],
                Some((w, signed)),
                |s, x| s.accumulate("sq", &[Term::prod(x[0], x[0], 0)], drop, w, signed, true),
                |v| Some(rounded(v[0] * v[0], drop, true)),
            );
        }
    }
}

#[test]
fn products_by_constants() {
    let ks: Vec<i128> = (-12..=12)
        .chain([
            -27, 45, 127, 255, 256, 1000, -1000, 23170, 46341, -32768, 0x5555,
        ])
        .collect();
    for a in [(8, true), (8, false)] {
        for (drop, w, signed) in [(0, 24, true), (5, 10, true), (15, 9, false)] {
            for &k in &ks {
                let what = format!("mul {a:?} × #{k} >> {drop} → {w}");
                all(
                    &what,
                    &[a],
                    Some((w, signed)),
                    |s, x| {
                        s.accumulate(
                            "k",
                            &[Term::prod(x[0], Src::Const(k), 0)],
                            drop,
                            w,
                            signed,
                            true,
                        )
                    },
                    |v| Some(rounded(v[0] * k, drop, true)),
                );
            }
        }
    }
}

#[test]
fn sums_of_products() {
    // a·b − c·d + a·2^3 + 3·c + 7 at 4-bit operands, every combination.
    let fields = [(4, true), (4, false), (4, true), (4, true)];
    for (drop, w, signed) in [(0, 12, true), (2, 8, true), (3, 5, false)] {
        all(
            "sum of products",
            &fields,
            Some((w, signed)),
            |s, x| {
                let terms = [
                    Term::prod(x[0], x[1], 0),
                    Term::prod(x[2], x[3], 0).negated(),
                    Term::lin(x[0], 3),
                    Term::prod(Src::Const(3), x[2], 0),
                    Term::lin(Src::Const(7), 0),
                ];
                s.accumulate("dot", &terms, drop, w, signed, true)
            },
            |v| {
                Some(rounded(
                    v[0] * v[1] - v[2] * v[3] + (v[0] << 3) + 3 * v[2] + 7,
                    drop,
                    true,
                ))
            },
        );
    }
}

#[test]
fn divisions() {
    for (n, d, e) in [
        ((8, false), (8, false), 0),
        ((6, false), (4, false), 3),
        ((8, false), (3, false), 0),
    ] {
        let nbits = n.0 + e as u16;
        let what = format!("div {n:?} << {e} / {d:?}");
        all(
            &what,
            &[n, d],
            None,
            |s, x| s.div_floor("q", x[0].shifted(e), x[1], d.0, nbits),
            |v| (v[1] > 0).then(|| (v[0] << e) / v[1]),
        );
    }
}

pub fn isqrt(v: i128) -> i128 {
    if v <= 0 {
        return 0;
    }
    let mut r = (v as f64).sqrt() as i128;
    while r * r > v {
        r -= 1;
    }
    while (r + 1) * (r + 1) <= v {
        r += 1;
    }
    r
}

#[test]
fn square_roots() {
    for (y, e) in [
        ((8, false), 0),
        ((7, false), 1),
        ((8, false), 3),
        ((1, false), 0),
        ((5, false), 6),
    ] {
        let wy = y.0 + e as u16;
        all(
            &format!("sqrt {y:?} << {e}"),
            &[y],
            None,
            |s, x| s.isqrt("r", x[0].shifted(e), wy),
            |v| Some(isqrt(v[0] << e)),
        );
    }
}

#[test]
fn qee_values() {
    // (kept bits, skipped guard bits, expression): the field holds bits `skip ..` of it.
    for (w, skip, load) in [
        (24, 0, QeeLoad::linear(3, -5, 7, 24)),
        (12, 0, QeeLoad::linear(1, 1, 0, 20)),
        (
            8,
            0,
            QeeLoad {
                coeffs: [1, 0, -3000, 2, 0, 1],
                bits: 32,
            },
        ),
        (12, 11, QeeLoad::linear(-3001, 7, 1 << 22, 23)),
        (
            9,
            5,
            QeeLoad {
                coeffs: [5, -2, 300, 0, 3, 0],
                bits: 14,
            },
        ),
    ] {
        // The per-pixel value depends on the pixel's position: checked apart.
        let (mut s, _) = emitter(&[]);
        let d = s.field("q", w, true, Role::Value);
        s.from_qee(d, w, skip, load);
        let m = machine(&s, 128);
        let out = run(&s, &m, &[], None, Src::field(d, w, true), 9);
        check(&out, Some((w, true)), "qee", |p| {
            Some(load.value((p % 128) as i64, (p / 128) as i64) >> skip)
        });
        assert_eq!(
            out.clocks,
            u64::from(m.qee_setup_clocks) + u64::from(skip) + u64::from(w)
        );
    }
}
