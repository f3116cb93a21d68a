//! The random shader generator: seeded, deterministic *source text* over the whole language
//! (every operator and built-in, uniform and varying `if`, returns under varying `if`, `for`
//! with constant and uniform bounds, user functions and constants, imports, several surfaces
//! per file, component assignment, swizzles, every range form, `perspective` varyings,
//! textures), shared by `ppsl fuzz` and every test that needs random programs.
//!
//! The generator tracks an interval for every expression it writes, so that it can keep
//! values well ranged — a divisor bounded away from zero, a `pow` base within one, a value
//! growing past [`WRAP`] clamped — which is what makes most programs machine-compilable. A
//! share of programs ([`WILD_SHARE`]) are *wild*: they divide by values that reach zero and
//! multiply by huge constants, so that the machine's refusal paths run too.
//!
//! A program is kept as parts (an imported file's items, the root's items, each surface's
//! parameters and top-level statements) so that a failing one can be shrunk part by part
//! ([`super::shrink`]).

use ppsl_compiler::interp::Rng;

/// The share of programs that are deliberately not machine-compilable.
pub const WILD_SHARE: f64 = 0.08;

/// A value whose interval reaches past ±`WRAP` is clamped into ±[`WRAP_TO`].
pub const WRAP: f64 = 8.0;
/// See [`WRAP`].
pub const WRAP_TO: f64 = 4.0;

/// The root file's name, as diagnostics and failure folders show it.
pub const ROOT_FILE: &str = "gen.ppsl";
/// The imported file's name (the root says `import "lib.ppsl";` when it has items).
pub const LIBRARY_FILE: &str = "lib.ppsl";

/// A random program in parts.
#[derive(Debug, Clone, PartialEq)]
pub struct Program {
    /// The seed it came from.
    pub seed: u64,
    /// Whether it was generated to exercise refusals.
    pub wild: bool,
    /// The items of the imported file [`LIBRARY_FILE`] (functions, constants), each whole;
    /// none: the root imports nothing.
    pub library: Vec<String>,
    /// The root file's `fn` and `const` items, each whole.
    pub helpers: Vec<String>,
    /// The root file's surfaces, each run on its own.
    pub surfaces: Vec<SurfaceText>,
}

/// One surface of a random program.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceText {
    /// Its name.
    pub name: String,
    /// Its parameters, one declaration each.
    pub params: Vec<String>,
    /// `float` or `vec3`.
    pub output: &'static str,
    /// Its body's top-level statements, the final `return` last.
    pub body: Vec<String>,
}

impl SurfaceText {
    fn write(&self, s: &mut String) {
        s.push_str(&format!("surface {}(\n", self.name));
        for p in &self.params {
            s.push_str("    ");
            s.push_str(p);
            s.push_str(",\n");
        }
        s.push_str(&format!(") -> {} {{\n", self.output));
        for st in &self.body {
            for line in st.lines() {
                s.push_str("    ");
                s.push_str(line);
                s.push('\n');
            }
        }
        s.push_str("}\n");
    }
}

impl Program {
    /// The root file's source text.
    pub fn source(&self) -> String {
        let mut s = String::new();
        if !self.library.is_empty() {
            s.push_str(&format!("import \"{LIBRARY_FILE}\";\n"));
        }
        for h in &self.helpers {
            s.push_str(h);
            s.push('\n');
        }
        for (i, surface) in self.surfaces.iter().enumerate() {
            if i > 0 {
                s.push('\n');
            }
            surface.write(&mut s);
        }
        s
    }

    /// The imported file's source text, when the program imports one.
    pub fn library_source(&self) -> Option<String> {
        (!self.library.is_empty()).then(|| {
            let mut s = String::new();
            for item in &self.library {
                s.push_str(item);
                s.push('\n');
            }
            s
        })
    }

    /// Every file of the program: (name, text), the root first.
    pub fn files(&self) -> Vec<(&'static str, String)> {
        let mut files = vec![(ROOT_FILE, self.source())];
        if let Some(lib) = self.library_source() {
            files.push((LIBRARY_FILE, lib));
        }
        files
    }

    /// The program as one text to print: the root file, then the imported one under a
    /// `// lib.ppsl` line.
    pub fn listing(&self) -> String {
        let mut s = self.source();
        if let Some(lib) = self.library_source() {
            s.push_str(&format!("\n// {LIBRARY_FILE}\n{lib}"));
        }
        s
    }

    /// Statements in every surface (each compound statement counted once).
    pub fn statements(&self) -> usize {
        self.surfaces.iter().map(|s| s.body.len()).sum()
    }
}

/// A value type the generator writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Ty {
    F,
    V2,
    V3,
}

impl Ty {
    fn n(self) -> usize {
        match self {
            Ty::F => 1,
            Ty::V2 => 2,
            Ty::V3 => 3,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Ty::F => "float",
            Ty::V2 => "vec2",
            Ty::V3 => "vec3",
        }
    }
}

/// An expression's text, type, and an interval holding every component.
#[derive(Debug, Clone)]
struct E {
    s: String,
    ty: Ty,
    lo: f64,
    hi: f64,
    uniform: bool,
}

impl E {
    fn new(s: impl Into<String>, ty: Ty, lo: f64, hi: f64, uniform: bool) -> E {
        E {
            s: s.into(),
            ty,
            lo,
            hi,
            uniform,
        }
    }

