//! The text form of microcode: the listing the compiler emits and the `.pxasm` assembly
//! language, one and the same, so that `parse_program(&format_program(&p)) == p`.
//!
//! ```text
//! ; an 8-bit add: z = x + y
//! .field x 0 8          ; name a bit range: `x[3]` is m3, and `--dump x` shows it
//! .field y 8 8
//! .field z 16 8
//! start:
//!     clc                   ; C = 0
//!     add  z[0], x[0], y[0] ; M[d] = A ^ B ^ C, C = majority(A, B, C)
//!     mov.u m40, #1         ; `.u`: write in every PE, ignoring the enable register
//! ```
//!
//! One instruction per line; `;` starts a comment; `name:` is a label. Operands: `mN` (memory
//! bit N) or `field[i]`; operand B may also be `q` (the QEE's next bit) or `#0` / `#1` (a
//! constant bit); a destination may also be `e` (the enable register) or `_` (none).
//! Mnemonics (bit `4A+2B+C` of a table is its output; every one keeps `C` unless it says):
//!
//! | text | f | g | meaning |
//! | --- | --- | --- | --- |
//! | `add d, a, b` | 0x96 | 0xe8 | `d = a + b + C`, C = carry out |
//! | `sub d, a, b` | 0x69 | 0xb2 | `d = a + ¬b + C` (C = 1: no borrow) |
//! | `cmp a, b` | 0x69 | 0xb2 | `sub` with no destination: C = (a ≥ b) after an n-bit run |
//! | `and`/`or`/`xor`/`andn d, a, b` | 0xc0/0xfc/0x3c/0x30 | 0xaa | logic (`andn`: a ∧ ¬b) |
//! | `sel d, a, b` | 0xe4 | 0xaa | `d = C ? a : b` |
//! | `mov d, s` | 0xf0 (s = mN) or 0xcc (s = q, #k) | 0xaa | copy |
//! | `not d, s` | 0x0f or 0x33 | 0xaa | complement |
//! | `ena s` | like `mov e, s` | 0xaa | masked: `E &= s`; `ena.u`: `E = s` |
//! | `clc` / `sec` | 0x00 | 0x00 / 0xff | clear / set carry |
//! | `ldc s` | 0x00 | 0xf0 or 0xcc | `C = s` |
//! | `nop [b]` | 0x00 | 0xaa | nothing (`nop q` skips a QEE bit) |
//! | `op f=.. g=.. d=.. a=.. b=..` | any | any | generic (defaults f=0 g=0xaa d=_ a=m0 b=#0) |
//!
//! Controller operations: `qee a=.. b=.. c=.. d=.. e=.. f=.. bits=N` loads the QEE with
//! `Ax + By + C + Dx² + Exy + Fy²` (absent coefficients are 0); `bstore mBASE, K` and
//! `bload mBASE, K` move a block between memory and store block K. `.field NAME START WIDTH
//! [signed]` names a bit range.

use super::isa::{Addr, Alu, Dst, Field, Instr, Note, NoteKind, Program, QeeLoad, SrcB, tt};
use std::collections::HashMap;
use std::fmt::{self, Write as _};

/// A place in assembly text: 1-based line and columns (`end_col` exclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AsmSpan {
    pub line: u32,
    pub col: u32,
    pub end_col: u32,
}

/// An assembly error with the place it refers to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AsmError {
    pub span: AsmSpan,
    pub message: String,
}

impl fmt::Display for AsmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.span.line, self.span.col, self.message)
    }
}

impl std::error::Error for AsmError {}

/// An assembled program with the source line of each instruction (to place later errors,
/// such as a [`super::isa::ProgramError`] against a particular machine).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Assembled {
    pub program: Program,
    /// `lines[i]` is the 1-based line of `program.instrs[i]`.
    pub lines: Vec<u32>,
}

/// Parses assembly text into a program; on failure, every error found (one per bad line).
pub fn parse_program(text: &str) -> Result<Program, Vec<AsmError>> {
    assemble(text).map(|a| a.program)
}

