//! The instruction set (IGStream): operand formats, fields, immediates, instructions
//! and the [`Stream`] that the executor runs.
//!
//! This module is the contract between the fast executor, the reference interpreter,
//! the assembler and the code generator. Every instruction's exact semantics are
//! written on its variant of [`Instr`]; `docs/igstream.md` repeats them with the cost
//! formulas. The rules that hold for every instruction come first.
//!
//! # Common rules
//!
//! * **Pixel memory** is an array of `preset.mem_bits` bits per PE, bit-addressable. A
//!   [`Field`] `m[addr:width]` names bits `addr .. addr+width` of every PE; bit `addr`
//!   is the least significant bit of the field's value. A field's raw value is a
//!   `u64` holding those bits zero-extended ([`crate::Region::read`]).
//! * **Enable.** Every PE has an enable flag `E`. An instruction that writes a pixel
//!   field writes it only in PEs whose `E` is 1; in a disabled PE nothing is written
//!   (the bits keep their old values). The one exception is [`Instr::EnSave`], which
//!   writes the flag of every PE. Disabled PEs still take the same cycles.
//! * **Read before write.** All sources of an instruction are read before its
//!   destination is written, so a destination may overlap any source.
//! * **Formats.** A fixed value with format `fixed<size, e>` whose stored integer is
//!   `S` (two's complement if signed) means the real number `S · 2^−e`. A float value
//!   is an IEEE-754-style binary float with the format's exponent and fraction widths
//!   (see [`FloatFmt`]).
//! * **Rounding to a fixed destination** (written *round(x → D)* below): the exact real
//!   result `x` is scaled to `x · 2^e_D`, rounded to the nearest integer with ties to
//!   even, then **saturated** to the destination's range (`[−2^size, 2^size − 1]`
//!   signed, `[0, 2^size − 1]` unsigned). Only [`Instr::Cvt`] with
//!   [`CvtMode::Wrap`] truncates and wraps instead.
//! * **Rounding to a float destination**: the exact real result is rounded to the
//!   nearest representable value of the destination format with ties to even
//!   (gradual underflow: subnormals are produced and consumed); a magnitude that
//!   rounds beyond the largest finite value becomes ±infinity (IEEE overflow under
//!   round-to-nearest). Exact zero results have the IEEE sign (`x − x = +0`,
//!   `−0 + −0 = −0`, the sign of a product or quotient is the XOR of the signs).
//!   Every NaN result is the **canonical NaN**: sign 0, exponent all ones, fraction
//!   most significant bit 1, other fraction bits 0 ([`FloatFmt::canonical_nan`]).
//!   NaN inputs never trap; an operation with a NaN input returns the canonical NaN
//!   (except min/max and compares, below).
//! * **Immediates** ([`Imm`]) are uniform values broadcast from the host. An immediate
//!   operand is encoded into a *context format* before the stream runs: its own
//!   explicit format if it has one (`#0.5:u.fixed<8,8>`), otherwise the format of the
//!   instruction's first source operand that is a field, otherwise the destination's
//!   format. [`ImmValue::Int`] and [`ImmValue::Real`] denote real numbers and are
//!   rounded into the context format by the rules above (for a fixed context:
//!   round-to-nearest-even and saturate; for a float context: round-to-nearest-even,
//!   overflow to ±infinity); [`ImmValue::Bits`] gives the raw bits, which must fit
//!   the context format's width (else the stream is rejected, E0812).
//! * **Nothing traps.** Division by zero, square roots of negative numbers, shifts by
//!   at least the width and NaNs all have a documented result.
//! * **Validation** ([`crate::validate`]) rejects, before anything runs: a field
//!   beyond pixel memory (or backing store), a width outside 1–64, a field whose width
//!   differs from its format's, operand formats that break the instruction's rule,
//!   an immediate that does not fit, unbalanced enable save/restore, and a write
//!   into a saved enable flag that is still open.

use std::fmt;

/// Smallest and largest fixed exponent the machine accepts (binary point position).
pub const MIN_FIXED_EXP: i32 = -256;
/// See [`MIN_FIXED_EXP`].
pub const MAX_FIXED_EXP: i32 = 256;