    fn mag(&self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
}

/// A name in scope.
#[derive(Debug, Clone)]
struct Var {
    name: String,
    ty: Ty,
    lo: f64,
    hi: f64,
    uniform: bool,
    mutable: bool,
}

/// A user function: its name, parameter types and result type (arguments must lie in
/// [-2, 2]; the result does).
#[derive(Debug, Clone)]
struct Helper {
    name: String,
    params: Vec<Ty>,
    ret: Ty,
}

/// The integer uniforms and loop counters in scope: (text as an int, largest value).
#[derive(Debug, Clone)]
struct IntVar {
    name: String,
    max: i64,
}

struct Gen {
    rng: Rng,
    wild: bool,
    scopes: Vec<Vec<Var>>,
    ints: Vec<IntVar>,
    helpers: Vec<Helper>,
    texture: bool,
    perspective: bool,
    flag: bool,
    next_name: usize,
    /// Statements still to write.
    budget: i64,
    /// Whether the code being written is under a varying condition.
    varying_control: bool,
    /// Whether a helper function is being written (no surface parameters in scope).
    in_helper: bool,
    /// The file-level constants every function and surface sees.
    globals: Vec<Var>,
}

fn lit(x: f64) -> String {
    // An unbounded interval's end (a wild program's division) is written as a huge bound:
    // the language has no `inf` literal.
    let x = if x.is_finite() { x } else { x.signum() * 1.0e9 };
    let s = if x.fract() == 0.0 && x.abs() < 1e6 {
        format!("{:.1}", x.abs())
    } else {
        format!("{:?}", x.abs())
    };
    if x < 0.0 { format!("(-{s})") } else { s }
}

fn hull(a: &E, b: &E) -> (f64, f64) {
    (a.lo.min(b.lo), a.hi.max(b.hi))
}

fn mul_iv(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let p = [a.0 * b.0, a.0 * b.1, a.1 * b.0, a.1 * b.1];
    (
        p.iter().copied().fold(f64::INFINITY, f64::min),
        p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}

const NICE: [f64; 12] = [
    0.125, 0.25, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 0.1, 0.6, 0.9,
];

impl Gen {
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.rng.below(xs.len())]
    }

    fn fresh(&mut self, stem: &str) -> String {
        self.next_name += 1;
        format!("{stem}{}", self.next_name)
    }

    fn constant(&mut self) -> f64 {
        let c = *self.pick(&NICE);
        if self.rng.chance(0.3) { -c } else { c }
    }

    fn vars(&self, ty: Ty) -> Vec<Var> {
        self.scopes
            .iter()
            .flatten()
            .filter(|v| v.ty == ty)
            .cloned()
            .collect()
    }

    fn mutable_vars(&self) -> Vec<Var> {
        self.scopes
            .iter()
            .flatten()
            .filter(|v| v.mutable)
            .cloned()
            .collect()
    }

    /// Clamps `e` into ±[`WRAP_TO`] when its interval reaches past ±[`WRAP`] (never in a
    /// wild program's wild parts, which may grow).
    fn tame(&mut self, e: E) -> E {
        if e.mag() <= WRAP && e.lo.is_finite() && e.hi.is_finite() {
            return e;
        }
        let t = WRAP_TO;
        let s = format!("clamp({}, {}, {})", e.s, lit(-t), lit(t));
        E::new(s, e.ty, e.lo.max(-t), e.hi.min(t), e.uniform)
    }

    /// Fits `e` into `[lo, hi]` by a clamp, when its interval is not inside.
    fn fit(&mut self, e: E, lo: f64, hi: f64) -> E {
        if e.lo >= lo && e.hi <= hi {
            return e;
        }
        let s = format!("clamp({}, {}, {})", e.s, lit(lo), lit(hi));
        E::new(s, e.ty, lo, hi, e.uniform)
    }

