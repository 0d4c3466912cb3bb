//! The cost table of `docs/igstream.md`: cycles of every instruction as a function
//! of its operand formats and the preset's ALU width only (never of data, never of
//! the enable flags: disabled PEs pay like enabled ones).
//!
//! Notation: `w` ALU width; `n` the widest operand's bits (destination included;
//! an immediate counts with its context format's width); `m` the narrower source of
//! a multiply; `e`, `f` a float format's exponent and fraction bits; `⌈x⌉` ceiling.

use crate::isa::*;
use crate::preset::Preset;

fn cdiv(a: u64, w: u64) -> u64 {
    a.div_ceil(w.max(1))
}

fn ctx_of(d: &Field, srcs: &[&Operand]) -> Format {
    srcs.iter()
        .find_map(|o| o.field().map(|f| f.fmt))
        .unwrap_or(d.fmt)
}

fn width_of(o: &Operand, ctx: Format) -> u64 {
    match o {
        Operand::Field(f) => f.width as u64,
        Operand::Imm(i) => i.fmt.unwrap_or(ctx).width() as u64,
    }
}

fn fmt_of(o: &Operand, ctx: Format) -> Format {
    match o {
        Operand::Field(f) => f.fmt,
        Operand::Imm(i) => i.fmt.unwrap_or(ctx),
    }
}

/// Float cost parameters (e, f) of the float format among the operands (the wider
/// exponent and fraction when two float formats meet in a conversion).
fn ef(fmts: &[Format]) -> (u64, u64) {
    let mut e = 0;
    let mut f = 0;
    for x in fmts {
        if let Format::Float(x) = x {
            e = e.max(x.exp_bits as u64);
            f = f.max(x.frac_bits as u64);
        }
    }
    (e, f)
}

/// Cycles of one instruction on a preset.
pub fn cost(instr: &Instr, preset: &Preset) -> u64 {
    let w = preset.alu_width as u64;
    let alu = |n: u64| cdiv(n, w) + 1;
    let fl_add = |e: u64, f: u64| 2 * e * cdiv(f, w) + 3 * cdiv(f, w) + 4;
    let fl_mul = |e: u64, f: u64| (f + 1) * (cdiv(f, w) + 1) + cdiv(e, w) + 2;
    let fl_div = |e: u64, f: u64| (f + 1) * (cdiv(f, w) + 2) + cdiv(e, w) + 2;
    let fl_cmp = |e: u64, f: u64| cdiv(e + f + 1, w) + 2;
    let fl_cvt = |e: u64, f: u64| e * cdiv(f, w) + cdiv(f, w) + 2;
    match instr {
        Instr::Mov { d, a } => match a {
            Operand::Imm(_) => cdiv(d.width as u64, w),
            Operand::Field(_) => alu(d.width as u64),
        },
        Instr::Cvt { d, a, .. } => {
            let fa = fmt_of(a, d.fmt);
            if fa.is_float() || d.fmt.is_float() {
                let (e, f) = ef(&[fa, d.fmt]);
                fl_cvt(e, f)
            } else {
                cdiv((fa.width() as u64).max(d.width as u64), w) + 2
            }
        }
        Instr::Un { op, d, a } => {
            let fa = fmt_of(a, d.fmt);
            let n = (fa.width() as u64).max(d.width as u64);
            if let Format::Float(x) = d.fmt {
                let (e, f) = (x.exp_bits as u64, x.frac_bits as u64);
                match op {
                    UnOp::Sqrt => fl_div(e, f),
                    UnOp::Floor => e * cdiv(f, w) + 2,
                    _ => fl_cmp(e, f),
                }
            } else {
                match op {
                    UnOp::Neg | UnOp::Not => alu(n),
                    UnOp::Abs => 2 * alu(n),
                    UnOp::Sqrt => {
                        let r = d.width as u64;
                        r * (cdiv(r, w) + 2)
                    }
                    UnOp::Floor => alu(n),
                }
            }
        }
        Instr::Bin { op, d, a, b } => {
            let ctx = ctx_of(d, &[a, b]);
            let (wa, wb) = (width_of(a, ctx), width_of(b, ctx));
            let n = wa.max(wb).max(d.width as u64);
            if let Format::Float(x) = d.fmt {
                let (e, f) = (x.exp_bits as u64, x.frac_bits as u64);
                match op {
                    BinOp::Add | BinOp::Sub => fl_add(e, f),
                    BinOp::Mul => fl_mul(e, f),
                    BinOp::Div => fl_div(e, f),
                    _ => fl_cmp(e, f),
                }
            } else {
                match op {
                    BinOp::Add | BinOp::Sub | BinOp::And | BinOp::Or | BinOp::Xor => alu(n),
                    BinOp::Min | BinOp::Max => 2 * alu(n),
                    BinOp::Mul => wa.min(wb) * alu(n),
                    BinOp::Div | BinOp::Rem => {
                        let r = d.width as u64;
                        r * (cdiv(r, w) + 2)
                    }
                }
            }
        }
        Instr::Shift { d, amount, .. } => match amount {
            ShiftAmount::Imm(_) => alu(d.width as u64),
            ShiftAmount::Field(k) => k.width as u64 * alu(d.width as u64),
        },
        Instr::Cmp { d, a, b, .. } => {
            let ctx = ctx_of(d, &[a, b]);
            let fa = fmt_of(a, ctx);
            if let Format::Float(x) = fa {
                fl_cmp(x.exp_bits as u64, x.frac_bits as u64)
            } else {
                alu(width_of(a, ctx).max(width_of(b, ctx)))
            }
        }
        Instr::Sel { d, a, b, .. } => {
            let ctx = ctx_of(d, &[a, b]);
            let n = width_of(a, ctx).max(width_of(b, ctx)).max(d.width as u64);
            2 * alu(n)
        }
        Instr::Lin { d, .. } => alu(d.width as u64),
        Instr::Quad { d, .. } => 2 * cdiv(d.width as u64, w) + 2,
        Instr::EnAnd { .. }
        | Instr::EnSave { .. }
        | Instr::EnRestore { .. }
        | Instr::EnElse { .. }
        | Instr::EnAll => 1,
        // the host asks the array's `any` OR and decides: the `any` latency
        Instr::Any | Instr::SkipNone { .. } => 4,
        Instr::Out { .. } | Instr::Print { .. } => 0,
        Instr::Load { src, .. } => 8 * cdiv(src.width as u64, w),
        Instr::Store { dst, .. } => 8 * cdiv(dst.width as u64, w),
    }
}