/// Parses assembly text, keeping each instruction's source line.
pub fn assemble(text: &str) -> Result<Assembled, Vec<AsmError>> {
    let mut p = Parser {
        program: Program::new(),
        lines: Vec::new(),
        fields: HashMap::new(),
        labels: HashMap::new(),
        errors: Vec::new(),
    };
    for (i, line) in text.lines().enumerate() {
        let line_no = u32::try_from(i + 1).unwrap_or(u32::MAX);
        if let Err(e) = p.line(line_no, line) {
            p.errors.push(e);
        }
    }
    if p.errors.is_empty() {
        Ok(Assembled {
            program: p.program,
            lines: p.lines,
        })
    } else {
        Err(p.errors)
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Ident(String),
    Num(i128),
    Punct(char),
}

#[derive(Debug, Clone)]
struct Token {
    tok: Tok,
    span: AsmSpan,
}

fn tokenize(line_no: u32, code: &[(usize, char)]) -> Result<Vec<Token>, AsmError> {
    let mut out = Vec::new();
    let mut i = 0;
    let col = |idx: usize| {
        code.get(idx).map_or_else(
            || code.last().map_or(1, |c| c.0 as u32 + 2),
            |c| c.0 as u32 + 1,
        )
    };
    let span = |a: usize, b: usize| AsmSpan {
        line: line_no,
        col: col(a),
        end_col: col(b),
    };
    while i < code.len() {
        let c = code[i].1;
        if c.is_whitespace() {
            i += 1;
        } else if c.is_ascii_alphabetic() || c == '_' || c == '.' {
            let start = i;
            while i < code.len()
                && (code[i].1.is_ascii_alphanumeric() || matches!(code[i].1, '_' | '.'))
            {
                i += 1;
            }
            let s: String = code[start..i].iter().map(|c| c.1).collect();
            out.push(Token {
                tok: Tok::Ident(s),
                span: span(start, i),
            });
        } else if c.is_ascii_digit()
            || (c == '-' && code.get(i + 1).is_some_and(|c| c.1.is_ascii_digit()))
        {
            let start = i;
            let neg = c == '-';
            if neg {
                i += 1;
            }
            let digits_start = i;
            while i < code.len() && code[i].1.is_ascii_alphanumeric() {
                i += 1;
            }
            let s: String = code[digits_start..i].iter().map(|c| c.1).collect();
            let parsed = if let Some(hex) = s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
                u128::from_str_radix(hex, 16).ok()
            } else if let Some(bin) = s.strip_prefix("0b") {
                u128::from_str_radix(bin, 2).ok()
            } else {
                s.parse::<u128>().ok()
            };
            let mag = parsed
                .filter(|&v| v <= i128::MAX as u128)
                .ok_or_else(|| AsmError {
                    span: span(start, i),
                    message: format!("`{}{s}` is not a number", if neg { "-" } else { "" }),
                })? as i128;
            out.push(Token {
                tok: Tok::Num(if neg { -mag } else { mag }),
                span: span(start, i),
            });
        } else if matches!(c, ',' | '=' | '#' | '[' | ']' | ':') {
            out.push(Token {
                tok: Tok::Punct(c),
                span: span(i, i + 1),
            });
            i += 1;
        } else {
            return Err(AsmError {
                span: span(i, i + 1),
                message: format!("unexpected character `{c}`"),
            });
        }
    }
    Ok(out)
}

struct Parser {
    program: Program,
    lines: Vec<u32>,
    fields: HashMap<String, Field>,
    labels: HashMap<String, u32>,
    errors: Vec<AsmError>,
}

/// A cursor over one line's tokens.
struct Cursor<'a> {
    toks: &'a [Token],
    pos: usize,
    /// AsmSpan just past the line's end, for "expected ..." at the end.
    end: AsmSpan,
}