    /// A leaf of type `ty`.
    fn leaf(&mut self, ty: Ty) -> E {
        let vars = self.vars(ty);
        if !vars.is_empty() && self.rng.chance(0.75) {
            let v = self.pick(&vars).clone();
            return E::new(v.name, ty, v.lo, v.hi, v.uniform);
        }
        match ty {
            Ty::F => match self.rng.below(6) {
                0 => {
                    let c = self.constant();
                    E::new(lit(c), Ty::F, c, c, true)
                }
                1 => E::new("depth", Ty::F, 0.0, 1.0, false),
                2 if !self.ints.is_empty() => {
                    // Integer arithmetic (`/` truncates), then `float(…)`.
                    let i = self.pick(&self.ints.clone()).clone();
                    let m = i.max as f64;
                    let (text, lo, hi) = match self.rng.below(4) {
                        0 => (format!("float({} + 1)", i.name), 1.0, m + 1.0),
                        1 => (format!("float({} / 2)", i.name), 0.0, (i.max / 2) as f64),
                        2 => (format!("float(3 - {} * 2)", i.name), 3.0 - 2.0 * m, 3.0),
                        _ => (format!("float({})", i.name), 0.0, m),
                    };
                    E::new(text, Ty::F, lo, hi, i.name == "n")
                }
                3 => {
                    let axis = *self.pick(&["x", "y"]);
                    E::new(
                        format!("fract(screen.{axis} * 0.01)"),
                        Ty::F,
                        0.0,
                        1.0,
                        false,
                    )
                }
                _ => {
                    // A component of some vector.
                    let vty = if self.rng.chance(0.5) { Ty::V3 } else { Ty::V2 };
                    let v = self.leaf(vty);
                    let c = *self.pick(&["x", "y"]);
                    E::new(format!("{}.{c}", v.s), Ty::F, v.lo, v.hi, v.uniform)
                }
            },
            Ty::V2 => match self.rng.below(4) {
                0 => {
                    let v = self.leaf(Ty::V3);
                    let sw = *self.pick(&["xy", "zx", "yz", "zz"]);
                    E::new(format!("{}.{sw}", v.s), Ty::V2, v.lo, v.hi, v.uniform)
                }
                1 => E::new("(screen * 0.001)", Ty::V2, 0.0, 1.28, false),
                _ => {
                    let a = self.expr(Ty::F, 1);
                    let b = self.expr(Ty::F, 1);
                    let (lo, hi) = hull(&a, &b);
                    let u = a.uniform && b.uniform;
                    E::new(format!("vec2({}, {})", a.s, b.s), Ty::V2, lo, hi, u)
                }
            },
            Ty::V3 => match self.rng.below(5) {
                0 if self.rng.chance(0.3) => E::new("(P * 0.01)", Ty::V3, -1.0, 1.0, false),
                0 => E::new("I", Ty::V3, -1.0, 1.0, false),
                1 => {
                    let a = self.expr(Ty::F, 1);
                    E::new(format!("vec3({})", a.s), Ty::V3, a.lo, a.hi, a.uniform)
                }
                2 => {
                    let a = self.expr(Ty::V2, 1);
                    let b = self.expr(Ty::F, 1);
                    let (lo, hi) = hull(&a, &b);
                    let u = a.uniform && b.uniform;
                    E::new(format!("vec3({}, {})", a.s, b.s), Ty::V3, lo, hi, u)
                }
                3 => {
                    let v = self.leaf(Ty::V3);
                    let sw = *self.pick(&["zyx", "yzx", "xxy", "zzz"]);
                    E::new(format!("{}.{sw}", v.s), Ty::V3, v.lo, v.hi, v.uniform)
                }
                _ => {
                    let a = self.expr(Ty::F, 1);
                    let b = self.expr(Ty::F, 1);
                    let c = self.expr(Ty::F, 1);
                    let lo = a.lo.min(b.lo).min(c.lo);
                    let hi = a.hi.max(b.hi).max(c.hi);
                    let u = a.uniform && b.uniform && c.uniform;
                    let s = format!("vec3({}, {}, {})", a.s, b.s, c.s);
                    E::new(s, Ty::V3, lo, hi, u)
                }
            },
        }
    }

    /// An operand for a binary operation with a `ty` result: `ty` or, for vectors,
    /// sometimes a broadcasting scalar.
    fn operand(&mut self, ty: Ty, depth: u32) -> E {
        if ty != Ty::F && self.rng.chance(0.3) {
            self.expr(Ty::F, depth)
        } else {
            self.expr(ty, depth)
        }
    }

    /// A divisor bounded away from zero (in a wild program, sometimes not).
    fn divisor(&mut self, depth: u32) -> E {
        let d = self.expr(Ty::F, depth);
        if d.lo > 0.2 || d.hi < -0.2 {
            return d;
        }
        if self.wild && self.rng.chance(0.5) {
            return d;
        }
        match self.rng.below(4) {
            0 => {
                let c = *self.pick(&[0.25, 0.5, 1.0]);
                let s = format!("max({}, {})", d.s, lit(c));
                E::new(s, Ty::F, d.lo.max(c), d.hi.max(c), d.uniform)
            }
            1 => {
                let c = *self.pick(&[0.25, 0.5, 1.0]);
                let s = format!("min({}, {})", d.s, lit(-c));
                E::new(s, Ty::F, d.lo.min(-c), d.hi.min(-c), d.uniform)
            }
            2 => {
                let s = format!("(abs({}) + 0.5)", d.s);
                E::new(s, Ty::F, 0.5, d.mag() + 0.5, d.uniform)
            }
            _ => {
                let s = format!("(-1.0 - {} * {})", d.s, d.s);
                E::new(s, Ty::F, -1.0 - d.mag() * d.mag(), -1.0, d.uniform)
            }
        }
    }

    fn binary(&mut self, ty: Ty, depth: u32) -> E {
        let op = *self.pick(&["+", "-", "*", "/"]);
        let (a, b) = if op == "/" && self.rng.chance(0.25) {
            // A reciprocal: a constant over a bounded divisor.
            let c = self.constant();
            (E::new(lit(c), Ty::F, c, c, true), self.divisor(depth))
        } else if op == "/" {
            (self.operand(ty, depth), self.divisor(depth))
        } else if self.rng.chance(0.5) {
            (self.expr(ty, depth), self.operand(ty, depth))
        } else {
            (self.operand(ty, depth), self.expr(ty, depth))
        };
        let (a, b) = if a.ty != ty && b.ty != ty {
            (self.expr(ty, depth), b)
        } else {
            (a, b)
        };
        let u = a.uniform && b.uniform;
        let (lo, hi) = match op {
            "+" => (a.lo + b.lo, a.hi + b.hi),
            "-" => (a.lo - b.hi, a.hi - b.lo),
            "*" => mul_iv((a.lo, a.hi), (b.lo, b.hi)),
            _ => {
                if b.lo > 0.0 || b.hi < 0.0 {
                    mul_iv((a.lo, a.hi), (1.0 / b.hi, 1.0 / b.lo))
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                }
            }
        };
        E::new(format!("({} {op} {})", a.s, b.s), ty, lo, hi, u)
    }