/// The class an instruction's cycles are reported under.
pub fn class_of(instr: &Instr) -> &'static str {
    let float = instr.dest().is_some_and(|d| d.fmt.is_float());
    match instr {
        Instr::Mov {
            a: Operand::Imm(_), ..
        } => "broadcast",
        Instr::Mov { .. } => "move",
        Instr::Cvt { .. } => "convert",
        Instr::Un { op, .. } => match (float, op) {
            (true, UnOp::Sqrt) => "float.div/sqrt",
            (true, UnOp::Floor) => "float.floor",
            (true, _) => "float.cmp/minmax/sign",
            (false, UnOp::Sqrt) => "fixed.div/sqrt",
            (false, UnOp::Abs) => "fixed.abs/minmax/sel",
            (false, _) => "fixed.alu",
        },
        Instr::Bin { op, .. } => match (float, op) {
            (true, BinOp::Add | BinOp::Sub) => "float.add",
            (true, BinOp::Mul) => "float.mul",
            (true, BinOp::Div) => "float.div/sqrt",
            (true, _) => "float.cmp/minmax/sign",
            (false, BinOp::Mul) => "fixed.mul",
            (false, BinOp::Div | BinOp::Rem) => "fixed.div/sqrt",
            (false, BinOp::Min | BinOp::Max) => "fixed.abs/minmax/sel",
            (false, _) => "fixed.alu",
        },
        Instr::Shift { .. } => "shift",
        Instr::Cmp { a, b, .. } => {
            let fl = a.field().or(b.field()).is_some_and(|f| f.fmt.is_float());
            if fl {
                "float.cmp/minmax/sign"
            } else {
                "fixed.alu"
            }
        }
        Instr::Sel { .. } => {
            if float {
                "float.cmp/minmax/sign"
            } else {
                "fixed.abs/minmax/sel"
            }
        }
        Instr::Lin { .. } | Instr::Quad { .. } => "evaluator",
        Instr::EnAnd { .. }
        | Instr::EnSave { .. }
        | Instr::EnRestore { .. }
        | Instr::EnElse { .. }
        | Instr::EnAll => "enable",
        Instr::Any => "any",
        Instr::SkipNone { .. } => "skip",
        Instr::Out { .. } | Instr::Print { .. } => "free",
        Instr::Load { .. } | Instr::Store { .. } => "backing",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fx(w: u32) -> Field {
        Field::fixed(0, FixedFmt::u(w, 0))
    }

    #[test]
    fn table_examples() {
        let p = Preset::pixelflow(); // w = 8
        let add = |n| Instr::Bin {
            op: BinOp::Add,
            d: fx(n),
            a: fx(n).into(),
            b: fx(n).into(),
        };
        assert_eq!(cost(&add(12), &p), 3); // ⌈12/8⌉+1
        assert_eq!(cost(&add(32), &p), 5);
        let f = Field::float(0, FloatFmt::SINGLE);
        let fadd = Instr::Bin {
            op: BinOp::Add,
            d: f,
            a: f.into(),
            b: f.into(),
        };
        // 2·8·3 + 3·3 + 4
        assert_eq!(cost(&fadd, &p), 61);
        let fmul = Instr::Bin {
            op: BinOp::Mul,
            d: f,
            a: f.into(),
            b: f.into(),
        };
        assert_eq!(cost(&fmul, &p), 24 * 4 + 1 + 2);
        let mul = Instr::Bin {
            op: BinOp::Mul,
            d: fx(32),
            a: fx(16).into(),
            b: fx(8).into(),
        };
        assert_eq!(cost(&mul, &p), 8 * 5);
        let q = Preset::pxpl5(); // w = 1
        assert_eq!(cost(&add(12), &q), 13);
        assert_eq!(cost(&Instr::Any, &q), 4);
        assert_eq!(
            cost(
                &Instr::Mov {
                    d: fx(16),
                    a: Imm::int(3).into()
                },
                &p
            ),
            2
        );
        let ld = Instr::Load {
            d: fx(16),
            src: BackingField { addr: 0, width: 16 },
        };
        assert_eq!(cost(&ld, &q), 128);
    }
}