/// A fixed-point (or integer, `e = 0`) format.
///
/// Signed formats store `size + 1` bits in two's complement (the sign bit is extra, as
/// in the language: `s.fixed<15,0>` is 16 bits) and hold
/// `[−2^size, 2^size − 1] · 2^−exp`; unsigned formats store `size` bits and hold
/// `[0, 2^size − 1] · 2^−exp`. Storage is 1–64 bits: `size` is 0–63 signed, 1–64
/// unsigned. `exp` is in [`MIN_FIXED_EXP`]..=[`MAX_FIXED_EXP`]. Text:
/// `s.fixed<size,exp>` / `u.fixed<size,exp>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FixedFmt {
    pub signed: bool,
    pub size: u32,
    pub exp: i32,
}

impl FixedFmt {
    pub const fn new(signed: bool, size: u32, exp: i32) -> FixedFmt {
        FixedFmt { signed, size, exp }
    }
    /// Signed `s.fixed<size,exp>`.
    pub const fn s(size: u32, exp: i32) -> FixedFmt {
        FixedFmt::new(true, size, exp)
    }
    /// Unsigned `u.fixed<size,exp>`.
    pub const fn u(size: u32, exp: i32) -> FixedFmt {
        FixedFmt::new(false, size, exp)
    }
    /// The one-bit boolean format `u.fixed<1,0>` that compares write.
    pub const BOOL: FixedFmt = FixedFmt::u(1, 0);
    /// Storage bits: `size + 1` signed, `size` unsigned.
    pub const fn width(self) -> u32 {
        if self.signed {
            self.size + 1
        } else {
            self.size
        }
    }
    /// Whether the format is one the machine accepts (width 1–64, exponent in range).
    pub fn is_valid(self) -> bool {
        (1..=64).contains(&self.width()) && (MIN_FIXED_EXP..=MAX_FIXED_EXP).contains(&self.exp)
    }
    /// Smallest stored integer.
    pub fn min_stored(self) -> i128 {
        if self.signed {
            -(1i128 << self.size)
        } else {
            0
        }
    }
    /// Largest stored integer.
    pub fn max_stored(self) -> i128 {
        (1i128 << self.size) - 1
    }
}

/// A binary floating-point format with `exp_bits` exponent bits (2–8) and
/// `frac_bits` fraction bits (1–23): `1 + exp_bits + frac_bits` storage bits,
/// laid out sign (most significant), biased exponent, fraction (least significant).
///
/// IEEE-754 conventions scaled to the widths: bias `2^(exp_bits−1) − 1`; exponent
/// field 0 is zero/subnormal (value `±frac · 2^(1 − bias − frac_bits)`); all ones is
/// infinity (fraction 0) or NaN (fraction ≠ 0); otherwise
/// `±(1 + frac/2^frac_bits) · 2^(expfield − bias)`. `float<8,23>` is IEEE single.
/// Text: `float<exp_bits,frac_bits>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FloatFmt {
    pub exp_bits: u32,
    pub frac_bits: u32,
}

impl FloatFmt {
    pub const fn new(exp_bits: u32, frac_bits: u32) -> FloatFmt {
        FloatFmt {
            exp_bits,
            frac_bits,
        }
    }
    /// IEEE single, `float<8,23>`.
    pub const SINGLE: FloatFmt = FloatFmt::new(8, 23);
    pub const fn width(self) -> u32 {
        1 + self.exp_bits + self.frac_bits
    }
    pub fn is_valid(self) -> bool {
        (2..=8).contains(&self.exp_bits) && (1..=23).contains(&self.frac_bits)
    }
    pub const fn bias(self) -> i32 {
        (1 << (self.exp_bits - 1)) - 1
    }
    /// The canonical NaN: sign 0, exponent all ones, fraction MSB set, rest 0.
    pub const fn canonical_nan(self) -> u64 {
        let exp_all = ((1u64 << self.exp_bits) - 1) << self.frac_bits;
        exp_all | (1u64 << (self.frac_bits - 1))
    }
}

/// The format of a field or immediate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    Fixed(FixedFmt),
    Float(FloatFmt),
}

impl Format {
    pub const fn width(self) -> u32 {
        match self {
            Format::Fixed(f) => f.width(),
            Format::Float(f) => f.width(),
        }
    }
    pub fn is_valid(self) -> bool {
        match self {
            Format::Fixed(f) => f.is_valid(),
            Format::Float(f) => f.is_valid(),
        }
    }
    pub fn is_float(self) -> bool {
        matches!(self, Format::Float(_))
    }
    pub fn fixed(self) -> Option<FixedFmt> {
        match self {
            Format::Fixed(f) => Some(f),
            Format::Float(_) => None,
        }
    }
    pub fn float(self) -> Option<FloatFmt> {
        match self {
            Format::Float(f) => Some(f),
            Format::Fixed(_) => None,
        }
    }
}