impl<'a> Cursor<'a> {
    fn peek(&self) -> Option<&'a Token> {
        self.toks.get(self.pos)
    }
    fn next(&mut self) -> Option<&'a Token> {
        let t = self.toks.get(self.pos);
        self.pos += 1;
        t
    }
    fn here(&self) -> AsmSpan {
        self.peek().map_or(self.end, |t| t.span)
    }
    fn err<T>(&self, message: impl Into<String>) -> Result<T, AsmError> {
        Err(AsmError {
            span: self.here(),
            message: message.into(),
        })
    }
    fn punct(&mut self, c: char) -> Result<(), AsmError> {
        match self.peek() {
            Some(Token {
                tok: Tok::Punct(p), ..
            }) if *p == c => {
                self.pos += 1;
                Ok(())
            }
            _ => self.err(format!("expected `{c}`")),
        }
    }
    fn at_end(&self) -> bool {
        self.pos >= self.toks.len()
    }
    fn expect_end(&self) -> Result<(), AsmError> {
        if self.at_end() {
            Ok(())
        } else {
            self.err("unexpected text after the instruction")
        }
    }
    fn ident(&mut self, what: &str) -> Result<(&'a str, AsmSpan), AsmError> {
        match self.peek() {
            Some(Token {
                tok: Tok::Ident(s),
                span,
            }) => {
                self.pos += 1;
                Ok((s.as_str(), *span))
            }
            _ => self.err(format!("expected {what}")),
        }
    }
    fn number(&mut self, what: &str) -> Result<(i128, AsmSpan), AsmError> {
        match self.peek() {
            Some(Token {
                tok: Tok::Num(n),
                span,
            }) => {
                self.pos += 1;
                Ok((*n, *span))
            }
            _ => self.err(format!("expected {what}")),
        }
    }
}

/// An operand as written, before it is checked against the slot it fills.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Operand {
    Mem(Addr),
    Qee,
    Const(bool),
    Enable,
    Nothing,
}

fn is_reserved_name(s: &str) -> bool {
    matches!(s, "e" | "q" | "_")
        || (s.len() > 1 && s.starts_with('m') && s[1..].bytes().all(|b| b.is_ascii_digit()))
}

impl Parser {
    fn line(&mut self, line_no: u32, line: &str) -> Result<(), AsmError> {
        let chars: Vec<(usize, char)> = line.chars().enumerate().collect();
        let (code, comment) = match chars.iter().position(|c| c.1 == ';') {
            Some(i) => (
                &chars[..i],
                Some(
                    chars[i + 1..]
                        .iter()
                        .map(|c| c.1)
                        .collect::<String>()
                        .trim()
                        .to_string(),
                ),
            ),
            None => (&chars[..], None),
        };
        let toks = tokenize(line_no, code)?;
        let end_col = chars.len() as u32 + 1;
        let mut cur = Cursor {
            toks: &toks,
            pos: 0,
            end: AsmSpan {
                line: line_no,
                col: end_col,
                end_col: end_col + 1,
            },
        };
        // A label: `name:`
        if let (
            Some(Token {
                tok: Tok::Ident(name),
                span,
            }),
            Some(Token {
                tok: Tok::Punct(':'),
                ..
            }),
        ) = (toks.first(), toks.get(1))
        {
            if name.starts_with('.') || is_reserved_name(name) {
                return Err(AsmError {
                    span: *span,
                    message: format!("`{name}` cannot be a label"),
                });
            }
            if let Some(prev) = self.labels.insert(name.clone(), line_no) {
                return Err(AsmError {
                    span: *span,
                    message: format!("label `{name}` is already defined on line {prev}"),
                });
            }
            self.program.label(name.clone());
            cur.pos = 2;
        }
        let before = self.program.instrs.len();
        if !cur.at_end() {
            self.statement(&mut cur)?;
        }
        let emitted = self.program.instrs.len() > before;
        if emitted {
            self.lines.push(line_no);
        }
        if let Some(text) = comment {
            if emitted {
                self.program.trailing(text);
            } else {
                self.program.comment(text);
            }
        }
        Ok(())
    }

