//! The assembler round trip: any program (every operation kind, any truth-table pair,
//! fields, labels, comments) formats to text that parses back to the same program; and the
//! parser returns errors, never panics, on any text.

use ppsl_compiler::arch::asm::{format_program, parse_program};
use ppsl_compiler::arch::isa::{
    Alu, Dst, Field, Instr, Note, NoteKind, Program, QeeLoad, SrcB, tt,
};
use proptest::prelude::*;

fn src_b() -> impl Strategy<Value = SrcB> {
    prop_oneof![
        (0u16..300).prop_map(SrcB::Mem),
        Just(SrcB::Qee),
        any::<bool>().prop_map(SrcB::Const)
    ]
}

fn dst() -> impl Strategy<Value = Dst> {
    prop_oneof![
        (0u16..300).prop_map(Dst::Mem),
        Just(Dst::Enable),
        Just(Dst::None)
    ]
}

fn tables() -> impl Strategy<Value = (u8, u8)> {
    prop_oneof![
        proptest::sample::select(vec![
            (tt::SUM, tt::CARRY),
            (tt::DIFF, tt::NO_BORROW),
            (tt::AND, tt::C),
            (tt::OR, tt::C),
            (tt::XOR, tt::C),
            (tt::ANDN, tt::C),
            (tt::SEL, tt::C),
            (tt::A, tt::C),
            (tt::B, tt::C),
            (tt::NOT_A, tt::C),
            (0x33, tt::C),
            (tt::ZERO, tt::ZERO),
            (tt::ZERO, tt::ONE),
            (tt::ZERO, tt::A),
            (tt::ZERO, tt::B),
            (tt::ZERO, tt::C),
        ]),
        (any::<u8>(), any::<u8>()),
    ]
}

fn alu() -> impl Strategy<Value = Alu> {
    // Address 0 and constant #0 often, so the mnemonic forms (which want them) come up.
    let addr = prop_oneof![Just(0u16), 0u16..300, Just(u16::MAX)];
    (
        tables(),
        addr,
        prop_oneof![Just(SrcB::Const(false)), src_b()],
        dst(),
        any::<bool>(),
    )
        .prop_map(|((f, g), a, b, d, unmasked)| Alu {
            f,
            g,
            a,
            b,
            d,
            unmasked,
        })
}

fn text() -> impl Strategy<Value = String> + Clone {
    "[a-zA-Z0-9 ,.()=+*;-]{0,20}".prop_map(|s| s.trim().to_string())
}

#[derive(Debug, Clone)]
enum Item {
    Op(Instr, Option<QeeLoad>, Option<String>),
    Label(String),
    Comment(String),
}

fn item() -> impl Strategy<Value = Item> {
    let trailing = proptest::option::of(text());
    prop_oneof![
        8 => (alu(), trailing.clone()).prop_map(|(a, t)| Item::Op(Instr::Alu(a), None, t)),
        1 => (proptest::array::uniform6(any::<i64>()), 1u8..=64, trailing.clone())
            .prop_map(|(coeffs, bits, t)| Item::Op(Instr::LoadQee(0), Some(QeeLoad { coeffs, bits }), t)),
        1 => (any::<u16>(), any::<u16>(), any::<bool>(), trailing).prop_map(|(base, block, store, t)| {
            let i = if store { Instr::StoreBlock { base, block } } else { Instr::LoadBlock { base, block } };
            Item::Op(i, None, t)
        }),
        1 => "[a-z][a-z0-9_]{0,8}".prop_map(|l| Item::Label(format!("l_{l}"))),
        1 => text().prop_map(Item::Comment),
    ]
}

fn program(items: Vec<Item>, fields: Vec<(u16, u16, bool)>) -> Program {
    let mut p = Program::new();
    let mut labels = std::collections::HashSet::new();
    for it in items {
        match it {
            Item::Op(instr, q, t) => {
                match q {
                    Some(q) => {
                        p.load_qee(q);
                    }
                    None => p.instrs.push(instr),
                }
                if let Some(t) = t {
                    p.trailing(t);
                }
            }
            Item::Label(l) => {
                if labels.insert(l.clone()) {
                    p.label(l);
                }
            }
            Item::Comment(c) => {
                p.comment(c);
            }
        }
    }
    for (i, (start, width, signed)) in fields.into_iter().enumerate() {
        p.fields.push(Field {
            name: format!("f{i}"),
            start,
            width,
            signed,
        });
    }
    p
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn format_then_parse_is_identity(
        items in proptest::collection::vec(item(), 0..40),
        fields in proptest::collection::vec((0u16..1000, 1u16..=64, any::<bool>()), 0..4),
    ) {
        let p = program(items, fields);
        let text = format_program(&p);
        let back = parse_program(&text).map_err(|e| TestCaseError::fail(format!("{e:?}\n{text}")))?;
        prop_assert_eq!(back, p, "{}", text);
    }

    #[test]
    fn parser_never_panics(s in "\\PC{0,60}") {
        let _ = parse_program(&s);
    }

    #[test]
    fn parser_never_panics_on_near_misses(s in "(add|mov|qee|op|ena|\\.field|bstore|l:|x\\[) ?[mqe_#0-9xa-f=,\\[\\] .-]{0,20}") {
        let _ = parse_program(&s);
    }
}

#[test]
fn note_order_is_kept() {
    let mut p = Program::new();
    p.comment("head").label("top");
    p.alu(Alu::new(tt::SUM, tt::CARRY, Dst::Mem(1), 2, SrcB::Mem(3)))
        .trailing("sum");
    p.comment("tail");
    assert_eq!(parse_program(&format_program(&p)).unwrap(), p);
    assert_eq!(
        p.notes[3],
        Note {
            at: 1,
            kind: NoteKind::Comment("tail".into())
        }
    );
}