impl fmt::Display for FixedFmt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = if self.signed { 's' } else { 'u' };
        write!(f, "{s}.fixed<{},{}>", self.size, self.exp)
    }
}

impl fmt::Display for FloatFmt {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "float<{},{}>", self.exp_bits, self.frac_bits)
    }
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Format::Fixed(x) => x.fmt(f),
            Format::Float(x) => x.fmt(f),
        }
    }
}

/// A field of pixel memory, `m[addr:width] FORMAT`: bits `addr .. addr + width` of
/// every PE, read as a value of `fmt`. Valid when `1 ≤ width ≤ 64`,
/// `width == fmt.width()` and `addr + width ≤ preset.mem_bits`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Field {
    pub addr: u32,
    pub width: u32,
    pub fmt: Format,
}

impl Field {
    /// A field whose width is its format's.
    pub const fn new(addr: u32, fmt: Format) -> Field {
        Field {
            addr,
            width: fmt.width(),
            fmt,
        }
    }
    pub const fn fixed(addr: u32, fmt: FixedFmt) -> Field {
        Field::new(addr, Format::Fixed(fmt))
    }
    pub const fn float(addr: u32, fmt: FloatFmt) -> Field {
        Field::new(addr, Format::Float(fmt))
    }
    /// A one-bit `u.fixed<1,0>` field (compare results, enable flags).
    pub const fn flag(addr: u32) -> Field {
        Field::fixed(addr, FixedFmt::BOOL)
    }
    /// One past the last bit.
    pub const fn end(&self) -> u64 {
        self.addr as u64 + self.width as u64
    }
    pub fn overlaps(&self, other: &Field) -> bool {
        (self.addr as u64) < other.end() && (other.addr as u64) < self.end()
    }
}

/// A field of the `pxpl5` backing store, `b[addr:width]`: raw bits, no format.
/// Valid when `1 ≤ width ≤ 64` and `addr + width ≤ preset.backing_bits`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BackingField {
    pub addr: u32,
    pub width: u32,
}

/// The value of an immediate (see the module's rules on immediates).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ImmValue {
    /// An integer real value, `#-5`, `#12`. Rounded/saturated into the context format.
    Int(i64),
    /// A real value, `#1.5`, `#-0.25`, `#1e-3` (finite; never NaN). Rounded into the
    /// context format (round to nearest, ties to even; saturate for fixed, overflow
    /// to infinity for float). A negative zero `#-0.0` is kept as −0 in floats.
    Real(f64),
    /// Raw bits, `#0x3f800000`: must fit the context format's width.
    Bits(u64),
}

/// A uniform immediate broadcast from the host, with an optional explicit format.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Imm {
    pub value: ImmValue,
    pub fmt: Option<Format>,
}

impl Imm {
    pub const fn int(v: i64) -> Imm {
        Imm {
            value: ImmValue::Int(v),
            fmt: None,
        }
    }
    pub const fn real(v: f64) -> Imm {
        Imm {
            value: ImmValue::Real(v),
            fmt: None,
        }
    }
    pub const fn bits(v: u64) -> Imm {
        Imm {
            value: ImmValue::Bits(v),
            fmt: None,
        }
    }
    pub const fn with_fmt(self, fmt: Format) -> Imm {
        Imm {
            value: self.value,
            fmt: Some(fmt),
        }
    }
}

/// A source operand: a field, or an immediate broadcast to every PE.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Operand {
    Field(Field),
    Imm(Imm),
}

impl Operand {
    pub fn field(&self) -> Option<&Field> {
        match self {
            Operand::Field(f) => Some(f),
            Operand::Imm(_) => None,
        }
    }
}

impl From<Field> for Operand {
    fn from(f: Field) -> Operand {
        Operand::Field(f)
    }
}

impl From<Imm> for Operand {
    fn from(i: Imm) -> Operand {
        Operand::Imm(i)
    }
}