    fn statement(&mut self, cur: &mut Cursor) -> Result<(), AsmError> {
        let (word, word_span) = cur.ident("an instruction")?;
        let (mnemonic, unmasked) = match word.strip_suffix(".u") {
            Some(m) if !m.is_empty() => (m, true),
            _ => (word, false),
        };
        let bad_u = |what: &str| AsmError {
            span: word_span,
            message: format!("`{what}` has no unmasked form (`.u`)"),
        };
        let alu = match mnemonic {
            ".field" => {
                if unmasked {
                    return Err(bad_u(".field"));
                }
                return self.field(cur);
            }
            "qee" | "bstore" | "bload" => {
                if unmasked {
                    return Err(bad_u(mnemonic));
                }
                return self.controller(mnemonic, cur);
            }
            "add" | "sub" | "and" | "or" | "xor" | "andn" | "sel" => {
                let (f, g) = match mnemonic {
                    "add" => (tt::SUM, tt::CARRY),
                    "sub" => (tt::DIFF, tt::NO_BORROW),
                    "and" => (tt::AND, tt::C),
                    "or" => (tt::OR, tt::C),
                    "xor" => (tt::XOR, tt::C),
                    "andn" => (tt::ANDN, tt::C),
                    _ => (tt::SEL, tt::C),
                };
                let d = self.dst(cur)?;
                cur.punct(',')?;
                let a = self.src_a(cur)?;
                cur.punct(',')?;
                let b = self.src_b(cur)?;
                Alu::new(f, g, d, a, b)
            }
            "cmp" => {
                let a = self.src_a(cur)?;
                cur.punct(',')?;
                let b = self.src_b(cur)?;
                Alu::new(tt::DIFF, tt::NO_BORROW, Dst::None, a, b)
            }
            "mov" | "not" | "ena" => {
                let d = if mnemonic == "ena" {
                    Dst::Enable
                } else {
                    let d = self.dst(cur)?;
                    cur.punct(',')?;
                    d
                };
                let (fa, fb) = if mnemonic == "not" {
                    (tt::NOT_A, 0x33)
                } else {
                    (tt::A, tt::B)
                };
                match self.src_b(cur)? {
                    SrcB::Mem(a) => Alu::new(fa, tt::C, d, a, SrcB::Const(false)),
                    b => Alu::new(fb, tt::C, d, 0, b),
                }
            }
            "clc" | "sec" => Alu::new(
                tt::ZERO,
                if mnemonic == "clc" { tt::ZERO } else { tt::ONE },
                Dst::None,
                0,
                SrcB::Const(false),
            ),
            "ldc" => match self.src_b(cur)? {
                SrcB::Mem(a) => Alu::new(tt::ZERO, tt::A, Dst::None, a, SrcB::Const(false)),
                b => Alu::new(tt::ZERO, tt::B, Dst::None, 0, b),
            },
            "nop" => {
                let b = if cur.at_end() {
                    SrcB::Const(false)
                } else {
                    self.src_b(cur)?
                };
                Alu::new(tt::ZERO, tt::C, Dst::None, 0, b)
            }
            "op" => self.generic(cur)?,
            _ => {
                return Err(AsmError {
                    span: word_span,
                    message: format!("unknown instruction `{word}`"),
                });
            }
        };
        cur.expect_end()?;
        self.program
            .alu(if unmasked { alu.unmasked() } else { alu });
        Ok(())
    }

    fn generic(&mut self, cur: &mut Cursor) -> Result<Alu, AsmError> {
        let mut alu = Alu::new(tt::ZERO, tt::C, Dst::None, 0, SrcB::Const(false));
        let mut seen = Vec::new();
        while !cur.at_end() {
            let (key, span) = cur.ident("a field `f=`, `g=`, `d=`, `a=` or `b=`")?;
            if seen.contains(&key) {
                return Err(AsmError {
                    span,
                    message: format!("`{key}` is given twice"),
                });
            }
            seen.push(key);
            cur.punct('=')?;
            match key {
                "f" | "g" => {
                    let (v, span) = cur.number("a truth table (0x00..0xff)")?;
                    let v = u8::try_from(v).map_err(|_| AsmError {
                        span,
                        message: format!("truth table {v} is not in 0..=255"),
                    })?;
                    if key == "f" {
                        alu.f = v;
                    } else {
                        alu.g = v;
                    }
                }
                "d" => alu.d = self.dst(cur)?,
                "a" => alu.a = self.src_a(cur)?,
                "b" => alu.b = self.src_b(cur)?,
                _ => {
                    return Err(AsmError {
                        span,
                        message: format!("unknown field `{key}` (expected f, g, d, a or b)"),
                    });
                }
            }
        }
        Ok(alu)
    }

