//! Property tests of the `.pfs` assembler: it never panics, and printing a stream
//! then parsing it back gives the same stream.

use pfman_diag::FileId;
use pfman_sim::asm::{assemble, lower, parse, print_asm_file, print_stream};
use pfman_sim::*;
use proptest::prelude::*;

fn fmt() -> impl Strategy<Value = Format> {
    prop_oneof![
        (any::<bool>(), 0u32..70, -300i32..300)
            .prop_map(|(s, z, e)| Format::Fixed(FixedFmt::new(s, z, e))),
        (0u32..10, 0u32..26).prop_map(|(e, f)| Format::Float(FloatFmt::new(e, f))),
    ]
}

fn field() -> impl Strategy<Value = Field> {
    (0u32..3000, 0u32..70, fmt()).prop_map(|(addr, width, fmt)| Field { addr, width, fmt })
}

fn imm() -> impl Strategy<Value = Imm> {
    let v = prop_oneof![
        any::<i64>().prop_map(ImmValue::Int),
        any::<u64>().prop_map(ImmValue::Bits),
        any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(ImmValue::Real),
    ];
    (v, proptest::option::of(fmt())).prop_map(|(value, fmt)| Imm { value, fmt })
}

fn operand() -> impl Strategy<Value = Operand> {
    prop_oneof![
        field().prop_map(Operand::Field),
        imm().prop_map(Operand::Imm)
    ]
}

fn name() -> impl Strategy<Value = String> {
    "[a-z_][a-z0-9_]{0,6}"
}

fn instr() -> impl Strategy<Value = Instr> {
    let un = (prop::sample::select(UnOp::ALL.to_vec()), field(), operand())
        .prop_map(|(op, d, a)| Instr::Un { op, d, a });
    let bin = (
        prop::sample::select(BinOp::ALL.to_vec()),
        field(),
        operand(),
        operand(),
    )
        .prop_map(|(op, d, a, b)| Instr::Bin { op, d, a, b });
    let cmp = (
        prop::sample::select(CmpOp::ALL.to_vec()),
        field(),
        operand(),
        operand(),
    )
        .prop_map(|(op, d, a, b)| Instr::Cmp { op, d, a, b });
    let shift = (
        any::<bool>(),
        field(),
        operand(),
        prop_oneof![
            any::<u32>().prop_map(ShiftAmount::Imm),
            field().prop_map(ShiftAmount::Field)
        ],
    )
        .prop_map(|(l, d, a, amount)| Instr::Shift {
            op: if l { ShiftOp::Shl } else { ShiftOp::Shr },
            d,
            a,
            amount,
        });
    let misc = prop_oneof![
        (field(), operand()).prop_map(|(d, a)| Instr::Mov { d, a }),
        (field(), operand(), any::<bool>()).prop_map(|(d, a, w)| Instr::Cvt {
            d,
            a,
            mode: if w { CvtMode::Wrap } else { CvtMode::Round }
        }),
        (field(), operand(), operand(), operand()).prop_map(|(d, c, a, b)| Instr::Sel {
            d,
            c,
            a,
            b
        }),
        (field(), [imm(), imm(), imm()]).prop_map(|(d, coef)| Instr::Lin { d, coef }),
        (field(), [imm(), imm(), imm(), imm(), imm(), imm()])
            .prop_map(|(d, coef)| Instr::Quad { d, coef }),
        field().prop_map(|f| Instr::EnAnd { f }),
        field().prop_map(|f| Instr::EnSave { f }),
        field().prop_map(|f| Instr::EnRestore { f }),
        field().prop_map(|f| Instr::EnElse { f }),
        Just(Instr::EnAll),
        Just(Instr::Any),
        any::<u32>().prop_map(|n| Instr::SkipNone { n }),
        (name(), prop::collection::vec(field(), 1..4))
            .prop_map(|(name, fields)| Instr::Out { name, fields }),
        (".{0,12}", prop::collection::vec(field(), 0..3))
            .prop_map(|(text, fields)| Instr::Print { text, fields }),
        (field(), 0u32..5000, 0u32..70).prop_map(|(d, addr, width)| Instr::Load {
            d,
            src: BackingField { addr, width }
        }),
        (field(), 0u32..5000, 0u32..70).prop_map(|(a, addr, width)| Instr::Store {
            dst: BackingField { addr, width },
            a
        }),
    ];
    prop_oneof![un, bin, cmp, shift, misc]
}

/// Text that looks like `.pfs` often enough to reach deep into the parser.
fn pfs_like() -> impl Strategy<Value = String> {
    let tok = prop_oneof![
        Just("m[".to_string()),
        Just("b[".to_string()),
        Just("]".to_string()),
        Just(":".to_string()),
        Just(", ".to_string()),
        Just("#".to_string()),
        Just("#-".to_string()),
        Just("#0x".to_string()),
        Just("s.fixed<".to_string()),
        Just("u.fixed<".to_string()),
        Just("float<".to_string()),
        Just(">".to_string()),
        Just("let ".to_string()),
        Just(" = ".to_string()),
        Just("\"".to_string()),
        Just("\\".to_string()),
        Just(";".to_string()),
        Just("\n".to_string()),
        Just(" ".to_string()),
        "[0-9]{1,25}",
        "[a-z.]{1,8}",
        prop::sample::select(asm::MNEMONICS.to_vec()).prop_map(|m| format!("{m} ")),
        "\\PC{1,3}",
    ];
    prop::collection::vec(tok, 0..40).prop_map(|v| v.concat())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_text_never_panics(text in "\\PC{0,200}") {
        let _ = assemble(&text, FileId(0), &Preset::pixelflow());
        let (p, _) = parse(&text, FileId(0));
        let _ = print_asm_file(&p);
    }

    #[test]
    fn pfs_like_text_never_panics(text in pfs_like()) {
        let r = assemble(&text, FileId(0), &Preset::pxpl5());
        if let Err(diags) = r {
            for d in diags {
                prop_assert!(d.code.starts_with("E08"), "{}", d.code);
                let span = d.primary.expect("located");
                prop_assert!(span.range.start <= span.range.end && span.range.end <= text.len());
            }
        }
    }

    #[test]
    fn print_then_parse_is_identity(instrs in prop::collection::vec(instr(), 0..12)) {
        let s = Stream::new(instrs);
        let text = print_stream(&s);
        let (p, d) = parse(&text, FileId(0));
        prop_assert!(d.is_empty(), "{text}\n{d:?}");
        // the canonical text prints back to itself
        prop_assert_eq!(print_asm_file(&p), text.clone());
        let back = lower(&p, FileId(0)).map_err(|d| TestCaseError::fail(format!("{text}\n{d:?}")))?;
        prop_assert_eq!(back.stream, s);
    }
}