    fn condition(&mut self, uniform: bool) -> E {
        if uniform && !self.in_helper {
            let mut options: Vec<String> = vec!["k > 0.5".into(), "s < 0.0".into()];
            if self.flag {
                options.push("flag".into());
                options.push("!flag".into());
                options.push("flag && k < 0.9".into());
            }
            if self.ints.iter().any(|i| i.name == "n") {
                options.push("n > 2".into());
                options.push("n == 3 || flag".into());
            }
            let mut picked = self.pick(&options).clone();
            if picked.contains("flag") && !self.flag {
                picked = "k > 0.5".into();
            }
            return E::new(picked, Ty::F, 0.0, 1.0, true);
        }
        let a = self.expr(Ty::F, 2);
        let b = self.expr(Ty::F, 2);
        let op = *self.pick(&["<", "<=", ">", ">=", "==", "!="]);
        let mut s = format!("{} {op} {}", a.s, b.s);
        match self.rng.below(4) {
            0 => {
                let c = self.expr(Ty::F, 2);
                s = format!("{s} && {} > 0.0", c.s);
            }
            1 => {
                let c = self.expr(Ty::F, 2);
                s = format!("({s}) || !({} < 0.5)", c.s);
            }
            _ => {}
        }
        E::new(s, Ty::F, 0.0, 1.0, false)
    }