    fn controller(&mut self, mnemonic: &str, cur: &mut Cursor) -> Result<(), AsmError> {
        if mnemonic == "qee" {
            let mut coeffs = [0i64; 6];
            let mut bits = None;
            let mut seen = Vec::new();
            while !cur.at_end() {
                let (key, span) = cur.ident("a coefficient `a=`..`f=` or `bits=`")?;
                if seen.contains(&key) {
                    return Err(AsmError {
                        span,
                        message: format!("`{key}` is given twice"),
                    });
                }
                seen.push(key);
                cur.punct('=')?;
                let (v, vspan) = cur.number("an integer")?;
                let slot = match key {
                    "a" => 0,
                    "b" => 1,
                    "c" => 2,
                    "d" => 3,
                    "e" => 4,
                    "f" => 5,
                    "bits" => {
                        bits = Some(
                            u8::try_from(v)
                                .ok()
                                .filter(|&b| (1..=64).contains(&b))
                                .ok_or_else(|| AsmError {
                                    span: vspan,
                                    message: format!("bits={v} is not in 1..=64"),
                                })?,
                        );
                        continue;
                    }
                    _ => {
                        return Err(AsmError {
                            span,
                            message: format!("unknown QEE field `{key}` (expected a..f or bits)"),
                        });
                    }
                };
                coeffs[slot] = i64::try_from(v).map_err(|_| AsmError {
                    span: vspan,
                    message: format!("coefficient {v} does not fit in 64 bits"),
                })?;
            }
            let Some(bits) = bits else {
                return cur.err("`qee` needs `bits=N`, the number of bits the expression delivers");
            };
            self.program.load_qee(QeeLoad { coeffs, bits });
            return Ok(());
        }
        let base = self.src_a(cur)?;
        cur.punct(',')?;
        let (k, span) = cur.number("a store block number")?;
        let block = u16::try_from(k).map_err(|_| AsmError {
            span,
            message: format!("store block {k} is not in 0..=65535"),
        })?;
        cur.expect_end()?;
        self.program.instrs.push(if mnemonic == "bstore" {
            Instr::StoreBlock { base, block }
        } else {
            Instr::LoadBlock { base, block }
        });
        Ok(())
    }

    fn field(&mut self, cur: &mut Cursor) -> Result<(), AsmError> {
        let (name, span) = cur.ident("a field name")?;
        if is_reserved_name(name) || name.starts_with('.') {
            return Err(AsmError {
                span,
                message: format!("`{name}` is reserved and cannot name a field"),
            });
        }
        if self.fields.contains_key(name) {
            return Err(AsmError {
                span,
                message: format!("field `{name}` is already defined"),
            });
        }
        let (start, sspan) = cur.number("the field's first bit")?;
        let start = Addr::try_from(start).map_err(|_| AsmError {
            span: sspan,
            message: format!("bit {start} is not in 0..=65535"),
        })?;
        let (width, wspan) = cur.number("the field's width in bits")?;
        let width = u16::try_from(width)
            .ok()
            .filter(|w| (1..=64).contains(w))
            .ok_or_else(|| AsmError {
                span: wspan,
                message: format!("width {width} is not in 1..=64"),
            })?;
        if start as u32 + width as u32 > u32::from(Addr::MAX) + 1 {
            return Err(AsmError {
                span: wspan,
                message: "the field runs past the largest address".into(),
            });
        }
        let signed = match cur.peek() {
            None => false,
            Some(Token {
                tok: Tok::Ident(s), ..
            }) if s == "signed" => {
                cur.next();
                true
            }
            Some(Token {
                tok: Tok::Ident(s), ..
            }) if s == "unsigned" => {
                cur.next();
                false
            }
            _ => return cur.err("expected `signed`, `unsigned` or the end of the line"),
        };
        cur.expect_end()?;
        let field = Field {
            name: name.to_string(),
            start,
            width,
            signed,
        };
        self.fields.insert(name.to_string(), field.clone());
        self.program.fields.push(field);
        Ok(())
    }