/// How [`Instr::Cvt`] treats bits that do not fit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CvtMode {
    /// Round to nearest, ties to even; saturate on overflow (the default, `cvt`).
    Round,
    /// Fixed → fixed only (`cvt.wrap`): truncate (round toward −∞, i.e. drop the
    /// low bits of the two's complement value) and keep the low `width` bits of the
    /// result (wrap modulo `2^width`, then read in the destination's signedness).
    Wrap,
}

/// One-source operations. See [`Instr::Un`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum UnOp {
    Neg,
    Abs,
    Not,
    Sqrt,
    Floor,
}

/// Two-source arithmetic and logic operations. See [`Instr::Bin`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Rem,
    Min,
    Max,
    And,
    Or,
    Xor,
}

/// Comparisons, writing a one-bit result. See [`Instr::Cmp`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CmpOp {
    Eq,
    Ne,
    Lt,
    Le,
    Gt,
    Ge,
}

/// Shift direction. See [`Instr::Shift`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShiftOp {
    Shl,
    Shr,
}

/// A shift amount: a uniform count or a per-pixel unsigned field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ShiftAmount {
    /// `#k`, any `u32` (amounts ≥ the width are allowed, see [`Instr::Shift`]).
    Imm(u32),
    /// A field of an unsigned fixed format with exponent 0 (`u.fixed<k,0>`), read as
    /// a non-negative integer per PE.
    Field(Field),
}