    fn call(&mut self, ty: Ty, depth: u32) -> E {
        let d = depth;
        let pick = self.rng.below(20);
        match (ty, pick) {
            (_, 0) => {
                let x = self.expr(ty, d);
                E::new(format!("abs({})", x.s), ty, 0.0, x.mag(), x.uniform)
            }
            (_, 1) => {
                let x = self.expr(ty, d);
                let s = format!("floor({})", x.s);
                E::new(s, ty, x.lo.floor(), x.hi.floor(), x.uniform)
            }
            (_, 2) => {
                let x = self.expr(ty, d);
                E::new(format!("fract({})", x.s), ty, 0.0, 1.0, x.uniform)
            }
            (_, 3) | (_, 4) => {
                let f = if pick == 3 { "min" } else { "max" };
                let a = self.expr(ty, d);
                let b = self.operand(ty, d);
                let (lo, hi) = if f == "min" {
                    (a.lo.min(b.lo), a.hi.min(b.hi))
                } else {
                    (a.lo.max(b.lo), a.hi.max(b.hi))
                };
                let (x, y) = if self.rng.chance(0.5) {
                    (&a, &b)
                } else {
                    (&b, &a)
                };
                let s = format!("{f}({}, {})", x.s, y.s);
                E::new(s, ty, lo, hi, a.uniform && b.uniform)
            }
            (_, 5) => {
                let x = self.expr(ty, d);
                let (l, h) = if self.rng.chance(0.5) {
                    (0.0, 1.0)
                } else {
                    (-0.5, 0.75)
                };
                let s = format!("clamp({}, {}, {})", x.s, lit(l), lit(h));
                E::new(s, ty, x.lo.max(l).min(h), x.hi.min(h).max(l), x.uniform)
            }
            (_, 6) => {
                let a = self.expr(ty, d);
                let b = self.expr(ty, d);
                let t = if self.rng.chance(0.4) {
                    let c = *self.pick(&[0.25, 0.5, 0.3, 0.75, 1.5]);
                    E::new(lit(c), Ty::F, c, c, true)
                } else {
                    let t = self.expr(Ty::F, d);
                    self.fit(t, 0.0, 1.0)
                };
                let diff = (b.lo - a.hi, b.hi - a.lo);
                let (tl, th) = mul_iv((t.lo, t.hi), diff);
                let s = format!("mix({}, {}, {})", a.s, b.s, t.s);
                let u = a.uniform && b.uniform && t.uniform;
                E::new(s, ty, a.lo + tl, a.hi + th, u)
            }
            (_, 7) => {
                let edge = self.operand(ty, d);
                let x = self.expr(ty, d);
                let s = format!("step({}, {})", edge.s, x.s);
                E::new(s, ty, 0.0, 1.0, edge.uniform && x.uniform)
            }
            (_, 8) => {
                let x = self.expr(ty, d);
                let (e0, e1) = if self.rng.chance(0.8) {
                    (-0.5, 0.5)
                } else {
                    (0.5, 0.25)
                };
                let s = format!("smoothstep({}, {}, {})", lit(e0), lit(e1), x.s);
                E::new(s, ty, 0.0, 1.0, x.uniform)
            }
            (_, 9) => {
                let x = self.expr(ty, d);
                let s = format!("sqrt({})", x.s);
                E::new(s, ty, 0.0, x.hi.max(0.0).sqrt(), x.uniform)
            }
            (_, 10) => {
                let x = self.expr(ty, d);
                if self.wild && self.rng.chance(0.5) {
                    let s = format!("inversesqrt({})", x.s);
                    E::new(s, ty, 0.0, f64::INFINITY, x.uniform)
                } else {
                    let s = format!("inversesqrt(abs({}) + 0.25)", x.s);
                    let lo = 1.0 / (x.mag() + 0.25).sqrt();
                    E::new(s, ty, lo, 2.0, x.uniform)
                }
            }
            (_, 11) => {
                let x = self.expr(ty, d);
                let f = *self.pick(&["sin", "cos"]);
                E::new(format!("{f}({})", x.s), ty, -1.0, 1.0, x.uniform)
            }
            (_, 12) => {
                let x = self.expr(ty, d);
                let x = self.fit(x, -1.0, 1.0);
                let (e, emax, u) =
                    if self.ints.iter().any(|i| i.name == "n") && self.rng.chance(0.5) {
                        ("n".to_string(), 4, true)
                    } else {
                        let e = self.rng.below(6);
                        (e.to_string(), e, true)
                    };
                let lo = if x.lo >= 0.0 || emax == 0 { 0.0 } else { -1.0 };
                let s = format!("pow({}, {e})", x.s);
                E::new(s, ty, lo, 1.0, x.uniform && u)
            }
            (_, 13) => {
                let a = self.expr(ty, d);
                let b = self.expr(ty, d);
                let c = {
                    let u = self.rng.chance(0.3);
                    self.condition(u)
                };
                let (lo, hi) = hull(&a, &b);
                let s = format!("select({}, {}, {})", a.s, b.s, c.s);
                E::new(s, ty, lo, hi, a.uniform && b.uniform && c.uniform)
            }
            (Ty::F, 14) => {
                let vty = if self.rng.chance(0.6) { Ty::V3 } else { Ty::V2 };
                let a = self.expr(vty, d);
                let b = self.expr(vty, d);
                let (l, h) = mul_iv((a.lo, a.hi), (b.lo, b.hi));
                let n = vty.n() as f64;
                let s = format!("dot({}, {})", a.s, b.s);
                E::new(s, Ty::F, n * l, n * h, a.uniform && b.uniform)
            }
            (Ty::F, 15) => {
                let vty = if self.rng.chance(0.6) { Ty::V3 } else { Ty::V2 };
                let a = self.expr(vty, d);
                let s = format!("length({})", a.s);
                let hi = (vty.n() as f64).sqrt() * a.mag();
                E::new(s, Ty::F, 0.0, hi, a.uniform)
            }
            (Ty::F, 16) if self.perspective => {
                let c = *self.pick(&["x", "y"]);
                E::new(format!("fwidth(uv.{c})"), Ty::F, 0.0, 0.5, false)
            }
            (Ty::F, 17) => {
                let c = *self.pick(&["x", "y"]);
                let s = format!("fwidth(screen.{c} * 0.01)");
                E::new(s, Ty::F, 0.0, 0.02, false)
            }
            (Ty::V2, 16) if self.perspective => {
                if self.rng.chance(0.5) {
                    E::new("fwidth(uv)", Ty::V2, 0.0, 0.5, false)
                } else {
                    E::new("fwidth(uv * 2.0 + 0.5)", Ty::V2, 0.0, 1.0, false)
                }
            }
            (Ty::V3, 14) => {
                let a = self.expr(Ty::V3, d);
                E::new(format!("normalize({})", a.s), Ty::V3, -1.0, 1.0, a.uniform)
            }
            (Ty::V3, 15) => {
                let a = self.expr(Ty::V3, d);
                let b = self.expr(Ty::V3, d);
                let m = 2.0 * a.mag() * b.mag();
                let s = format!("cross({}, {})", a.s, b.s);
                E::new(s, Ty::V3, -m, m, a.uniform && b.uniform)
            }
            (Ty::V3, 16) => {
                let i = self.expr(Ty::V3, d);
                let n = self.expr(Ty::V3, d);
                let m = i.mag() * (1.0 + 6.0 * n.mag() * n.mag());
                let s = format!("reflect({}, {})", i.s, n.s);
                E::new(s, Ty::V3, -m, m, i.uniform && n.uniform)
            }
            (Ty::V3, 17) if self.texture => {
                let uv = match self.rng.below(4) {
                    0 if self.perspective => "uv * 2.0".to_string(),
                    1 if self.perspective => "uv + vec2(k, 0.25)".to_string(),
                    2 => "vec2(0.5)".to_string(),
                    _ if self.perspective => "uv".to_string(),
                    _ => "screen * 0.001".to_string(),
                };
                E::new(format!("sample(tex, {uv})"), Ty::V3, 0.0, 1.0, false)
            }
            (_, 18) if !self.helpers.is_empty() => {
                let hs: Vec<Helper> = self
                    .helpers
                    .iter()
                    .filter(|h| h.ret == ty)
                    .cloned()
                    .collect();
                if hs.is_empty() {
                    return self.binary(ty, d);
                }
                let h = self.pick(&hs).clone();
                let mut args = Vec::new();
                let mut u = true;
                for &pt in &h.params {
                    let a = self.expr(pt, d);
                    let a = self.fit(a, -2.0, 2.0);
                    u &= a.uniform;
                    args.push(a.s);
                }
                E::new(format!("{}({})", h.name, args.join(", ")), ty, -2.0, 2.0, u)
            }
            _ => self.binary(ty, d),
        }
    }

    fn expr(&mut self, ty: Ty, depth: u32) -> E {
        if depth == 0 || self.rng.chance(0.3) {
            return self.leaf(ty);
        }
        let e = match self.rng.below(5) {
            0 | 1 => self.binary(ty, depth - 1),
            2 => {
                let x = self.expr(ty, depth - 1);
                let s = if x.s.starts_with('-') {
                    format!("-({})", x.s)
                } else {
                    format!("-{}", x.s)
                };
                E::new(s, ty, -x.hi, -x.lo, x.uniform)
            }
            _ => self.call(ty, depth - 1),
        };
        // A wild program keeps its huge or unbounded values now and then.
        if self.wild && self.rng.chance(0.3) {
            return e;
        }
        self.tame(e)
    }

    /// An occasional wild value: a product with a huge constant.
    fn wild_expr(&mut self, ty: Ty) -> E {
        let x = self.expr(ty, 2);
        let c = *self.pick(&[1.0e6, 1.0e9, 3.0e12]);
        let m = x.mag() * c * c;
        E::new(
            format!("({} * {} * {})", x.s, lit(c), lit(c)),
            ty,
            -m,
            m,
            x.uniform,
        )
    }

