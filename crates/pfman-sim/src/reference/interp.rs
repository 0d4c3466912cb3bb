//! The naive reference interpreter: one PE at a time, one `Vec<bool>` of pixel memory
//! per PE, every instruction's documented semantics (see [`crate::isa::Instr`])
//! written out directly on top of the exact arithmetic in [`super::fixed`] and
//! [`super::float`].
//!
//! It checks only what it needs in order to give an instruction a meaning (fields
//! inside memory, operand kinds it can interpret); full validation is
//! [`crate::validate()`]'s job. It never panics: anything it cannot interpret is a
//! [`InterpError`] naming the instruction.

use super::big::Big;
use super::fixed::{Exact, FixFmt, Overflow, mask, sqrt_to_fixed, to_fixed};
use super::float::{self, FBin, FlFmt};
use crate::isa::{
    BackingField, BinOp, CmpOp, CvtMode, Field, FixedFmt, FloatFmt, Format, Imm, ImmValue, Instr,
    Operand, ShiftAmount, ShiftOp, Stream, UnOp,
};
use crate::preset::Preset;
use std::cmp::Ordering;
use std::fmt;

/// Why the reference could not run an instruction.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct InterpError {
    /// Index of the instruction in the stream.
    pub index: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for InterpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "instruction {}: {}", self.index, self.message)
    }
}

impl std::error::Error for InterpError {}

/// The state of one region in the reference machine.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RefState {
    /// PE columns.
    pub cols: u32,
    /// PE rows.
    pub rows: u32,
    /// Screen position of PE (0, 0).
    pub origin: (i64, i64),
    /// Pixel memory, `mem[pe][bit]`, PE index `row · cols + col`.
    pub mem: Vec<Vec<bool>>,
    /// Backing store, `backing[pe][bit]` (empty rows when the preset has none).
    pub backing: Vec<Vec<bool>>,
    /// Enable flags.
    pub enable: Vec<bool>,
    /// The results of `any`, in order.
    pub any: Vec<bool>,
    /// Output channels marked by `out`, in order of their first mark.
    pub outputs: Vec<(String, Vec<Field>)>,
    /// The ranges `skip.none` skipped, as (first instruction index, count).
    pub skipped: Vec<(usize, usize)>,
}

impl RefState {
    /// A fresh region: memory and backing store zero, every PE enabled.
    pub fn new(preset: &Preset, origin: (i64, i64)) -> RefState {
        let n = preset.pes();
        RefState {
            cols: preset.cols,
            rows: preset.rows,
            origin,
            mem: vec![vec![false; preset.mem_bits as usize]; n],
            backing: vec![vec![false; preset.backing_bits as usize]; n],
            enable: vec![true; n],
            any: Vec::new(),
            outputs: Vec::new(),
            skipped: Vec::new(),
        }
    }

    /// Number of PEs.
    pub fn pes(&self) -> usize {
        self.enable.len()
    }

    /// Screen position of a PE.
    pub fn position(&self, pe: usize) -> (i64, i64) {
        let cols = self.cols.max(1) as usize;
        (
            self.origin.0 + (pe % cols) as i64,
            self.origin.1 + (pe / cols) as i64,
        )
    }

    /// The raw bits of `m[addr:width]` at one PE (zero-extended; bits beyond memory
    /// read as 0).
    pub fn read_bits(&self, pe: usize, addr: u32, width: u32) -> u64 {
        read_bits(self.mem.get(pe).map_or(&[][..], |m| m), addr, width)
    }

    /// Overwrite `m[addr:width]` at one PE with the low bits of `value`, whatever the
    /// enable flag (for setting up initial memory). Bits beyond memory are ignored.
    pub fn write_bits(&mut self, pe: usize, addr: u32, width: u32, value: u64) {
        if let Some(m) = self.mem.get_mut(pe) {
            write_bits(m, addr, width, value);
        }
    }

    /// The raw value of a field at one PE.
    pub fn read(&self, pe: usize, f: &Field) -> u64 {
        self.read_bits(pe, f.addr, f.width)
    }
}

fn read_bits(bits: &[bool], addr: u32, width: u32) -> u64 {
    let mut v = 0u64;
    for i in 0..width.min(64) {
        let b = bits
            .get(addr as usize + i as usize)
            .copied()
            .unwrap_or(false);
        if b {
            v |= 1u64 << i;
        }
    }
    v
}

fn write_bits(bits: &mut [bool], addr: u32, width: u32, value: u64) {
    for i in 0..width.min(64) {
        if let Some(b) = bits.get_mut(addr as usize + i as usize) {
            *b = (value >> i) & 1 == 1;
        }
    }
}

/// Run a stream on a fresh region (memory zero, all PEs enabled).
pub fn run(stream: &Stream, preset: &Preset, origin: (i64, i64)) -> Result<RefState, InterpError> {
    let mut st = RefState::new(preset, origin);
    run_on(stream, &mut st)?;
    Ok(st)
}