    fn operand(&self, cur: &mut Cursor) -> Result<(Operand, AsmSpan), AsmError> {
        let here = cur.here();
        match cur.next().map(|t| &t.tok) {
            Some(Tok::Punct('#')) => match cur.next() {
                Some(Token {
                    tok: Tok::Num(0), ..
                }) => Ok((Operand::Const(false), here)),
                Some(Token {
                    tok: Tok::Num(1), ..
                }) => Ok((Operand::Const(true), here)),
                _ => Err(AsmError {
                    span: here,
                    message: "a constant bit is `#0` or `#1`".into(),
                }),
            },
            Some(Tok::Ident(s)) => match s.as_str() {
                "q" => Ok((Operand::Qee, here)),
                "e" => Ok((Operand::Enable, here)),
                "_" => Ok((Operand::Nothing, here)),
                s if is_reserved_name(s) => s[1..]
                    .parse::<Addr>()
                    .map(|a| (Operand::Mem(a), here))
                    .map_err(|_| AsmError {
                        span: here,
                        message: format!("address `{s}` is not in m0..m65535"),
                    }),
                name => {
                    let Some(field) = self.fields.get(name) else {
                        return Err(AsmError {
                            span: here,
                            message: format!(
                                "unknown operand `{name}` (expected mN, a field `name[i]`, q, e, _, #0 or #1)"
                            ),
                        });
                    };
                    let bit = if matches!(
                        cur.peek(),
                        Some(Token {
                            tok: Tok::Punct('['),
                            ..
                        })
                    ) {
                        cur.next();
                        let (i, ispan) = cur.number("a bit index")?;
                        cur.punct(']')?;
                        if i < 0 || i >= i128::from(field.width) {
                            return Err(AsmError {
                                span: ispan,
                                message: format!(
                                    "bit {i} is outside field `{name}` (0..{})",
                                    field.width
                                ),
                            });
                        }
                        i as u16
                    } else if field.width == 1 {
                        0
                    } else {
                        return cur.err(format!(
                            "field `{name}` has {} bits: write `{name}[i]`",
                            field.width
                        ));
                    };
                    Ok((Operand::Mem(field.start + bit), here))
                }
            },
            _ => Err(AsmError {
                span: here,
                message: "expected an operand (mN, a field `name[i]`, q, e, _, #0 or #1)".into(),
            }),
        }
    }

    fn src_a(&self, cur: &mut Cursor) -> Result<Addr, AsmError> {
        match self.operand(cur)? {
            (Operand::Mem(a), _) => Ok(a),
            (_, span) => Err(AsmError {
                span,
                message: "operand A must be a memory bit (mN or field[i])".into(),
            }),
        }
    }

    fn src_b(&self, cur: &mut Cursor) -> Result<SrcB, AsmError> {
        match self.operand(cur)? {
            (Operand::Mem(a), _) => Ok(SrcB::Mem(a)),
            (Operand::Qee, _) => Ok(SrcB::Qee),
            (Operand::Const(c), _) => Ok(SrcB::Const(c)),
            (_, span) => Err(AsmError {
                span,
                message: "operand B must be a memory bit, q, #0 or #1".into(),
            }),
        }
    }

    fn dst(&self, cur: &mut Cursor) -> Result<Dst, AsmError> {
        match self.operand(cur)? {
            (Operand::Mem(a), _) => Ok(Dst::Mem(a)),
            (Operand::Enable, _) => Ok(Dst::Enable),
            (Operand::Nothing, _) => Ok(Dst::None),
            (_, span) => Err(AsmError {
                span,
                message: "a destination is a memory bit, e or _".into(),
            }),
        }
    }
}

fn fmt_b(b: SrcB) -> String {
    match b {
        SrcB::Mem(a) => format!("m{a}"),
        SrcB::Qee => "q".into(),
        SrcB::Const(c) => format!("#{}", c as u8),
    }
}

fn fmt_d(d: Dst) -> String {
    match d {
        Dst::Mem(a) => format!("m{a}"),
        Dst::Enable => "e".into(),
        Dst::None => "_".into(),
    }
}

