//! An independent reading of the cost table (the cost column of `docs/igstream.md`,
//! with its operand conventions), for checking [`crate::cost()`] instruction by
//! instruction. Written from the documents alone.
//!
//! Conventions: `w` is the ALU width; `n` the widest operand's bits, destination
//! included, an immediate counting with its context format's width; `m` the narrower
//! source of a multiply; `e`, `f` a float format's exponent and fraction bits.

use crate::isa::{BinOp, Field, Format, Instr, Operand, ShiftAmount, UnOp};
use crate::preset::Preset;

fn ceil(a: u64, b: u64) -> u64 {
    a.div_ceil(b.max(1))
}

/// The width an operand counts with: a field's, or its immediate's context format's.
fn width_of(o: &Operand, ctx: Format) -> u64 {
    match o {
        Operand::Field(f) => u64::from(f.width),
        Operand::Imm(i) => u64::from(i.fmt.unwrap_or(ctx).width()),
    }
}

fn ctx_of(d: &Field, srcs: &[&Operand]) -> Format {
    srcs.iter()
        .find_map(|o| o.field().map(|f| f.fmt))
        .unwrap_or(d.fmt)
}

/// The cycles of one instruction on `preset`, from the cost table.
pub fn cycles(instr: &Instr, preset: &Preset) -> u64 {
    let w = u64::from(preset.alu_width);
    let lin = |n: u64| ceil(n, w) + 1;
    let float_ef = |f: Format| {
        f.float()
            .map(|x| (u64::from(x.exp_bits), u64::from(x.frac_bits)))
    };
    match instr {
        Instr::Mov { d, a } => {
            let n = u64::from(d.width).max(width_of(a, d.fmt));
            match a {
                Operand::Imm(_) => ceil(n, w),
                Operand::Field(_) => lin(n),
            }
        }
        Instr::Cvt { d, a, .. } => {
            let fa = match a {
                Operand::Field(f) => f.fmt,
                Operand::Imm(i) => i.fmt.unwrap_or(d.fmt),
            };
            match (float_ef(fa), float_ef(d.fmt)) {
                (None, None) => ceil(u64::from(d.width).max(width_of(a, d.fmt)), w) + 2,
                (x, y) => {
                    let (e1, f1) = x.unwrap_or((0, 0));
                    let (e2, f2) = y.unwrap_or((0, 0));
                    let (e, f) = (e1.max(e2), f1.max(f2));
                    e * ceil(f, w) + ceil(f, w) + 2
                }
            }
        }
        Instr::Un { op, d, a } => {
            let n = u64::from(d.width).max(width_of(a, d.fmt));
            if let Some((e, f)) = float_ef(d.fmt) {
                return match op {
                    UnOp::Sqrt => (f + 1) * (ceil(f, w) + 2) + ceil(e, w) + 2,
                    UnOp::Floor => e * ceil(f, w) + 2,
                    _ => ceil(e + f + 1, w) + 2,
                };
            }
            let nd = u64::from(d.width);
            match op {
                UnOp::Abs => 2 * lin(n),
                UnOp::Sqrt => nd * (ceil(nd, w) + 2),
                _ => lin(n),
            }
        }
        Instr::Bin { op, d, a, b } => {
            let ctx = ctx_of(d, &[a, b]);
            let (wa, wb) = (width_of(a, ctx), width_of(b, ctx));
            let n = u64::from(d.width).max(wa).max(wb);
            if let Some((e, f)) = float_ef(d.fmt) {
                return match op {
                    BinOp::Add | BinOp::Sub => 2 * e * ceil(f, w) + 3 * ceil(f, w) + 4,
                    BinOp::Mul => (f + 1) * (ceil(f, w) + 1) + ceil(e, w) + 2,
                    BinOp::Div => (f + 1) * (ceil(f, w) + 2) + ceil(e, w) + 2,
                    _ => ceil(e + f + 1, w) + 2,
                };
            }
            let nd = u64::from(d.width);
            match op {
                BinOp::Min | BinOp::Max => 2 * lin(n),
                BinOp::Mul => wa.min(wb) * lin(n),
                BinOp::Div | BinOp::Rem => nd * (ceil(nd, w) + 2),
                _ => lin(n),
            }
        }
        Instr::Shift { d, a, amount, .. } => {
            let n = u64::from(d.width).max(width_of(a, d.fmt));
            match amount {
                ShiftAmount::Imm(_) => lin(n),
                ShiftAmount::Field(k) => u64::from(k.width) * lin(n),
            }
        }
        Instr::Cmp { d, a, b, .. } => {
            let ctx = ctx_of(d, &[a, b]);
            let fa = match a {
                Operand::Field(f) => f.fmt,
                Operand::Imm(i) => i.fmt.unwrap_or(ctx),
            };
            match float_ef(fa) {
                Some((e, f)) => ceil(e + f + 1, w) + 2,
                None => {
                    let n = u64::from(d.width)
                        .max(width_of(a, ctx))
                        .max(width_of(b, ctx));
                    lin(n)
                }
            }
        }
        Instr::Sel { d, c, a, b } => {
            let ctx = ctx_of(d, &[a, b]);
            let n = u64::from(d.width)
                .max(width_of(a, ctx))
                .max(width_of(b, ctx))
                .max(width_of(c, Format::Fixed(crate::isa::FixedFmt::BOOL)));
            2 * lin(n)
        }
        Instr::Lin { d, .. } => lin(u64::from(d.width)),
        Instr::Quad { d, .. } => 2 * ceil(u64::from(d.width), w) + 2,
        Instr::EnAnd { .. }
        | Instr::EnSave { .. }
        | Instr::EnRestore { .. }
        | Instr::EnElse { .. }
        | Instr::EnAll => 1,
        // docs/igstream.md: `any` is the OR of all enable flags, returned to the host: 4;
        // skip.none is that question asked by the sequencer
        Instr::Any => 4,
        Instr::SkipNone { .. } => 4,
        Instr::Out { .. } | Instr::Print { .. } => 0,
        Instr::Load { src, .. } => 8 * ceil(u64::from(src.width), w),
        Instr::Store { dst, .. } => 8 * ceil(u64::from(dst.width), w),
    }
}