/// Run a stream on an existing region state (a session's later streams).
///
/// The host walks the stream in order; at `skip.none #N` it asks whether any PE is
/// enabled and, if none is, jumps over the next `N` instructions.
pub fn run_on(stream: &Stream, st: &mut RefState) -> Result<(), InterpError> {
    let mut index = 0;
    while let Some(instr) = stream.instrs.get(index) {
        if let Instr::SkipNone { n } = instr {
            let n = *n as usize;
            if index + n >= stream.instrs.len() {
                return Err(InterpError {
                    index,
                    message: format!("skip.none #{n} skips past the end of the stream"),
                });
            }
            index += 1;
            if n > 0 && st.enable.iter().all(|&e| !e) {
                st.skipped.push((index, n));
                index += n;
            }
            continue;
        }
        step(instr, st).map_err(|message| InterpError { index, message })?;
        index += 1;
    }
    Ok(())
}

// ---- formats ---------------------------------------------------------------------

/// The reference's view of a fixed format: `S · 2^−exp` is `raw · 2^(−exp)`.
pub fn fix_of(f: FixedFmt) -> FixFmt {
    FixFmt {
        signed: f.signed,
        bits: f.width(),
        exp: -f.exp,
    }
}

/// The reference's view of a float format.
pub fn fl_of(f: FloatFmt) -> FlFmt {
    FlFmt {
        e: f.exp_bits,
        f: f.frac_bits,
    }
}

fn check_format(fmt: Format) -> Result<(), String> {
    if fmt.is_valid() {
        Ok(())
    } else {
        Err(format!("format {fmt} is not one the machine has"))
    }
}

fn check_field(st: &RefState, f: &Field) -> Result<(), String> {
    check_format(f.fmt)?;
    let mem = st.mem.first().map_or(0, |m| m.len()) as u64;
    if f.width != f.fmt.width() || !(1..=64).contains(&f.width) {
        return Err(format!(
            "field m[{}:{}] has width {} but its format {} needs {}",
            f.addr,
            f.width,
            f.width,
            f.fmt,
            f.fmt.width()
        ));
    }
    if f.end() > mem {
        return Err(format!(
            "field m[{}:{}] ends beyond pixel memory ({mem} bits)",
            f.addr, f.width
        ));
    }
    Ok(())
}

// ---- immediates ------------------------------------------------------------------

/// Encode an immediate in its context format (its own format if it has one).
fn encode_imm(imm: &Imm, ctx: Format) -> Result<(u64, Format), String> {
    let fmt = imm.fmt.unwrap_or(ctx);
    check_format(fmt)?;
    let word = match (imm.value, fmt) {
        (ImmValue::Bits(b), _) => {
            if b & !mask(fmt.width()) != 0 {
                return Err(format!("immediate bits {b:#x} do not fit {fmt}"));
            }
            b
        }
        (ImmValue::Int(v), Format::Fixed(x)) => to_fixed(
            &Exact::dyadic(Big::from_i128(v.into()), 0),
            fix_of(x),
            Overflow::Saturate,
        ),
        (ImmValue::Int(v), Format::Float(x)) => {
            float::round_exact(&Exact::dyadic(Big::from_i128(v.into()), 0), fl_of(x), false)
        }
        (ImmValue::Real(r), Format::Fixed(x)) => {
            let v = exact_f64(r).ok_or_else(|| format!("immediate {r} is not finite"))?;
            to_fixed(&v, fix_of(x), Overflow::Saturate)
        }
        (ImmValue::Real(r), Format::Float(x)) => float::from_f64(r, fl_of(x)),
    };
    Ok((word, fmt))
}

/// The exact value of a finite `f64`.
fn exact_f64(x: f64) -> Option<Exact> {
    if !x.is_finite() {
        return None;
    }
    let bits = x.to_bits();
    let neg = bits >> 63 == 1;
    let be = ((bits >> 52) & 0x7FF) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    let (mant, exp) = if be == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), be - 1075)
    };
    let m = Big::from_u128(u128::from(mant));
    Some(Exact::dyadic(if neg { m.neg() } else { m }, exp))
}

/// The context format for an instruction's immediates: the first field source's
/// format, else the destination's.
fn context(srcs: &[&Operand], d: Format) -> Format {
    srcs.iter()
        .find_map(|o| o.field().map(|f| f.fmt))
        .unwrap_or(d)
}

/// A source operand's word at one PE, and its format.
fn operand(st: &RefState, pe: usize, o: &Operand, ctx: Format) -> Result<(u64, Format), String> {
    match o {
        Operand::Field(f) => {
            check_field(st, f)?;
            Ok((st.read(pe, f), f.fmt))
        }
        Operand::Imm(i) => encode_imm(i, ctx),
    }
}

// ---- value helpers ---------------------------------------------------------------