/// The mnemonic form of an ALU instruction (without the `.u` suffix); the generic `op` form
/// when no mnemonic says exactly this instruction.
pub fn format_alu(alu: &Alu) -> String {
    let u = if alu.unmasked { ".u" } else { "" };
    let Alu { f, g, a, b, d, .. } = *alu;
    let zero_b = b == SrcB::Const(false);
    let b_not_mem = !matches!(b, SrcB::Mem(_));
    let three = match (f, g) {
        (tt::SUM, tt::CARRY) => Some("add"),
        (tt::DIFF, tt::NO_BORROW) if d == Dst::None => return format!("cmp{u} m{a}, {}", fmt_b(b)),
        (tt::DIFF, tt::NO_BORROW) => Some("sub"),
        (tt::AND, tt::C) => Some("and"),
        (tt::OR, tt::C) => Some("or"),
        (tt::XOR, tt::C) => Some("xor"),
        (tt::ANDN, tt::C) => Some("andn"),
        (tt::SEL, tt::C) => Some("sel"),
        _ => None,
    };
    if let Some(name) = three {
        return format!("{name}{u} {}, m{a}, {}", fmt_d(d), fmt_b(b));
    }
    let copy = |name: &str, src: String| {
        if name == "mov" && d == Dst::Enable {
            format!("ena{u} {src}")
        } else {
            format!("{name}{u} {}, {src}", fmt_d(d))
        }
    };
    match (f, g) {
        (tt::A, tt::C) if zero_b => return copy("mov", format!("m{a}")),
        (tt::B, tt::C) if a == 0 && b_not_mem => return copy("mov", fmt_b(b)),
        (tt::NOT_A, tt::C) if zero_b => return copy("not", format!("m{a}")),
        (0x33, tt::C) if a == 0 && b_not_mem => return copy("not", fmt_b(b)),
        _ => {}
    }
    if f == tt::ZERO && d == Dst::None {
        match g {
            tt::ZERO if a == 0 && zero_b => return format!("clc{u}"),
            tt::ONE if a == 0 && zero_b => return format!("sec{u}"),
            tt::A if zero_b => return format!("ldc{u} m{a}"),
            tt::B if a == 0 && b_not_mem => return format!("ldc{u} {}", fmt_b(b)),
            tt::C if a == 0 && zero_b => return format!("nop{u}"),
            tt::C if a == 0 => return format!("nop{u} {}", fmt_b(b)),
            _ => {}
        }
    }
    format!(
        "op{u} f=0x{f:02x} g=0x{g:02x} d={} a=m{a} b={}",
        fmt_d(d),
        fmt_b(b)
    )
}

/// The text of one operation (`qee` needs the program for its coefficients).
pub fn format_instr(program: &Program, instr: &Instr) -> String {
    match instr {
        Instr::Alu(alu) => format_alu(alu),
        Instr::LoadQee(q) => match program.qee.get(*q as usize) {
            Some(load) => {
                let mut s = String::from("qee");
                for (name, c) in ["a", "b", "c", "d", "e", "f"].iter().zip(load.coeffs) {
                    if c != 0 {
                        let _ = write!(s, " {name}={c}");
                    }
                }
                let _ = write!(s, " bits={}", load.bits);
                s
            }
            // Not representable: a dangling QEE index (such a program does not validate).
            None => format!("qee bits=0 ; missing expression {q}"),
        },
        Instr::StoreBlock { base, block } => format!("bstore m{base}, {block}"),
        Instr::LoadBlock { base, block } => format!("bload m{base}, {block}"),
    }
}

fn one_line(text: &str) -> String {
    text.replace(['\n', '\r'], " ").trim().to_string()
}

/// The listing of a program: fields first, then each instruction on its own line with its
/// labels and comments, indented by four spaces. Parses back to the same program.
pub fn format_program(program: &Program) -> String {
    let mut out = String::new();
    for f in &program.fields {
        let _ = writeln!(
            out,
            ".field {} {} {}{}",
            f.name,
            f.start,
            f.width,
            if f.signed { " signed" } else { "" }
        );
    }
    let mut notes = program.notes.iter().peekable();
    for at in 0..=program.instrs.len() {
        let mut trailing = Vec::new();
        while let Some(n) = notes.next_if(|n| n.at as usize <= at) {
            match &n.kind {
                NoteKind::Label(l) => {
                    let _ = writeln!(out, "{l}:");
                }
                NoteKind::Comment(c) => {
                    let c = one_line(c);
                    let _ = writeln!(
                        out,
                        "{}",
                        if c.is_empty() {
                            ";".to_string()
                        } else {
                            format!("; {c}")
                        }
                    );
                }
                NoteKind::Trailing(t) => trailing.push(one_line(t)),
            }
        }
        let Some(instr) = program.instrs.get(at) else {
            // Trailing notes with nothing to trail become comment lines.
            for t in trailing {
                let _ = writeln!(out, "; {t}");
            }
            break;
        };
        let text = format_instr(program, instr);
        if trailing.is_empty() {
            let _ = writeln!(out, "    {text}");
        } else {
            let _ = writeln!(out, "    {text:<32} ; {}", trailing.join(" ; "));
        }
    }
    out
}