/// One instruction of an IGStream.
///
/// Notation: `D` is the destination field, `A`, `B`, `C` the sources read as values of
/// their formats; "fixed op" means every operand has a fixed format, "float op" that
/// every operand has a float format (mixing kinds in one instruction is rejected,
/// E0811, except where the variant says so).
#[derive(Clone, Debug, PartialEq)]
pub enum Instr {
    /// `mov D, A`: copy. `A` must have exactly `D`'s format (E0811), so this is a
    /// bit copy. With an immediate `A` (encoded in `D`'s format unless it has its own,
    /// which must then equal `D`'s) it is a broadcast.
    Mov { d: Field, a: Operand },
    /// `cvt D, A` / `cvt.wrap D, A`: format conversion between any two formats.
    /// * fixed → fixed: `round(A → D)` (align binary points by the exponents, round
    ///   to nearest even, saturate); with `Wrap`: floor then wrap (see [`CvtMode`]).
    /// * fixed → float: the exact value rounded to the float format.
    /// * float → fixed: NaN → 0; +inf → the format's maximum, −inf → its minimum;
    ///   finite → `round(A → D)` (−0 → 0).
    /// * float → float: exact value rounded to `D`'s format; ±inf and ±0 keep their
    ///   sign; NaN → canonical NaN.
    ///
    /// `Wrap` is only valid fixed → fixed (E0811).
    Cvt { d: Field, a: Operand, mode: CvtMode },
    /// One-source operations.
    /// * `neg D, A` fixed: `round(−A → D)`; float (`D`, `A` the same format): the
    ///   sign bit flipped (`−(+0) = −0`, `−inf = −inf`); a NaN gives the canonical NaN.
    /// * `abs D, A` fixed: `round(|A| → D)`; float: sign bit cleared (NaN →
    ///   canonical NaN).
    /// * `not D, A`: fixed only, `D` and `A` the same format: bitwise complement of
    ///   the raw bits.
    /// * `sqrt D, A` fixed: `round(√A → D)`, i.e. the stored result is the integer
    ///   nearest to `√(S_A · 2^(2·e_D − e_A))`; requires `0 ≤ 2·e_D − e_A ≤ 64`
    ///   (E0811); a negative `A` gives 0. Float (same format): correctly rounded
    ///   square root; `√−0 = −0`; negative (non-zero) or NaN → canonical NaN;
    ///   `√+inf = +inf`.
    /// * `floor D, A`: float only (same format): the largest integer ≤ `A`; ±0, ±inf
    ///   unchanged; `floor(−0.5) = −1`; `floor(0.5) = +0`; NaN → canonical NaN.
    Un { op: UnOp, d: Field, a: Operand },
    /// Two-source operations.
    ///
    /// Fixed (`D` any fixed format unless said otherwise):
    /// * `add`/`sub`: `A` and `B` must share the exponent (signedness and widths
    ///   may differ); `round(A ± B → D)` from the exact sum/difference.
    /// * `mul`: any fixed `A`, `B`: `round(A · B → D)` from the exact product (exponent
    ///   `e_A + e_B`).
    /// * `div`: `round(A / B → D)` from the exact quotient: the stored result is the
    ///   integer nearest (ties to even) to `S_A · 2^k / S_B` with
    ///   `k = e_D + e_B − e_A`, which must be in −64..=64 (E0811). Division by zero:
    ///   `A > 0` → `D`'s maximum, `A < 0` → `D`'s minimum, `A = 0` → 0.
    /// * `rem`: `A` and `B` share the exponent; the remainder of the integer division
    ///   of the stored values truncated toward zero (`S_A − S_B · trunc(S_A/S_B)`, its
    ///   sign is `A`'s), at that exponent, then `round(· → D)`. `rem` by zero gives
    ///   `round(A → D)`.
    /// * `min`/`max`: `A` and `B` share the exponent; `round(min/max(A, B) → D)`.
    /// * `and`/`or`/`xor`: `D`, `A`, `B` all the same format; bitwise on raw bits.
    ///
    /// Float (`D`, `A`, `B` all the same float format; `rem`, `and`, `or`, `xor` are
    /// fixed only, E0811):
    /// * `add`/`sub`/`mul`/`div`: correctly rounded IEEE results: `x/±0` = ±inf with
    ///   the XOR sign for `x ≠ 0`, `0/0`, `inf − inf`, `0 · inf`, `inf/inf` → canonical NaN.
    /// * `min`/`max`: if exactly one source is NaN the other is the result; both NaN →
    ///   canonical NaN; `min(−0, +0) = −0`, `max(−0, +0) = +0` (either order).
    Bin {
        op: BinOp,
        d: Field,
        a: Operand,
        b: Operand,
    },
    /// `shl D, A, amount` / `shr D, A, amount`: shifts of the raw bits within the
    /// width; `D` and `A` the same fixed format (the binary point stays, as in the
    /// language). `shl` shifts in zeros and drops bits shifted past the top (no
    /// saturation); `shr` is arithmetic for signed formats (copies the sign bit),
    /// logical for unsigned. Amount ≥ width: `shl` → 0; `shr` → 0, or all ones for a
    /// negative signed value.
    Shift {
        op: ShiftOp,
        d: Field,
        a: Operand,
        amount: ShiftAmount,
    },
    /// `eq/ne/lt/le/gt/ge D, A, B`: `D` must be `u.fixed<1,0>` (E0811); writes 1 if the
    /// relation holds, else 0. Fixed: `A`, `B` share the exponent, compared as exact
    /// values (signedness may differ). Float: `A`, `B` the same float format, IEEE
    /// comparison: `−0 = +0`; any NaN makes `eq lt le gt ge` false and `ne` true.
    Cmp {
        op: CmpOp,
        d: Field,
        a: Operand,
        b: Operand,
    },
    /// `sel D, C, A, B`: `D = C ? A : B` per PE. `C` is a one-bit field (any one-bit
    /// format; its raw bit is the condition) or an immediate. Fixed: `A` and `B` share
    /// the exponent, the chosen value is `round(· → D)`. Float: `D`, `A`, `B` the same
    /// float format, a bit copy of the chosen source.
    Sel {
        d: Field,
        c: Operand,
        a: Operand,
        b: Operand,
    },
    /// `lin D, #A, #B, #C`: the linear expression evaluator. `D` fixed. At every PE,
    /// with `x`, `y` its screen position (region origin + PE column/row, integers),
    /// the stored result is `sat(a·x + b·y + c)`, computed exactly, where `a`, `b`,
    /// `c` are the coefficients encoded as stored integers **at `D`'s exponent** in
    /// a 64-bit signed coefficient register (`s.fixed<63, e_D>`; rounding to nearest
    /// even and saturating to 64 bits; an explicit immediate format is ignored for
    /// coefficients except that `Bits` are read as a two's complement `i64`).
    /// So the real value is `A·x + B·y + C` up to the coefficients' rounding.
    Lin { d: Field, coef: [Imm; 3] },
    /// `quad D, #A, #B, #C, #D, #E, #F`: the quadratic expression evaluator,
    /// `sat(a·x² + b·x·y + c·y² + d·x + e·y + f)` exactly, coefficients encoded as for
    /// [`Instr::Lin`] (stored integers at `D`'s exponent, 64-bit signed).
    Quad { d: Field, coef: [Imm; 6] },
    /// `en.and F`: `E := E & F` in every PE; `F` any one-bit field.
    EnAnd { f: Field },
    /// `en.save F`: `F := E` in **every** PE (enabled or not); opens a save scope.
    /// `F` must be a one-bit field. While the scope is open, no instruction may write
    /// a field overlapping `F` (E0814).
    EnSave { f: Field },
    /// `en.restore F`: `E := F` in every PE; closes the innermost save scope, which
    /// must be `F`'s (E0813).
    EnRestore { f: Field },
    /// `en.else F`: `E := F & !E` in every PE (invert within the saved parent);
    /// `F` must be the innermost open save scope's field (E0813).
    EnElse { f: Field },
    /// `en.all`: `E := 1` in every PE.
    EnAll,
    /// `any`: the OR of all PEs' enable flags, returned to the host (recorded in
    /// the run report, in order). Writes nothing.
    Any,
    /// `skip.none #N`: the host sequencer asks the array whether any PE is enabled
    /// (the `any` OR) and, if none is, skips the next `N` instructions of the
    /// stream; otherwise it goes on with the next one. Writes nothing. Forward only,
    /// so every stream still ends. The validator (E0818) accepts it only when the
    /// skipped range is *skippable*: it lies within the stream, is balanced in save
    /// scopes (every `en.restore`/`en.else` in it closes or inverts a scope opened
    /// in it, every scope opened in it closes in it), contains no `en.all`, `any` or
    /// `out`, contains every nested `skip.none`'s range, and no instruction after it
    /// reads a flag saved inside it before writing that flag. Then, when no PE is
    /// enabled, running the range would change only those saved flags (to 0), so
    /// skipping it leaves every bit the stream reads later as running it would
    /// (`docs/igstream.md` has the proof). Costs the `any` latency.
    SkipNone { n: u32 },
    /// `out NAME, F1, F2, …`: marks fields as the region's result channel `NAME`
    /// (`color` with 1, 3 or 4 fields is the image; `depth` …). Writes nothing; a
    /// later mark of the same name replaces the earlier. Costs 0 cycles.
    Out { name: String, fields: Vec<Field> },
    /// `print "TEXT", F1, …`: host-side trace of the fields' values at the debug PE
    /// chosen by the run options, printed only if that PE is enabled; no cycles,
    /// no effect on the machine state. Each field's value replaces the first
    /// `<m[ADDR]>` placeholder for its address in `TEXT` after the previous
    /// field's; a field with no placeholder is listed after the text.
    Print { text: String, fields: Vec<Field> },
    /// `load D, b[addr:width]`: copies raw bits from the PE's backing store into `D`
    /// (widths must be equal, E0811); masked by enable like any write.
    Load { d: Field, src: BackingField },
    /// `store b[addr:width], A`: copies `A`'s raw bits into the PE's backing store
    /// (widths equal); masked by enable.
    Store { dst: BackingField, a: Field },
}