fn fixed_value(word: u64, fmt: Format) -> Result<(Exact, FixFmt), String> {
    match fmt {
        Format::Fixed(x) => {
            let f = fix_of(x);
            Ok((f.value(word), f))
        }
        Format::Float(_) => Err(format!("expected a fixed operand, found {fmt}")),
    }
}

fn float_fmt(fmt: Format) -> Result<FlFmt, String> {
    match fmt {
        Format::Float(x) => Ok(fl_of(x)),
        Format::Fixed(_) => Err(format!("expected a float operand, found {fmt}")),
    }
}

fn round_to(v: &Exact, d: Format) -> Result<u64, String> {
    match d {
        Format::Fixed(x) => Ok(to_fixed(v, fix_of(x), Overflow::Saturate)),
        Format::Float(_) => Err(format!("expected a fixed destination, found {d}")),
    }
}

/// Round toward −∞ into a fixed format, then keep the low bits (cvt.wrap).
fn floor_wrap(v: &Exact, d: FixFmt) -> u64 {
    // floor(num/den · 2^(exp − d.exp))
    let s = v.exp - i64::from(d.exp);
    let (n, den) = if s >= 0 {
        (v.num.shl(s as u64), v.den.clone())
    } else {
        (v.num.clone(), v.den.shl((-s) as u64))
    };
    let (q, r) = n.div_rem_trunc(&den).unwrap_or_default();
    let q = if r.is_negative() {
        q.sub(&Big::from_u128(1))
    } else {
        q
    };
    d.fit(&q, Overflow::Wrap)
}

fn exact_add(a: &Exact, b: &Exact, negate_b: bool) -> Exact {
    // both dyadic here (den = 1), exponents aligned to the smaller
    let m = a.exp.min(b.exp);
    let bn = if negate_b { b.num.neg() } else { b.num.clone() };
    Exact::dyadic(
        a.num
            .shl((a.exp - m) as u64)
            .add(&bn.shl((b.exp - m) as u64)),
        m,
    )
}

fn sign_of(v: &Exact) -> Ordering {
    v.num.cmp_big(&Big::zero())
}

// ---- the interpreter -------------------------------------------------------------

fn step(instr: &Instr, st: &mut RefState) -> Result<(), String> {
    let n = st.pes();
    match instr {
        Instr::EnAnd { f } => {
            check_field(st, f)?;
            for pe in 0..n {
                st.enable[pe] = st.enable[pe] && st.read(pe, f) & 1 == 1;
            }
        }
        Instr::EnSave { f } => {
            check_field(st, f)?;
            for pe in 0..n {
                let e = u64::from(st.enable[pe]);
                st.write_bits(pe, f.addr, f.width, e);
            }
        }
        Instr::EnRestore { f } => {
            check_field(st, f)?;
            for pe in 0..n {
                st.enable[pe] = st.read(pe, f) & 1 == 1;
            }
        }
        Instr::EnElse { f } => {
            check_field(st, f)?;
            for pe in 0..n {
                st.enable[pe] = (st.read(pe, f) & 1 == 1) && !st.enable[pe];
            }
        }
        Instr::EnAll => st.enable.iter_mut().for_each(|e| *e = true),
        // handled by the host loop in `run_on`
        Instr::SkipNone { .. } => {}
        Instr::Any => {
            let any = st.enable.iter().any(|&e| e);
            st.any.push(any);
        }
        Instr::Out { name, fields } => {
            for f in fields {
                check_field(st, f)?;
            }
            if let Some(slot) = st.outputs.iter_mut().find(|(n, _)| n == name) {
                slot.1 = fields.clone();
            } else {
                st.outputs.push((name.clone(), fields.clone()));
            }
        }
        Instr::Print { fields, .. } => {
            for f in fields {
                check_field(st, f)?;
            }
        }
        Instr::Load { d, src } => {
            check_field(st, d)?;
            check_backing(st, src)?;
            for pe in 0..n {
                if st.enable[pe] {
                    let v = read_bits(&st.backing[pe], src.addr, src.width);
                    st.write_bits(pe, d.addr, d.width, v);
                }
            }
        }
        Instr::Store { dst, a } => {
            check_field(st, a)?;
            check_backing(st, dst)?;
            for pe in 0..n {
                if st.enable[pe] {
                    let v = st.read(pe, a);
                    write_bits(&mut st.backing[pe], dst.addr, dst.width, v);
                }
            }
        }
        _ => {
            let d = instr
                .dest()
                .copied()
                .ok_or_else(|| format!("`{}` has no destination", instr.mnemonic()))?;
            check_field(st, &d)?;
            // every PE's result is computed from the state before the instruction
            let mut results = Vec::with_capacity(n);
            for pe in 0..n {
                results.push(eval(instr, &d, st, pe)?);
            }
            for (pe, r) in results.into_iter().enumerate() {
                if st.enable[pe] {
                    st.write_bits(pe, d.addr, d.width, r);
                }
            }
        }
    }
    Ok(())
}