/// Notes in the canonical order the parser produces (labels and comments before their
/// instruction, one trailing comment after it), so `format`→`parse` is the identity on them.
pub fn notes_are_canonical(program: &Program) -> bool {
    let mut last: Option<&Note> = None;
    let mut trailing_at = std::collections::HashSet::new();
    for n in &program.notes {
        if let Some(prev) = last
            && (n.at < prev.at || (n.at == prev.at && matches!(prev.kind, NoteKind::Trailing(_))))
        {
            return false;
        }
        if let NoteKind::Trailing(t) = &n.kind
            && (n.at as usize >= program.instrs.len()
                || !trailing_at.insert(n.at)
                || t.contains(';'))
        {
            return false;
        }
        last = Some(n);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mnemonics_parse_to_tables() {
        let p = parse_program(
            ".field x 0 8\n.field y 8 8 signed\nstart: clc ; go\n add m16, x[0], y[0]\n sub.u _, m1, #1\n cmp m1, q\n mov e, m3\n ena.u #1\n mov m4, q\n not m5, m6\n ldc m7\n sec\n nop q\n op f=0x12 g=0x34 d=m9 b=q\n sel m1, m2, m3\n qee a=1 c=-5 bits=12\n bstore m32, 5\n bload m0, 127\n",
        )
        .unwrap();
        assert_eq!(p.fields.len(), 2);
        assert_eq!(
            p.instrs[1],
            Instr::Alu(Alu::new(tt::SUM, tt::CARRY, Dst::Mem(16), 0, SrcB::Mem(8)))
        );
        assert_eq!(
            p.instrs[2],
            Instr::Alu(
                Alu::new(tt::DIFF, tt::NO_BORROW, Dst::None, 1, SrcB::Const(true)).unmasked()
            )
        );
        assert_eq!(
            p.instrs[4],
            Instr::Alu(Alu::new(tt::A, tt::C, Dst::Enable, 3, SrcB::Const(false)))
        );
        assert_eq!(
            p.instrs[5],
            Instr::Alu(Alu::new(tt::B, tt::C, Dst::Enable, 0, SrcB::Const(true)).unmasked())
        );
        assert_eq!(
            p.instrs[11],
            Instr::Alu(Alu::new(0x12, 0x34, Dst::Mem(9), 0, SrcB::Qee))
        );
        assert_eq!(
            p.qee[0],
            QeeLoad {
                coeffs: [1, 0, -5, 0, 0, 0],
                bits: 12
            }
        );
        assert_eq!(
            p.instrs[15],
            Instr::LoadBlock {
                base: 0,
                block: 127
            }
        );
        let text = format_program(&p);
        assert_eq!(parse_program(&text).unwrap(), p, "{text}");
        assert!(text.contains("ena.u #1"), "{text}");
        assert!(text.contains("cmp m1, q"), "{text}");
    }

    #[test]
    fn errors_have_line_and_column() {
        let cases = [
            ("add m1, m2", "2:11", "expected `,`"),
            ("frob m1", "2:1", "unknown instruction"),
            ("add m1, q, m2", "2:9", "operand A"),
            ("mov m70000, m1", "2:5", "not in"),
            ("mov m1, x", "2:9", "unknown operand"),
            ("op f=0x100", "2:6", "not in 0..=255"),
            ("qee a=1", "2:8", "bits="),
            ("mov m1, #2", "2:9", "#0"),
            ("mov m1, m2 m3", "2:12", "unexpected text"),
            ("add m1, m2, m3 $", "2:16", "unexpected character"),
            ("l:", "2:1", "already defined"),
            ("bstore m0, -1", "2:12", "store block"),
        ];
        for (line, at, msg) in cases {
            let text = format!("l:\n{line}\n");
            let errs = parse_program(&text).unwrap_err();
            let e = errs[0].to_string();
            assert!(e.starts_with(at) && e.contains(msg), "{line}: got {e}");
        }
    }

    #[test]
    fn never_panics_on_garbage() {
        for s in [
            "",
            ";",
            ":",
            "::",
            "#",
            "-",
            "- 1",
            "[",
            "m",
            "x[",
            ".field",
            ".field x 0 0",
            ".field m3 0 1",
            "qee bits=65",
            "op a=",
            "\u{1F600}",
            "a: b: c",
            "mov e,",
            "9999999999999999999999999999999999999999",
        ] {
            let _ = parse_program(s);
        }
    }
}