    fn value_ty(&mut self) -> Ty {
        *self.pick(&[Ty::F, Ty::F, Ty::F, Ty::V2, Ty::V3, Ty::V3])
    }

    /// One statement (possibly compound), pushed as lines at `indent`.
    fn statement(&mut self, out: &mut Vec<String>, ret: Option<Ty>, nest: u32) {
        self.budget -= 1;
        let choice = self.rng.below(if nest >= 2 { 5 } else { 10 });
        match choice {
            0 | 1 => {
                let ty = self.value_ty();
                let e = if self.wild && self.rng.chance(0.1) {
                    self.wild_expr(ty)
                } else {
                    self.expr(ty, 3)
                };
                let name = self.fresh("t");
                let typed = if self.rng.chance(0.2) {
                    format!(": {}", ty.name())
                } else {
                    String::new()
                };
                out.push(format!("let {name}{typed} = {};", e.s));
                self.declare(name, &e, false);
            }
            2 => {
                let ty = self.value_ty();
                let e = self.expr(ty, 3);
                let name = self.fresh("v");
                out.push(format!("var {name} = {};", e.s));
                let mut e = e;
                e.lo = e.lo.min(-1.0);
                e.hi = e.hi.max(1.0);
                self.declare(name, &e, true);
            }
            3 | 4 => {
                let vars = self.mutable_vars();
                if vars.is_empty() {
                    return self.statement(out, ret, nest);
                }
                let v = self.pick(&vars).clone();
                self.assign(out, &v);
            }
            5 | 6 => {
                let uniform = self.rng.chance(0.4);
                let c = self.condition(uniform);
                let was = self.varying_control;
                self.varying_control |= !uniform;
                out.push(format!("if {} {{", c.s));
                self.block(out, ret, nest + 1, !uniform);
                if self.rng.chance(0.6) {
                    if self.rng.chance(0.3) {
                        let c2 = {
                            let u = self.rng.chance(0.5);
                            self.condition(u)
                        };
                        out.push(format!("}} else if {} {{", c2.s));
                        self.block(out, ret, nest + 1, false);
                    }
                    out.push("} else {".into());
                    self.block(out, ret, nest + 1, false);
                }
                out.push("}".into());
                self.varying_control = was;
            }
            7 => {
                let (bound, max) =
                    if self.ints.iter().any(|i| i.name == "n") && self.rng.chance(0.5) {
                        ("n".to_string(), 4)
                    } else {
                        let k = 1 + self.rng.below(4) as i64;
                        (k.to_string(), k)
                    };
                let i = self.fresh("i");
                let start = if self.rng.chance(0.2) { 1 } else { 0 };
                out.push(format!("for {i} in {start}..{bound} {{"));
                self.ints.push(IntVar {
                    name: i.clone(),
                    max: (max - 1).max(0),
                });
                self.block(out, None, nest + 1, false);
                self.ints.retain(|x| x.name != i);
                out.push("}".into());
            }
            8 => {
                out.push("{".into());
                self.block(out, ret, nest + 1, false);
                out.push("}".into());
            }
            _ => {
                // A return under a condition (varying, mostly): those pixels are done.
                let Some(rt) = ret else {
                    return self.statement(out, ret, nest);
                };
                let c = {
                    let u = self.rng.chance(0.2);
                    self.condition(u)
                };
                let e = self.result(rt);
                out.push(format!("if {} {{", c.s));
                out.push(format!("    return {};", e.s));
                out.push("}".into());
            }
        }
    }

    /// The statements of a nested block, indented, in a scope of their own.
    fn block(&mut self, out: &mut Vec<String>, ret: Option<Ty>, nest: u32, returns: bool) {
        self.scopes.push(Vec::new());
        let n = 1 + self.rng.below(3);
        let mut inner = Vec::new();
        for _ in 0..n {
            if self.budget <= 0 {
                break;
            }
            self.statement(&mut inner, ret, nest);
        }
        if returns && ret.is_some() && self.rng.chance(0.2) {
            let e = self.result(ret.unwrap_or(Ty::F));
            inner.push(format!("return {};", e.s));
        }
        if inner.is_empty() {
            let e = self.expr(Ty::F, 1);
            let name = self.fresh("t");
            inner.push(format!("let {name} = {};", e.s));
        }
        self.scopes.pop();
        out.extend(inner.into_iter().map(|l| format!("    {l}")));
    }

    fn declare(&mut self, name: String, e: &E, mutable: bool) {
        let var = Var {
            name,
            ty: e.ty,
            lo: e.lo,
            hi: e.hi,
            uniform: e.uniform && !self.varying_control,
            mutable,
        };
        if let Some(scope) = self.scopes.last_mut() {
            scope.push(var);
        }
    }

    fn mark_varying(&mut self, name: &str) {
        for v in self.scopes.iter_mut().flatten() {
            if v.name == name {
                v.uniform = false;
            }
        }
    }