fn check_backing(st: &RefState, b: &BackingField) -> Result<(), String> {
    let size = st.backing.first().map_or(0, |m| m.len()) as u64;
    if !(1..=64).contains(&b.width) || u64::from(b.addr) + u64::from(b.width) > size {
        return Err(format!(
            "backing field b[{}:{}] is outside the {size}-bit backing store",
            b.addr, b.width
        ));
    }
    Ok(())
}

/// The word an instruction writes into `d` at one PE (before enable masking).
fn eval(instr: &Instr, d: &Field, st: &RefState, pe: usize) -> Result<u64, String> {
    let df = d.fmt;
    match instr {
        Instr::Mov { a, .. } => {
            let (w, f) = operand(st, pe, a, df)?;
            if f != df {
                return Err(format!("mov from {f} into {df}"));
            }
            Ok(w)
        }
        Instr::Cvt { a, mode, .. } => {
            let (w, f) = operand(st, pe, a, df)?;
            convert(w, f, df, *mode)
        }
        Instr::Un { op, a, .. } => {
            let (w, f) = operand(st, pe, a, df)?;
            unary(*op, w, f, df)
        }
        Instr::Bin { op, a, b, .. } => {
            let ctx = context(&[a, b], df);
            let (wa, fa) = operand(st, pe, a, ctx)?;
            let (wb, fb) = operand(st, pe, b, ctx)?;
            binary(*op, (wa, fa), (wb, fb), df)
        }
        Instr::Shift { op, a, amount, .. } => {
            let (w, f) = operand(st, pe, a, df)?;
            let k = match amount {
                ShiftAmount::Imm(k) => u64::from(*k),
                ShiftAmount::Field(af) => {
                    check_field(st, af)?;
                    st.read(pe, af)
                }
            };
            shift(*op, w, f, df, k)
        }
        Instr::Cmp { op, a, b, .. } => {
            let ctx = context(&[a, b], df);
            let (wa, fa) = operand(st, pe, a, ctx)?;
            let (wb, fb) = operand(st, pe, b, ctx)?;
            compare(*op, (wa, fa), (wb, fb)).map(u64::from)
        }
        Instr::Sel { c, a, b, .. } => {
            let ctx = context(&[a, b], df);
            let cond = match c {
                Operand::Field(cf) => {
                    check_field(st, cf)?;
                    st.read(pe, cf) & 1 == 1
                }
                Operand::Imm(ci) => {
                    let (w, _) = encode_imm(ci, Format::Fixed(FixedFmt::BOOL))?;
                    w & 1 == 1
                }
            };
            let (w, f) = operand(st, pe, if cond { a } else { b }, ctx)?;
            match df {
                Format::Float(_) => {
                    if f != df {
                        return Err(format!("sel of {f} into {df}"));
                    }
                    Ok(w)
                }
                Format::Fixed(_) => round_to(&fixed_value(w, f)?.0, df),
            }
        }
        Instr::Lin { coef, .. } => {
            let (x, y) = st.position(pe);
            let dx = df.fixed().ok_or("lin needs a fixed destination")?;
            let [a, b, c] = coefficients(coef, dx)?;
            let (x, y) = (Big::from_i128(x.into()), Big::from_i128(y.into()));
            let v = a.mul(&x).add(&b.mul(&y)).add(&c);
            Ok(fix_of(dx).fit(&v, Overflow::Saturate))
        }
        Instr::Quad { coef, .. } => {
            let (x, y) = st.position(pe);
            let dx = df.fixed().ok_or("quad needs a fixed destination")?;
            let [a, b, c, dd, e, f] = coefficients(coef, dx)?;
            let (x, y) = (Big::from_i128(x.into()), Big::from_i128(y.into()));
            let v = a
                .mul(&x)
                .mul(&x)
                .add(&b.mul(&x).mul(&y))
                .add(&c.mul(&y).mul(&y))
                .add(&dd.mul(&x))
                .add(&e.mul(&y))
                .add(&f);
            Ok(fix_of(dx).fit(&v, Overflow::Saturate))
        }
        other => Err(format!("`{}` computes no value", other.mnemonic())),
    }
}

/// Evaluator coefficients: stored integers at the destination's exponent in a 64-bit
/// signed register.
fn coefficients<const N: usize>(coef: &[Imm; N], d: FixedFmt) -> Result<[Big; N], String> {
    let reg = FixFmt {
        signed: true,
        bits: 64,
        exp: -d.exp,
    };
    let mut out: [Big; N] = std::array::from_fn(|_| Big::zero());
    for (slot, imm) in out.iter_mut().zip(coef) {
        let word = match imm.value {
            ImmValue::Bits(b) => b,
            ImmValue::Int(v) => to_fixed(
                &Exact::dyadic(Big::from_i128(v.into()), 0),
                reg,
                Overflow::Saturate,
            ),
            ImmValue::Real(r) => {
                let v = exact_f64(r).ok_or_else(|| format!("coefficient {r} is not finite"))?;
                to_fixed(&v, reg, Overflow::Saturate)
            }
        };
        *slot = reg.decode(word);
    }
    Ok(out)
}