/// A resolved instruction stream: what the executor and reference interpreter run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stream {
    pub instrs: Vec<Instr>,
}

impl Stream {
    pub fn new(instrs: Vec<Instr>) -> Stream {
        Stream { instrs }
    }
}

impl UnOp {
    pub fn mnemonic(self) -> &'static str {
        match self {
            UnOp::Neg => "neg",
            UnOp::Abs => "abs",
            UnOp::Not => "not",
            UnOp::Sqrt => "sqrt",
            UnOp::Floor => "floor",
        }
    }
    pub const ALL: [UnOp; 5] = [UnOp::Neg, UnOp::Abs, UnOp::Not, UnOp::Sqrt, UnOp::Floor];
}

impl BinOp {
    pub fn mnemonic(self) -> &'static str {
        match self {
            BinOp::Add => "add",
            BinOp::Sub => "sub",
            BinOp::Mul => "mul",
            BinOp::Div => "div",
            BinOp::Rem => "rem",
            BinOp::Min => "min",
            BinOp::Max => "max",
            BinOp::And => "and",
            BinOp::Or => "or",
            BinOp::Xor => "xor",
        }
    }
    pub const ALL: [BinOp; 10] = [
        BinOp::Add,
        BinOp::Sub,
        BinOp::Mul,
        BinOp::Div,
        BinOp::Rem,
        BinOp::Min,
        BinOp::Max,
        BinOp::And,
        BinOp::Or,
        BinOp::Xor,
    ];
}