    fn assign(&mut self, out: &mut Vec<String>, v: &Var) {
        let name = &v.name;
        if v.ty != Ty::F && self.rng.chance(0.4) {
            // Component assignment.
            let sw = match v.ty {
                Ty::V2 => *self.pick(&["x", "y", "yx"]),
                _ => *self.pick(&["x", "z", "xy", "zy"]),
            };
            let ty = if sw.len() == 1 { Ty::F } else { Ty::V2 };
            let e = self.expr(ty, 2);
            let e = self.fit(e, v.lo, v.hi);
            out.push(format!("{name}.{sw} = {};", e.s));
            if !e.uniform || self.varying_control {
                self.mark_varying(name);
            }
            return;
        }
        let op = *self.pick(&["=", "+=", "-=", "*=", "/="]);
        let e = if op == "/=" {
            self.divisor(2)
        } else {
            self.operand(v.ty, 2)
        };
        let (lo, hi) = match op {
            "=" => (e.lo, e.hi),
            "+=" => (v.lo + e.lo, v.hi + e.hi),
            "-=" => (v.lo - e.hi, v.hi - e.lo),
            "*=" => mul_iv((v.lo, v.hi), (e.lo, e.hi)),
            _ => {
                if e.lo > 0.0 || e.hi < 0.0 {
                    mul_iv((v.lo, v.hi), (1.0 / e.hi, 1.0 / e.lo))
                } else {
                    (f64::NEG_INFINITY, f64::INFINITY)
                }
            }
        };
        if op == "=" && e.ty != v.ty {
            // A scalar into a vector: broadcast with a constructor.
            let e = self.fit(e.clone(), v.lo, v.hi);
            out.push(format!("{name} = {}({});", v.ty.name(), e.s));
        } else if lo >= v.lo && hi <= v.hi {
            out.push(format!("{name} {op} {};", e.s));
        } else {
            let bin = &op[..op.len() - 1];
            let value = if bin.is_empty() {
                e.s.clone()
            } else {
                format!("{name} {bin} {}", e.s)
            };
            out.push(format!(
                "{name} = clamp({value}, {}, {});",
                lit(v.lo),
                lit(v.hi)
            ));
        }
        if !e.uniform || self.varying_control {
            self.mark_varying(name);
        }
    }

    /// A value of the result type.
    fn result(&mut self, ty: Ty) -> E {
        self.expr(ty, 3)
    }
}

/// The parameters one program may declare: (declaration, name, type, interval, uniform).
fn params(g: &mut Gen) -> Vec<String> {
    let mut decls = Vec::new();
    let mut add = |g: &mut Gen, decl: String, name: &str, ty: Ty, lo: f64, hi: f64, u: bool| {
        decls.push(decl);
        if let Some(scope) = g.scopes.last_mut() {
            scope.push(Var {
                name: name.into(),
                ty,
                lo,
                hi,
                uniform: u,
                mutable: false,
            });
        }
    };
    // At least one varying of each kind the program uses; each optional one with p = 0.6.
    let q = *g.pick(&[
        (-1.0, 1.0),
        (0.0, 1.0),
        (-4.0, 4.0),
        (0.25, 3.0),
        (-2.0, -0.5),
    ]);
    add(
        g,
        format!("varying q: float in [{}, {}]", q.0, q.1),
        "q",
        Ty::F,
        q.0,
        q.1,
        false,
    );
    if g.rng.chance(0.6) {
        add(
            g,
            "varying b: float in [0, 2]".into(),
            "b",
            Ty::F,
            0.0,
            2.0,
            false,
        );
    }
    if g.rng.chance(0.6) {
        let (decl, lo, hi) = match g.rng.below(3) {
            0 => ("varying N: vec3 in [-1, 1]", -1.0, 1.0),
            1 => ("varying N: vec3 unit", -1.0, 1.0),
            _ => ("varying N: vec3 length in [0.5, 1.5]", -1.5, 1.5),
        };
        add(g, decl.into(), "N", Ty::V3, lo, hi, false);
    }
    if g.rng.chance(0.4) {
        add(
            g,
            "varying w: vec2 in [-2, 2]".into(),
            "w",
            Ty::V2,
            -2.0,
            2.0,
            false,
        );
    }
    g.perspective = g.rng.chance(0.4);
    if g.perspective {
        add(
            g,
            "varying uv: vec2 in [0, 1] perspective".into(),
            "uv",
            Ty::V2,
            0.0,
            1.0,
            false,
        );
    }
    let k = (g.rng.below(5) as f64) * 0.25;
    add(
        g,
        format!("uniform k: float in [0, 1] = {}", lit(k)),
        "k",
        Ty::F,
        0.0,
        1.0,
        true,
    );
    let s = *g.pick(&[-0.5, 0.0, 1.5]);
    add(
        g,
        format!("uniform s: float = {s:?}"),
        "s",
        Ty::F,
        s,
        s,
        true,
    );
    if g.rng.chance(0.5) {
        add(
            g,
            "uniform L: vec3 unit = vec3(0.0, 0.6, 0.8)".into(),
            "L",
            Ty::V3,
            -1.0,
            1.0,
            true,
        );
    }
    if g.rng.chance(0.5) {
        let n = g.rng.below(5);
        decls.push(format!("uniform n: int in [0, 4] = {n}"));
        g.ints.push(IntVar {
            name: "n".into(),
            max: 4,
        });
    }
    g.flag = g.rng.chance(0.5);
    if g.flag {
        let v = g.rng.chance(0.5);
        decls.push(format!("uniform flag: bool = {v}"));
    }
    g.texture = g.rng.chance(0.1);
    if g.texture {
        decls.push("uniform tex: texture".into());
    }
    decls
}