fn convert(w: u64, f: Format, d: Format, mode: CvtMode) -> Result<u64, String> {
    match (f, d, mode) {
        (Format::Fixed(a), Format::Fixed(b), CvtMode::Round) => {
            Ok(to_fixed(&fix_of(a).value(w), fix_of(b), Overflow::Saturate))
        }
        (Format::Fixed(a), Format::Fixed(b), CvtMode::Wrap) => {
            Ok(floor_wrap(&fix_of(a).value(w), fix_of(b)))
        }
        (Format::Fixed(a), Format::Float(b), CvtMode::Round) => {
            Ok(float::fixed_to_float(w, fix_of(a), fl_of(b)))
        }
        (Format::Float(a), Format::Fixed(b), CvtMode::Round) => Ok(float::float_to_fixed(
            w,
            fl_of(a),
            fix_of(b),
            Overflow::Saturate,
            0,
        )),
        (Format::Float(a), Format::Float(b), CvtMode::Round) => {
            Ok(float::to_float(w, fl_of(a), fl_of(b)))
        }
        _ => Err(format!(
            "cvt.wrap from {f} to {d}: only fixed → fixed wraps"
        )),
    }
}

fn unary(op: UnOp, w: u64, f: Format, d: Format) -> Result<u64, String> {
    if let Format::Float(_) = d {
        let fl = float_fmt(f)?;
        if f != d {
            return Err(format!("{} from {f} into {d}", op.mnemonic()));
        }
        let nan = fl.nan();
        return Ok(match op {
            UnOp::Neg if fl.is_nan(w) => nan,
            UnOp::Neg => float::neg(w, fl),
            UnOp::Abs if fl.is_nan(w) => nan,
            UnOp::Abs => float::abs(w, fl),
            UnOp::Sqrt => float::sqrt(w, fl),
            UnOp::Floor => float::floor(w, fl),
            UnOp::Not => return Err("not of a float".into()),
        });
    }
    let (v, _) = fixed_value(w, f)?;
    match op {
        UnOp::Neg => round_to(&Exact::dyadic(v.num.neg(), v.exp), d),
        UnOp::Abs => round_to(&Exact::dyadic(v.num.abs(), v.exp), d),
        UnOp::Not => {
            if f != d {
                return Err(format!("not from {f} into {d}"));
            }
            Ok(!w & mask(d.width()))
        }
        UnOp::Sqrt => {
            let dx = d.fixed().ok_or("sqrt into a float")?;
            Ok(sqrt_to_fixed(&v, fix_of(dx), Overflow::Saturate).unwrap_or(0))
        }
        UnOp::Floor => Err("floor of a fixed value".into()),
    }
}

fn binary(op: BinOp, a: (u64, Format), b: (u64, Format), d: Format) -> Result<u64, String> {
    if let Format::Float(_) = d {
        let fl = float_fmt(d)?;
        if a.1 != d || b.1 != d {
            return Err(format!("{} of {} and {} into {d}", op.mnemonic(), a.1, b.1));
        }
        let (x, y) = (a.0, b.0);
        let fop = match op {
            BinOp::Add => FBin::Add,
            BinOp::Sub => FBin::Sub,
            BinOp::Mul => FBin::Mul,
            BinOp::Div => FBin::Div,
            BinOp::Min | BinOp::Max => return Ok(float_min_max(op == BinOp::Min, x, y, fl)),
            BinOp::Rem | BinOp::And | BinOp::Or | BinOp::Xor => {
                return Err(format!("{} of floats", op.mnemonic()));
            }
        };
        return Ok(float::binop(fop, x, y, fl));
    }
    let (va, _) = fixed_value(a.0, a.1)?;
    let (vb, _) = fixed_value(b.0, b.1)?;
    let dx = d.fixed().ok_or("fixed op into a float")?;
    let dfx = fix_of(dx);
    match op {
        BinOp::Add => round_to(&exact_add(&va, &vb, false), d),
        BinOp::Sub => round_to(&exact_add(&va, &vb, true), d),
        BinOp::Mul => round_to(&Exact::dyadic(va.num.mul(&vb.num), va.exp + vb.exp), d),
        BinOp::Div => {
            if vb.is_zero() {
                let raw = match sign_of(&va) {
                    Ordering::Greater => dfx.max_raw(),
                    Ordering::Less => dfx.min_raw(),
                    Ordering::Equal => Big::zero(),
                };
                return Ok(dfx.fit(&raw, Overflow::Saturate));
            }
            let (num, den) = if vb.num.is_negative() {
                (va.num.neg(), vb.num.neg())
            } else {
                (va.num.clone(), vb.num.clone())
            };
            round_to(
                &Exact {
                    num,
                    den,
                    exp: va.exp - vb.exp,
                },
                d,
            )
        }
        BinOp::Rem => {
            if va.exp != vb.exp {
                return Err("rem of operands with different exponents".into());
            }
            match va.num.div_rem_trunc(&vb.num) {
                None => round_to(&va, d),
                Some((_, r)) => round_to(&Exact::dyadic(r, va.exp), d),
            }
        }
        BinOp::Min | BinOp::Max => {
            let a_less = va.cmp_exact(&vb) == Ordering::Less;
            let pick_a = if op == BinOp::Min { a_less } else { !a_less };
            // on equal values both are the same number: either is right
            round_to(if pick_a { &va } else { &vb }, d)
        }
        BinOp::And | BinOp::Or | BinOp::Xor => {
            if a.1 != d || b.1 != d {
                return Err(format!("{} of {} and {} into {d}", op.mnemonic(), a.1, b.1));
            }
            let m = mask(d.width());
            Ok(match op {
                BinOp::And => a.0 & b.0,
                BinOp::Or => a.0 | b.0,
                _ => a.0 ^ b.0,
            } & m)
        }
    }
}

