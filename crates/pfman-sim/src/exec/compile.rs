//! Compilation of a validated instruction: immediates encoded into the formats
//! of their context, coefficients into stored integers.

use super::*;

/// A source operand after compilation: a field, or constant raw bits.
#[derive(Clone, Copy, Debug)]
pub(super) enum Src {
    F(Field),
    K(u64),
}

#[derive(Clone, Debug)]
pub(super) struct Op {
    pub(super) instr: Instr,
    /// Compiled sources in written order after the destination, with their formats.
    pub(super) srcs: Vec<(Src, Format)>,
    /// Linear/quadratic coefficients as stored integers.
    pub(super) coef: Vec<i64>,
}

fn compile_operand(o: &Operand, ctx: Format) -> (Src, Format) {
    match o {
        Operand::Field(f) => (Src::F(*f), f.fmt),
        Operand::Imm(i) => {
            let f = i.fmt.unwrap_or(ctx);
            (Src::K(num::encode_imm(i, f)), f)
        }
    }
}

fn ctx_of(d: &Field, srcs: &[&Operand]) -> Format {
    srcs.iter()
        .find_map(|o| o.field().map(|f| f.fmt))
        .unwrap_or(d.fmt)
}

pub(super) fn compile(instr: &Instr) -> Op {
    let mut srcs = Vec::new();
    let mut coef = Vec::new();
    match instr {
        Instr::Mov { d, a } | Instr::Cvt { d, a, .. } | Instr::Un { d, a, .. } => {
            srcs.push(compile_operand(a, d.fmt))
        }
        Instr::Bin { d, a, b, .. } | Instr::Cmp { d, a, b, .. } => {
            let ctx = ctx_of(d, &[a, b]);
            srcs.push(compile_operand(a, ctx));
            srcs.push(compile_operand(b, ctx));
        }
        Instr::Shift { d, a, .. } => srcs.push(compile_operand(a, d.fmt)),
        Instr::Sel { d, c, a, b } => {
            srcs.push(compile_operand(c, Format::Fixed(FixedFmt::BOOL)));
            let ctx = ctx_of(d, &[a, b]);
            srcs.push(compile_operand(a, ctx));
            srcs.push(compile_operand(b, ctx));
        }
        Instr::Lin { d, coef: c } => coef = c.iter().map(|i| num::encode_coef(i, exp(d))).collect(),
        Instr::Quad { d, coef: c } => {
            coef = c.iter().map(|i| num::encode_coef(i, exp(d))).collect()
        }
        _ => {}
    }
    Op {
        instr: instr.clone(),
        srcs,
        coef,
    }
}

pub(super) fn exp(f: &Field) -> i32 {
    f.fmt.fixed().map_or(0, |x| x.exp)
}