/// A helper function of one or two parameters in [-2, 2] whose result lies in [-2, 2].
fn helper(g: &mut Gen, index: usize) -> (String, Helper) {
    let ret = if g.rng.chance(0.7) { Ty::F } else { Ty::V3 };
    let arity = 1 + g.rng.below(2);
    let params: Vec<Ty> = (0..arity)
        .map(|_| if g.rng.chance(0.7) { Ty::F } else { Ty::V3 })
        .collect();
    let name = format!("h{index}");
    let saved = std::mem::take(&mut g.scopes);
    let saved_ints = std::mem::take(&mut g.ints);
    let saved = (saved, g.texture, g.perspective, g.flag);
    g.texture = false;
    g.perspective = false;
    g.flag = false;
    g.in_helper = true;
    g.scopes.push(g.globals.clone());
    g.scopes.push(Vec::new());
    let mut sig = Vec::new();
    for (i, &t) in params.iter().enumerate() {
        let p = format!("p{i}");
        sig.push(format!("{p}: {}", t.name()));
        g.scopes[1].push(Var {
            name: p,
            ty: t,
            lo: -2.0,
            hi: 2.0,
            uniform: false,
            mutable: false,
        });
    }
    let mut body = Vec::new();
    let budget = g.budget;
    g.budget = 1 + g.rng.below(3) as i64;
    while g.budget > 0 {
        g.statement(&mut body, None, 1);
    }
    g.budget = budget;
    let e = g.expr(ret, 3);
    let e = g.fit(e, -2.0, 2.0);
    let text = if e.ty == ret {
        e.s
    } else {
        format!("{}({})", ret.name(), e.s)
    };
    body.push(format!("return {text};"));
    g.scopes = saved.0;
    g.ints = saved_ints;
    g.texture = saved.1;
    g.perspective = saved.2;
    g.flag = saved.3;
    g.in_helper = false;
    let mut s = format!("fn {name}({}) -> {} {{\n", sig.join(", "), ret.name());
    for l in body {
        s.push_str("    ");
        s.push_str(&l);
        s.push('\n');
    }
    s.push('}');
    (s, Helper { name, params, ret })
}

/// A file-level constant: `const cN = …;` (sometimes typed, sometimes an integer literal
/// where a float is meant), a uniform value every function sees.
fn constant_item(g: &mut Gen) -> String {
    let c = g.constant();
    let name = g.fresh("c");
    let text = if c.fract() == 0.0 && g.rng.chance(0.5) {
        // An integer literal where a float is expected is that float.
        format!("const {name}: float = {};", c as i64)
    } else if g.rng.chance(0.3) {
        format!("const {name}: float = {};", lit(c))
    } else {
        format!("const {name} = {};", lit(c))
    };
    g.globals.push(Var {
        name,
        ty: Ty::F,
        lo: c,
        hi: c,
        uniform: true,
        mutable: false,
    });
    text
}

/// One surface named `name`: its parameters, then 3 to 60 statements.
fn surface(g: &mut Gen, name: String) -> SurfaceText {
    g.scopes = vec![g.globals.clone(), Vec::new()];
    g.ints.clear();
    g.varying_control = false;
    let params = params(g);
    let output = if g.rng.chance(0.5) { Ty::F } else { Ty::V3 };
    // Mostly short programs, some long: 3..=60 statements.
    let total = if g.rng.chance(0.7) {
        3 + g.rng.below(10)
    } else {
        3 + g.rng.below(58)
    };
    g.budget = total as i64 - 1;
    let mut body = Vec::new();
    while g.budget > 0 {
        let mut lines = Vec::new();
        g.statement(&mut lines, Some(output), 0);
        body.push(lines.join("\n"));
    }
    let e = g.result(output);
    let e = if g.wild && g.rng.chance(0.2) {
        let w = g.wild_expr(output);
        E::new(format!("{} + {}", e.s, w.s), output, 0.0, 0.0, false)
    } else {
        e
    };
    body.push(format!("return {};", e.s));
    SurfaceText {
        name,
        params,
        output: output.name(),
        body,
    }
}

/// The program of `seed`: an imported file now and then, file-level functions and
/// constants, and one to three surfaces of 3 to 60 statements each.
pub fn generate(seed: u64) -> Program {
    let mut rng = Rng::new(seed);
    let wild = rng.chance(WILD_SHARE);
    let mut g = Gen {
        rng,
        wild,
        scopes: vec![Vec::new()],
        ints: Vec::new(),
        helpers: Vec::new(),
        texture: false,
        perspective: false,
        flag: false,
        next_name: 0,
        budget: 0,
        varying_control: false,
        in_helper: false,
        globals: Vec::new(),
    };
    // The imported file's items first: they may only use each other, while the root's
    // may use them.
    let mut library = Vec::new();
    if g.rng.chance(0.25) {
        for _ in 0..g.rng.below(3) {
            library.push(constant_item(&mut g));
        }
        for _ in 0..1 + g.rng.below(3) {
            let index = g.helpers.len();
            let (text, h) = helper(&mut g, index);
            library.push(text);
            g.helpers.push(h);
        }
    }
    let mut items = Vec::new();
    for _ in 0..g.rng.below(3) {
        items.push(constant_item(&mut g));
    }
    for _ in 0..g.rng.below(3) {
        let index = g.helpers.len();
        let (text, h) = helper(&mut g, index);
        items.push(text);
        g.helpers.push(h);
    }
    let count = match g.rng.below(20) {
        0 => 3,
        1..=3 => 2,
        _ => 1,
    };
    let surfaces = (0..count)
        .map(|i| {
            let name = if i == 0 {
                "gen".to_string()
            } else {
                format!("gen{}", i + 1)
            };
            surface(&mut g, name)
        })
        .collect();
    Program {
        seed,
        wild,
        library,
        helpers: items,
        surfaces,
    }
}