fn float_min_max(min: bool, x: u64, y: u64, fl: FlFmt) -> u64 {
    match (fl.is_nan(x), fl.is_nan(y)) {
        (true, true) => return fl.nan(),
        (true, false) => return y,
        (false, true) => return x,
        _ => {}
    }
    let (fx, fy) = (fl.to_f64(x), fl.to_f64(y));
    if fx == 0.0 && fy == 0.0 {
        // ±0: min prefers −0, max prefers +0
        let xneg = fx.is_sign_negative();
        let yneg = fy.is_sign_negative();
        let pick_x = if min { xneg || !yneg } else { !xneg || yneg };
        return if pick_x { x } else { y };
    }
    let x_less = fx < fy;
    if min == x_less { x } else { y }
}

fn shift(op: ShiftOp, w: u64, f: Format, d: Format, k: u64) -> Result<u64, String> {
    let fx = f.fixed().ok_or("shift of a float")?;
    if f != d {
        return Err(format!("shift from {f} into {d}"));
    }
    let width = u64::from(fx.width());
    let bit = |i: u64| -> bool { i < width && (w >> i) & 1 == 1 };
    let sign = fx.signed && bit(width - 1);
    let mut out = 0u64;
    for i in 0..width {
        let b = match op {
            // bit i of the result is bit i − k of the source (zero below)
            ShiftOp::Shl => i >= k && bit(i - k),
            // bit i of the result is bit i + k, or the fill past the top
            ShiftOp::Shr => match i.checked_add(k) {
                Some(j) if j < width => bit(j),
                _ => sign,
            },
        };
        if b {
            out |= 1u64 << i;
        }
    }
    Ok(out)
}

fn compare(op: CmpOp, a: (u64, Format), b: (u64, Format)) -> Result<bool, String> {
    let ord = match (a.1, b.1) {
        (Format::Float(fa), Format::Float(fb)) => {
            if fa != fb {
                return Err(format!("compare of {} and {}", a.1, b.1));
            }
            float::compare(a.0, b.0, fl_of(fa))
        }
        (Format::Fixed(_), Format::Fixed(_)) => {
            let (va, _) = fixed_value(a.0, a.1)?;
            let (vb, _) = fixed_value(b.0, b.1)?;
            Some(va.cmp_exact(&vb))
        }
        _ => return Err(format!("compare of {} and {}", a.1, b.1)),
    };
    Ok(match (op, ord) {
        (CmpOp::Ne, None) => true,
        (_, None) => false,
        (CmpOp::Eq, Some(o)) => o == Ordering::Equal,
        (CmpOp::Ne, Some(o)) => o != Ordering::Equal,
        (CmpOp::Lt, Some(o)) => o == Ordering::Less,
        (CmpOp::Le, Some(o)) => o != Ordering::Greater,
        (CmpOp::Gt, Some(o)) => o == Ordering::Greater,
        (CmpOp::Ge, Some(o)) => o != Ordering::Less,
    })
}

impl RefState {
    /// A copy of a fast-path region's state (memory, backing store, enable flags,
    /// output marks), for running the same stream on both from the same start.
    pub fn from_region(r: &crate::region::Region) -> RefState {
        let p = r.preset();
        let mut st = RefState::new(p, r.origin());
        for pe in 0..st.pes() {
            let img = r.memory_image(pe);
            for (bit, b) in st.mem[pe].iter_mut().enumerate() {
                *b = img
                    .get(bit / 64)
                    .is_some_and(|w| (w >> (bit % 64)) & 1 == 1);
            }
            for (bit, b) in st.backing[pe].iter_mut().enumerate() {
                let f = BackingField {
                    addr: bit as u32,
                    width: 1,
                };
                *b = r.read_backing(pe, f) == 1;
            }
            st.enable[pe] = r.enabled(pe);
        }
        st.outputs = r.outputs().to_vec();
        st
    }