impl CmpOp {
    pub fn mnemonic(self) -> &'static str {
        match self {
            CmpOp::Eq => "eq",
            CmpOp::Ne => "ne",
            CmpOp::Lt => "lt",
            CmpOp::Le => "le",
            CmpOp::Gt => "gt",
            CmpOp::Ge => "ge",
        }
    }
    pub const ALL: [CmpOp; 6] = [
        CmpOp::Eq,
        CmpOp::Ne,
        CmpOp::Lt,
        CmpOp::Le,
        CmpOp::Gt,
        CmpOp::Ge,
    ];
}

impl ShiftOp {
    pub fn mnemonic(self) -> &'static str {
        match self {
            ShiftOp::Shl => "shl",
            ShiftOp::Shr => "shr",
        }
    }
}

impl Instr {
    /// The mnemonic as written in `.pfs` text.
    pub fn mnemonic(&self) -> &'static str {
        match self {
            Instr::Mov { .. } => "mov",
            Instr::Cvt {
                mode: CvtMode::Round,
                ..
            } => "cvt",
            Instr::Cvt {
                mode: CvtMode::Wrap,
                ..
            } => "cvt.wrap",
            Instr::Un { op, .. } => op.mnemonic(),
            Instr::Bin { op, .. } => op.mnemonic(),
            Instr::Shift { op, .. } => op.mnemonic(),
            Instr::Cmp { op, .. } => op.mnemonic(),
            Instr::Sel { .. } => "sel",
            Instr::Lin { .. } => "lin",
            Instr::Quad { .. } => "quad",
            Instr::EnAnd { .. } => "en.and",
            Instr::EnSave { .. } => "en.save",
            Instr::EnRestore { .. } => "en.restore",
            Instr::EnElse { .. } => "en.else",
            Instr::EnAll => "en.all",
            Instr::Any => "any",
            Instr::SkipNone { .. } => "skip.none",
            Instr::Out { .. } => "out",
            Instr::Print { .. } => "print",
            Instr::Load { .. } => "load",
            Instr::Store { .. } => "store",
        }
    }

    /// The pixel field this instruction writes (masked by enable), if any.
    /// `en.save` writes its flag in every PE and is reported here too.
    pub fn dest(&self) -> Option<&Field> {
        match self {
            Instr::Mov { d, .. }
            | Instr::Cvt { d, .. }
            | Instr::Un { d, .. }
            | Instr::Bin { d, .. }
            | Instr::Shift { d, .. }
            | Instr::Cmp { d, .. }
            | Instr::Sel { d, .. }
            | Instr::Lin { d, .. }
            | Instr::Quad { d, .. }
            | Instr::Load { d, .. } => Some(d),
            Instr::EnSave { f } => Some(f),
            _ => None,
        }
    }

    /// Every pixel field the instruction reads (sources, flags, shift amounts,
    /// traced and marked fields).
    pub fn reads(&self) -> Vec<Field> {
        fn op(o: &Operand, v: &mut Vec<Field>) {
            if let Operand::Field(f) = o {
                v.push(*f);
            }
        }
        let mut v = Vec::new();
        match self {
            Instr::Mov { a, .. } | Instr::Cvt { a, .. } | Instr::Un { a, .. } => op(a, &mut v),
            Instr::Bin { a, b, .. } | Instr::Cmp { a, b, .. } => {
                op(a, &mut v);
                op(b, &mut v);
            }
            Instr::Shift { a, amount, .. } => {
                op(a, &mut v);
                if let ShiftAmount::Field(f) = amount {
                    v.push(*f);
                }
            }
            Instr::Sel { c, a, b, .. } => {
                op(c, &mut v);
                op(a, &mut v);
                op(b, &mut v);
            }
            Instr::EnAnd { f } | Instr::EnRestore { f } | Instr::EnElse { f } => v.push(*f),
            Instr::Out { fields, .. } | Instr::Print { fields, .. } => v.extend(fields),
            Instr::Store { a, .. } => v.push(*a),
            Instr::Lin { .. }
            | Instr::Quad { .. }
            | Instr::EnSave { .. }
            | Instr::EnAll
            | Instr::Any
            | Instr::SkipNone { .. }
            | Instr::Load { .. } => {}
        }
        v
    }
}