    /// The first PE whose state differs from a fast-path region's (see [`RefState::diff`]).
    pub fn first_diff_pe(&self, r: &crate::region::Region) -> Option<usize> {
        (0..self.pes()).find(|&pe| {
            let img = r.memory_image(pe);
            r.enabled(pe) != self.enable[pe]
                || self.mem[pe].iter().enumerate().any(|(bit, &b)| {
                    img.get(bit / 64)
                        .is_some_and(|w| (w >> (bit % 64)) & 1 == 1)
                        != b
                })
        })
    }

    /// The first difference from a fast-path region, described; `None` when every
    /// PE's whole pixel memory, backing store and enable flag agree bit for bit, and
    /// the output marks are the same.
    pub fn diff(&self, r: &crate::region::Region) -> Option<String> {
        if r.pes() != self.pes() {
            return Some(format!("{} PEs vs {}", r.pes(), self.pes()));
        }
        for pe in 0..self.pes() {
            if r.enabled(pe) != self.enable[pe] {
                return Some(format!(
                    "PE {pe} {:?}: enable fast={} ref={}",
                    self.position(pe),
                    r.enabled(pe),
                    self.enable[pe]
                ));
            }
            let img = r.memory_image(pe);
            for (bit, &b) in self.mem[pe].iter().enumerate() {
                let fb = img
                    .get(bit / 64)
                    .is_some_and(|w| (w >> (bit % 64)) & 1 == 1);
                if fb != b {
                    // report the 64-bit word around the first differing bit
                    let base = (bit / 64 * 64) as u32;
                    return Some(format!(
                        "PE {pe} {:?}: memory bit {bit} fast={fb} ref={b} (word at {base}: fast={:#018x} ref={:#018x})",
                        self.position(pe),
                        img.get(bit / 64).copied().unwrap_or(0),
                        self.read_bits(pe, base, 64),
                    ));
                }
            }
            for (bit, &b) in self.backing[pe].iter().enumerate() {
                let f = BackingField {
                    addr: bit as u32,
                    width: 1,
                };
                if (r.read_backing(pe, f) == 1) != b {
                    return Some(format!("PE {pe}: backing bit {bit} differs (ref={b})"));
                }
            }
        }
        if r.outputs() != self.outputs.as_slice() {
            return Some(format!(
                "outputs fast={:?} ref={:?}",
                r.outputs(),
                self.outputs
            ));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::isa::{FixedFmt as Fx, FloatFmt as Fl};

    fn preset() -> Preset {
        Preset {
            name: "t".into(),
            cols: 4,
            rows: 2,
            mem_bits: 256,
            backing_bits: 64,
            alu_width: 8,
            clock_hz: 1,
        }
    }
    fn go(instrs: Vec<Instr>, origin: (i64, i64)) -> RefState {
        run(&Stream::new(instrs), &preset(), origin).expect("runs")
    }
    fn signed(v: u64, bits: u32) -> i64 {
        ((v << (64 - bits)) as i64) >> (64 - bits)
    }

    #[test]
    fn linear_and_quadratic_evaluators_use_screen_positions() {
        let d = Field::fixed(0, Fx::s(15, 0));
        let q = Field::fixed(16, Fx::s(31, 1));
        let st = go(
            vec![
                Instr::Lin {
                    d,
                    coef: [Imm::int(2), Imm::int(3), Imm::int(1)],
                },
                // x² − x·y + 0.5 (at exponent 1: halves are exact)
                Instr::Quad {
                    d: q,
                    coef: [
                        Imm::int(1),
                        Imm::int(-1),
                        Imm::int(0),
                        Imm::int(0),
                        Imm::int(0),
                        Imm::real(0.5),
                    ],
                },
            ],
            (10, 20),
        );
        for pe in 0..st.pes() {
            let (x, y) = st.position(pe);
            assert_eq!(signed(st.read(pe, &d), 16), 2 * x + 3 * y + 1);
            assert_eq!(signed(st.read(pe, &q), 32), 2 * (x * x - x * y) + 1);
        }
        assert_eq!(st.position(5), (11, 21));
    }

    #[test]
    fn nested_enable_scopes_mask_writes() {
        // c0 = x is odd (PE columns 1, 3), c1 = row 1
        let c0 = Field::flag(0);
        let c1 = Field::flag(1);
        let s0 = Field::flag(200);
        let s1 = Field::flag(201);
        let v = Field::fixed(8, Fx::u(8, 0));
        let mut p = preset();
        p.cols = 4;
        let mut st = RefState::new(&p, (0, 0));
        for pe in 0..st.pes() {
            let (x, y) = st.position(pe);
            st.write_bits(pe, 0, 1, (x % 2) as u64);
            st.write_bits(pe, 1, 1, y as u64);
        }
        let mov = |n: i64| Instr::Mov {
            d: v,
            a: Operand::Imm(Imm::int(n)),
        };
        let prog = Stream::new(vec![
            mov(1),
            Instr::EnSave { f: s0 },
            Instr::EnAnd { f: c0 },
            mov(2),
            Instr::EnSave { f: s1 },
            Instr::EnAnd { f: c1 },
            mov(3),
            Instr::EnElse { f: s1 },
            mov(4),
            Instr::EnRestore { f: s1 },
            Instr::EnElse { f: s0 },
            mov(5),
            Instr::Any,
            Instr::EnRestore { f: s0 },
        ]);
        run_on(&prog, &mut st).expect("runs");
        for pe in 0..st.pes() {
            let (x, y) = st.position(pe);
            let want = match (x % 2 == 1, y == 1) {
                (true, true) => 3,
                (true, false) => 4,
                (false, _) => 5,
            };
            assert_eq!(st.read(pe, &v), want, "PE {pe}");
            assert!(st.enable[pe]);
        }
        assert_eq!(st.any, vec![true]);
    }

    #[test]
    fn shifts_divisions_and_wrapping_conversions() {
        let s8 = Fx::s(7, 0);
        let a = Field::fixed(0, s8);
        let d = Field::fixed(8, s8);
        let e = Field::fixed(16, s8);
        let z = Field::fixed(24, s8);
        let w = Field::fixed(32, Fx::s(7, 0));
        let h = Field::fixed(40, Fx::s(7, 1)); // halves
        let st = go(
            vec![
                Instr::Mov {
                    d: a,
                    a: Operand::Imm(Imm::int(-100)),
                },
                Instr::Shift {
                    op: ShiftOp::Shr,
                    d,
                    a: a.into(),
                    amount: ShiftAmount::Imm(8),
                },
                Instr::Shift {
                    op: ShiftOp::Shl,
                    d: e,
                    a: a.into(),
                    amount: ShiftAmount::Imm(1),
                },
                Instr::Bin {
                    op: BinOp::Div,
                    d: z,
                    a: a.into(),
                    b: Operand::Imm(Imm::int(0)),
                },
                Instr::Mov {
                    d: h,
                    a: Operand::Imm(Imm::real(-2.5)),
                },
                Instr::Cvt {
                    d: w,
                    a: h.into(),
                    mode: CvtMode::Wrap,
                },
            ],
            (0, 0),
        );
        assert_eq!(st.read(0, &d), 0xFF); // −100 >> 8 = −1
        assert_eq!(st.read(0, &e), (-200i64 as u64) & 0xFF); // wraps, no saturation
        assert_eq!(st.read(0, &z), 0x80); // −100 / 0 → minimum
        assert_eq!(st.read(0, &h), (-5i64 as u64) & 0xFF);
        assert_eq!(st.read(0, &w), (-3i64 as u64) & 0xFF); // floor(−2.5)
    }

    #[test]
    fn float_min_max_signed_zeros_and_nan() {
        let f = Format::Float(Fl::SINGLE);
        let pz = Field::new(0, f);
        let nz = Field::new(32, f);
        let mn = Field::new(64, f);
        let mx = Field::new(96, f);
        let nan = Field::new(128, f);
        let m2 = Field::new(160, f);
        let bits = |v: u64| Operand::Imm(Imm::bits(v));
        let st = go(
            vec![
                Instr::Mov { d: pz, a: bits(0) },
                Instr::Mov {
                    d: nz,
                    a: Operand::Imm(Imm::real(-0.0)),
                },
                Instr::Bin {
                    op: BinOp::Min,
                    d: mn,
                    a: pz.into(),
                    b: nz.into(),
                },
                Instr::Bin {
                    op: BinOp::Max,
                    d: mx,
                    a: nz.into(),
                    b: pz.into(),
                },
                Instr::Mov {
                    d: nan,
                    a: bits(0x7FC0_0001),
                },
                Instr::Bin {
                    op: BinOp::Min,
                    d: m2,
                    a: nan.into(),
                    b: Operand::Imm(Imm::real(2.0)),
                },
            ],
            (0, 0),
        );
        assert_eq!(st.read(0, &nz), 0x8000_0000);
        assert_eq!(st.read(0, &mn), 0x8000_0000);
        assert_eq!(st.read(0, &mx), 0);
        assert_eq!(st.read(0, &m2), 2f32.to_bits() as u64);
    }

    #[test]
    fn fields_beyond_memory_are_errors_not_panics() {
        let bad = Field::fixed(250, Fx::u(16, 0));
        let err = run(
            &Stream::new(vec![
                Instr::EnAll,
                Instr::Mov {
                    d: bad,
                    a: Operand::Imm(Imm::int(1)),
                },
            ]),
            &preset(),
            (0, 0),
        )
        .unwrap_err();
        assert_eq!(err.index, 1);
        assert!(err.message.contains("beyond pixel memory"), "{err}");
    }
}
