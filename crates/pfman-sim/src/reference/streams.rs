//! Random well-formed instruction streams and random initial memory, for the
//! differential tests (fast executor versus [`super::interp`]) and for benchmarks.
//!
//! A stream from [`gen_stream`] obeys every rule of [`crate::isa`]: fields lie inside
//! pixel memory with their format's width (1–64), operand formats satisfy each
//! instruction's rule, immediates fit, enable save/restore is balanced (every scope
//! closed at the end, `en.else` and `en.restore` name the innermost scope) and no
//! instruction writes a saved flag while its scope is open. Saved flags are taken
//! from the top [`FLAG_BITS`] bits of memory; other fields mostly lie below them but
//! now and then anywhere (reading open flags, writing closed ones). Everything else —
//! sources overlapping destinations, fields crossing 64-bit words, shifts by more
//! than the width, immediates that saturate — is fair game.
//!
//! Randomness is a small seeded generator ([`Rng`]) so that a failing case is
//! reproduced from its seed alone.

use crate::isa::{
    BackingField, BinOp, CmpOp, CvtMode, Field, FixedFmt, FloatFmt, Format, Imm, ImmValue, Instr,
    Operand, ShiftAmount, ShiftOp, Stream, UnOp,
};
use crate::preset::Preset;

/// Bits at the top of pixel memory reserved for saved enable flags.
pub const FLAG_BITS: u32 = 16;

/// splitmix64: a tiny, well-mixed, seedable generator.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`; 0 when `n == 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        if n == 0 { 0 } else { self.next_u64() % n }
    }
    /// Uniform in `lo..=hi`.
    pub fn range(&mut self, lo: i64, hi: i64) -> i64 {
        if hi <= lo {
            return lo;
        }
        lo + self.below((hi - lo) as u64 + 1) as i64
    }
    /// True with probability `num / den`.
    pub fn chance(&mut self, num: u64, den: u64) -> bool {
        self.below(den) < num
    }
    /// One element of a slice.
    ///
    /// # Panics
    /// On an empty slice (callers pass fixed, non-empty lists).
    pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len() as u64) as usize]
    }
}

/// Fill a region's pixel memory with random contents: each 16-bit chunk is random,
/// all zeros or all ones (so zeros, −1, saturated values, ±0, infinities and NaNs
/// turn up often), the same for the backing store; enable flags random.
pub fn random_memory(rng: &mut Rng, region: &mut crate::region::Region) {
    let mem_bits = region.preset().mem_bits;
    let backing_bits = region.preset().backing_bits;
    for pe in 0..region.pes() {
        let mut addr = 0;
        while addr < mem_bits {
            let w = (mem_bits - addr).min(16);
            let v = chunk(rng);
            region.write(pe, Field::fixed(addr, FixedFmt::u(w, 0)), v);
            addr += w;
        }
        let mut addr = 0;
        while addr < backing_bits {
            let w = (backing_bits - addr).min(16);
            let v = chunk(rng);
            region.write_backing(pe, BackingField { addr, width: w }, v);
            addr += w;
        }
        let on = rng.chance(3, 4);
        region.set_enabled(pe, on);
    }
}

fn chunk(rng: &mut Rng) -> u64 {
    match rng.below(6) {
        0 => 0,
        1 => 0xFFFF,
        _ => rng.next_u64() & 0xFFFF,
    }
}

/// The test preset: a small custom array (default 8 × 4 PEs, 512 bits each, a
/// 256-bit backing store, byte-serial ALU).
pub fn small_preset() -> Preset {
    Preset {
        name: "ref-test-8x4".into(),
        cols: 8,
        rows: 4,
        mem_bits: 512,
        backing_bits: 256,
        alu_width: 8,
        clock_hz: 100_000_000,
    }
}

/// Generates streams for one preset.
pub struct Gen<'a> {
    /// The randomness.
    pub rng: &'a mut Rng,
    data_end: u32,
    mem_bits: u32,
    flag_base: u32,
    backing_bits: u32,
    open: Vec<Field>,
    /// Inside a skipped range: the scope depth at its start (no restore or else
    /// below it) — and no `en.all`, `any`, `out`.
    floor: Option<usize>,
}

/// A random well-formed stream of about `len` instructions for `preset` (which needs
/// at least 64 + [`FLAG_BITS`] bits of memory; a smaller one gets only enable and
/// `any` instructions).
pub fn gen_stream(rng: &mut Rng, preset: &Preset, len: usize) -> Stream {
    let mut g = Gen::new(rng, preset);
    let mut instrs = Vec::with_capacity(len + 8);
    while instrs.len() < len {
        if g.data_end >= 64 && g.rng.chance(1, 14) {
            g.skip_block(&mut instrs, 0);
        } else {
            instrs.push(g.instr());
        }
    }
    while let Some(f) = g.open.pop() {
        instrs.push(Instr::EnRestore { f });
    }
    Stream::new(instrs)
}

const NAMES: [&str; 3] = ["color", "depth", "aux"];

impl<'a> Gen<'a> {
    /// A generator for `preset`.
    pub fn new(rng: &'a mut Rng, preset: &Preset) -> Gen<'a> {
        let flag_base = preset.mem_bits.saturating_sub(FLAG_BITS);
        Gen {
            rng,
            data_end: flag_base,
            mem_bits: preset.mem_bits,
            flag_base,
            backing_bits: preset.backing_bits,
            open: Vec::new(),
            floor: None,
        }
    }

    /// A `skip.none` and the skippable range it guards: often after disabling every
    /// PE (`mov F, #0` then `en.and F`) so that it skips; a balanced body without
    /// `en.all`, `any` or `out`, perhaps with a nested skip; then a write of every
    /// flag the body saved (those flags are dead after a skipped range).
    fn skip_block(&mut self, out: &mut Vec<Instr>, nesting: u32) {
        if self.rng.chance(1, 2)
            && let Some(f) = self.free_flag()
        {
            out.push(Instr::Mov {
                d: f,
                a: Operand::Imm(Imm::int(0)),
            });
            out.push(Instr::EnAnd { f });
        }
        let at = out.len();
        out.push(Instr::SkipNone { n: 0 });
        let outer = self.floor.replace(self.open.len());
        let floor = self.open.len();
        let k = self.rng.range(0, 8);
        for _ in 0..k {
            if nesting < 2 && self.rng.chance(1, 6) {
                self.skip_block(out, nesting + 1);
            } else {
                out.push(self.instr());
            }
        }
        while self.open.len() > floor {
            if let Some(f) = self.open.pop() {
                out.push(Instr::EnRestore { f });
            }
        }
        self.floor = outer;
        let n = (out.len() - at - 1) as u32;
        out[at] = Instr::SkipNone { n };
        let saved: Vec<Field> = out[at + 1..]
            .iter()
            .filter_map(|i| match i {
                Instr::EnSave { f } => Some(*f),
                _ => None,
            })
            .collect();
        for f in saved {
            out.push(Instr::Mov {
                d: f,
                a: Operand::Imm(Imm::int(0)),
            });
        }
    }

    /// A flag bit that no open scope uses.
    fn free_flag(&mut self) -> Option<Field> {
        let free: Vec<u32> = (self.flag_base..self.flag_base + FLAG_BITS)
            .filter(|a| self.open.iter().all(|f| f.addr != *a))
            .collect();
        if free.is_empty() {
            return None;
        }
        Some(Field::flag(self.rng.pick(&free)))
    }

    // ---- formats -----------------------------------------------------------------

    fn exp(&mut self) -> i32 {
        if self.rng.chance(1, 40) {
            self.rng.range(
                i64::from(crate::isa::MIN_FIXED_EXP),
                i64::from(crate::isa::MAX_FIXED_EXP),
            ) as i32
        } else if self.rng.chance(1, 8) {
            self.rng.range(-40, 60) as i32
        } else {
            self.rng.range(-4, 12) as i32
        }
    }

    /// A fixed format of a random class with the given exponent.
    fn fixed_with(&mut self, exp: i32) -> FixedFmt {
        let fmt = match self.rng.below(4) {
            0 => FixedFmt::s(self.rng.range(0, 15) as u32, exp),
            1 => FixedFmt::s(self.rng.range(16, 63) as u32, exp),
            2 => FixedFmt::u(self.rng.range(1, 16) as u32, exp),
            _ => FixedFmt::u(self.rng.range(17, 64) as u32, exp),
        };
        if fmt.width() > self.data_end {
            FixedFmt::u(1, exp)
        } else {
            fmt
        }
    }

    fn fixed(&mut self) -> FixedFmt {
        let e = self.exp();
        self.fixed_with(e)
    }

    fn float(&mut self) -> FloatFmt {
        match self.rng.below(4) {
            0 | 1 => FloatFmt::SINGLE,
            2 => FloatFmt::new(5, 10),
            _ => FloatFmt::new(self.rng.range(2, 8) as u32, self.rng.range(1, 23) as u32),
        }
    }

    // ---- fields and operands -----------------------------------------------------

    /// A field of `fmt` anywhere in the data area.
    fn field(&mut self, fmt: Format) -> Field {
        // now and then anywhere in memory, saved-flag bits included (reading them is
        // fine; [`Gen::dest`] keeps writes off the open ones)
        let end = if self.rng.chance(1, 8) {
            self.mem_bits
        } else {
            self.data_end
        };
        let w = fmt.width().min(end.max(1));
        let addr = self.rng.below(u64::from(end - w) + 1) as u32;
        Field::new(addr, fmt)
    }

    fn flag_field(&mut self) -> Field {
        let fmt = if self.rng.chance(1, 4) {
            FixedFmt::s(0, self.rng.range(-3, 3) as i32)
        } else {
            FixedFmt::BOOL
        };
        self.field(Format::Fixed(fmt))
    }

    /// An immediate value meant for format `fmt`.
    fn imm_value(&mut self, fmt: Format) -> ImmValue {
        if let Format::Float(f) = fmt
            && self.rng.chance(1, 4)
        {
            // ±0, ±∞, a NaN with a payload, the largest finite, the smallest subnormal
            let (e, fr) = (f.exp_bits, f.frac_bits);
            let sign = 1u64 << (e + fr);
            let inf = ((1u64 << e) - 1) << fr;
            let s = if self.rng.chance(1, 2) { sign } else { 0 };
            let payload = self.rng.next_u64() & ((1u64 << fr) - 1);
            let v = self.rng.pick(&[0, inf, inf | 1 | payload, inf - 1, 1]);
            return ImmValue::Bits(s | v);
        }
        match self.rng.below(3) {
            0 => ImmValue::Bits(self.rng.next_u64() & low_mask(fmt.width())),
            1 => ImmValue::Int(match self.rng.below(4) {
                0 => self.rng.range(-3, 3),
                1 => self.rng.range(-1000, 1000),
                2 => self.rng.pick(&[i64::MIN, i64::MAX, -1, 1 << 40]),
                _ => self.rng.next_u64() as i64 >> self.rng.below(64),
            }),
            _ => ImmValue::Real(self.real(fmt)),
        }
    }

    /// A finite real near the interesting range of `fmt`, often on a rounding tie.
    fn real(&mut self, fmt: Format) -> f64 {
        let unit = match fmt {
            Format::Fixed(f) => (-f64::from(f.exp)).exp2(),
            Format::Float(_) => 2f64.powi(self.rng.range(-30, 30) as i32),
        };
        match self.rng.below(6) {
            0 => -0.0,
            1 => (self.rng.range(-64, 64) as f64 + 0.5) * unit, // a tie
            2 => (self.rng.range(-1 << 20, 1 << 20) as f64) * unit / 1024.0,
            3 => {
                2f64.powi(self.rng.range(-160, 140) as i32)
                    * if self.rng.chance(1, 2) { -1.0 } else { 1.0 }
            }
            _ => {
                (self.rng.next_u64() as i64 as f64) * unit / 2f64.powi(self.rng.range(0, 60) as i32)
            }
        }
    }

    /// A source of effective format `fmt`: a field, or an immediate whose format is
    /// explicit (or implicit when `ctx` is `fmt`).
    fn source(&mut self, fmt: Format, ctx: Option<Format>) -> Operand {
        if self.rng.chance(4, 5) {
            return Operand::Field(self.field(fmt));
        }
        let value = self.imm_value(fmt);
        if ctx == Some(fmt) && self.rng.chance(1, 2) {
            Operand::Imm(Imm { value, fmt: None })
        } else {
            Operand::Imm(Imm {
                value,
                fmt: Some(fmt),
            })
        }
    }

    /// Two sources of effective formats `fa`, `fb` for an instruction whose
    /// destination has format `fd` (the immediates' context follows the ISA rule:
    /// first field source, else the destination).
    fn sources2(&mut self, fa: Format, fb: Format, fd: Format) -> (Operand, Operand) {
        let a_field = self.rng.chance(4, 5);
        let b_field = self.rng.chance(4, 5);
        let ctx = if a_field {
            fa
        } else if b_field {
            fb
        } else {
            fd
        };
        let a = if a_field {
            Operand::Field(self.field(fa))
        } else {
            self.imm_in(fa, ctx)
        };
        let b = if b_field {
            Operand::Field(self.field(fb))
        } else {
            self.imm_in(fb, ctx)
        };
        (a, b)
    }

    fn imm_in(&mut self, fmt: Format, ctx: Format) -> Operand {
        let value = self.imm_value(fmt);
        let explicit = ctx != fmt || self.rng.chance(1, 2);
        Operand::Imm(Imm {
            value,
            fmt: explicit.then_some(fmt),
        })
    }

    /// A destination: a field that overlaps no open save scope's flag.
    fn dest(&mut self, fmt: Format) -> Field {
        for _ in 0..4 {
            let f = self.field(fmt);
            if self.open.iter().all(|o| !o.overlaps(&f)) {
                return f;
            }
        }
        let w = fmt.width().min(self.data_end.max(1));
        let addr = self.rng.below(u64::from(self.data_end - w) + 1) as u32;
        Field::new(addr, fmt)
    }

    // ---- instructions ------------------------------------------------------------

    /// One random instruction (enable scopes tracked).
    pub fn instr(&mut self) -> Instr {
        if self.data_end < 64 {
            return if self.rng.chance(1, 2) {
                Instr::EnAll
            } else {
                Instr::Any
            };
        }
        loop {
            let k = self.rng.below(100);
            let i = match k {
                0..=5 => self.mov(),
                6..=15 => self.cvt(),
                16..=25 => self.un(),
                26..=50 => self.bin(),
                51..=57 => self.shift(),
                58..=65 => self.cmp(),
                66..=71 => self.sel(),
                72..=75 => self.lin(),
                76..=78 => self.quad(),
                79..=90 => self.enable(),
                91..=92 if self.floor.is_none() => Some(Instr::Any),
                93..=94 if self.floor.is_none() => self.out(),
                91..=94 => None,
                95..=96 => self.print(),
                _ => self.backing(),
            };
            if let Some(i) = i {
                return i;
            }
        }
    }

    fn mov(&mut self) -> Option<Instr> {
        let fmt = self.any_format();
        let d = self.dest(fmt);
        let a = self.source(fmt, Some(fmt));
        Some(Instr::Mov { d, a })
    }

    fn any_format(&mut self) -> Format {
        if self.rng.chance(1, 3) {
            Format::Float(self.float())
        } else {
            Format::Fixed(self.fixed())
        }
    }

    fn cvt(&mut self) -> Option<Instr> {
        let wrap = self.rng.chance(1, 4);
        let (fa, fd) = if wrap {
            (Format::Fixed(self.fixed()), Format::Fixed(self.fixed()))
        } else {
            (self.any_format(), self.any_format())
        };
        let d = self.dest(fd);
        let a = self.source(fa, Some(fd));
        let mode = if wrap { CvtMode::Wrap } else { CvtMode::Round };
        Some(Instr::Cvt { d, a, mode })
    }

    fn un(&mut self) -> Option<Instr> {
        let op = self.rng.pick(&UnOp::ALL);
        let float = match op {
            UnOp::Not => false,
            UnOp::Floor => true,
            _ => self.rng.chance(1, 3),
        };
        let (fa, fd) = if float {
            let f = Format::Float(self.float());
            (f, f)
        } else {
            match op {
                UnOp::Not => {
                    let f = Format::Fixed(self.fixed());
                    (f, f)
                }
                UnOp::Sqrt => {
                    // 0 ≤ 2·e_D − e_A ≤ 64
                    let ea = self.exp();
                    let lo = (ea + 1).div_euclid(2);
                    let ed = self.rng.range(i64::from(lo), i64::from(lo) + 16) as i32;
                    let ed = ed.min((ea + 64).div_euclid(2));
                    (
                        Format::Fixed(self.fixed_with(ea)),
                        Format::Fixed(self.fixed_with(ed)),
                    )
                }
                _ => (Format::Fixed(self.fixed()), Format::Fixed(self.fixed())),
            }
        };
        let d = self.dest(fd);
        let a = self.source(fa, Some(fd));
        Some(Instr::Un { op, d, a })
    }

    fn bin(&mut self) -> Option<Instr> {
        let op = self.rng.pick(&BinOp::ALL);
        let float_ok = !matches!(op, BinOp::Rem | BinOp::And | BinOp::Or | BinOp::Xor);
        let (fa, fb, fd) = if float_ok && self.rng.chance(1, 3) {
            let f = Format::Float(self.float());
            (f, f, f)
        } else {
            match op {
                BinOp::And | BinOp::Or | BinOp::Xor => {
                    let f = Format::Fixed(self.fixed());
                    (f, f, f)
                }
                BinOp::Mul => (
                    Format::Fixed(self.fixed()),
                    Format::Fixed(self.fixed()),
                    Format::Fixed(self.fixed()),
                ),
                BinOp::Div => {
                    // k = e_D + e_B − e_A must be in −64..=64
                    let (mut ea, mut eb, mut ed) = (0, 0, 0);
                    for _ in 0..8 {
                        let (a, b) = (self.exp(), self.exp());
                        let d = a - b + self.rng.range(-24, 40) as i32;
                        if (crate::isa::MIN_FIXED_EXP..=crate::isa::MAX_FIXED_EXP).contains(&d) {
                            (ea, eb, ed) = (a, b, d);
                            break;
                        }
                    }
                    (
                        Format::Fixed(self.fixed_with(ea)),
                        Format::Fixed(self.fixed_with(eb)),
                        Format::Fixed(self.fixed_with(ed)),
                    )
                }
                _ => {
                    let e = self.exp();
                    (
                        Format::Fixed(self.fixed_with(e)),
                        Format::Fixed(self.fixed_with(e)),
                        Format::Fixed(self.fixed()),
                    )
                }
            }
        };
        let d = self.dest(fd);
        let (a, b) = self.sources2(fa, fb, fd);
        Some(Instr::Bin { op, d, a, b })
    }

    fn shift(&mut self) -> Option<Instr> {
        let op = if self.rng.chance(1, 2) {
            ShiftOp::Shl
        } else {
            ShiftOp::Shr
        };
        let f = Format::Fixed(self.fixed());
        let d = self.dest(f);
        let a = self.source(f, Some(f));
        let amount = if self.rng.chance(1, 2) {
            ShiftAmount::Imm(match self.rng.below(4) {
                0 => self.rng.range(64, 300) as u32,
                1 => f.width() + self.rng.below(3) as u32,
                _ => self.rng.below(u64::from(f.width())) as u32,
            })
        } else {
            let k = self.rng.range(1, 8) as u32;
            ShiftAmount::Field(self.field(Format::Fixed(FixedFmt::u(k, 0))))
        };
        Some(Instr::Shift { op, d, a, amount })
    }

    fn cmp(&mut self) -> Option<Instr> {
        let op = self.rng.pick(&CmpOp::ALL);
        let (fa, fb) = if self.rng.chance(1, 3) {
            let f = Format::Float(self.float());
            (f, f)
        } else {
            let e = self.exp();
            (
                Format::Fixed(self.fixed_with(e)),
                Format::Fixed(self.fixed_with(e)),
            )
        };
        let fd = Format::Fixed(FixedFmt::BOOL);
        let d = self.dest(fd);
        let (a, b) = self.sources2(fa, fb, fd);
        Some(Instr::Cmp { op, d, a, b })
    }

    fn sel(&mut self) -> Option<Instr> {
        let (fa, fb, fd) = if self.rng.chance(1, 3) {
            let f = Format::Float(self.float());
            (f, f, f)
        } else {
            let e = self.exp();
            (
                Format::Fixed(self.fixed_with(e)),
                Format::Fixed(self.fixed_with(e)),
                Format::Fixed(self.fixed()),
            )
        };
        let c = if self.rng.chance(5, 6) {
            Operand::Field(self.flag_field())
        } else {
            Operand::Imm(Imm {
                value: ImmValue::Bits(self.rng.below(2)),
                fmt: Some(Format::Fixed(FixedFmt::BOOL)),
            })
        };
        let d = self.dest(fd);
        let (a, b) = self.sources2(fa, fb, fd);
        Some(Instr::Sel { d, c, a, b })
    }

    fn coef(&mut self, fd: FixedFmt) -> Imm {
        let unit = (-f64::from(fd.exp)).exp2();
        let value = match self.rng.below(5) {
            0 => ImmValue::Int(self.rng.range(-20, 20)),
            1 => ImmValue::Real((self.rng.range(-4096, 4096) as f64) / 256.0),
            2 => ImmValue::Real((self.rng.range(-64, 64) as f64 + 0.5) * unit),
            3 => ImmValue::Bits(self.rng.next_u64() >> self.rng.below(64)),
            _ => ImmValue::Real(self.real(Format::Fixed(fd))),
        };
        Imm { value, fmt: None }
    }

    fn lin(&mut self) -> Option<Instr> {
        let fd = self.fixed();
        let d = self.dest(Format::Fixed(fd));
        let coef = [self.coef(fd), self.coef(fd), self.coef(fd)];
        Some(Instr::Lin { d, coef })
    }

    fn quad(&mut self) -> Option<Instr> {
        let fd = self.fixed();
        let d = self.dest(Format::Fixed(fd));
        let coef = std::array::from_fn(|_| self.coef(fd));
        Some(Instr::Quad { d, coef })
    }

    fn enable(&mut self) -> Option<Instr> {
        match self.rng.below(6) {
            0 | 1 => Some(Instr::EnAnd {
                f: self.flag_field(),
            }),
            2 => {
                if self.open.len() as u32 >= FLAG_BITS.min(8) {
                    return None;
                }
                // a flag bit not used by an open scope
                let free: Vec<u32> = (self.flag_base..self.flag_base + FLAG_BITS)
                    .filter(|a| self.open.iter().all(|f| f.addr != *a))
                    .collect();
                let addr = self.rng.pick(&free);
                let f = Field::flag(addr);
                self.open.push(f);
                Some(Instr::EnSave { f })
            }
            3 | 4 if self.open.len() <= self.floor.unwrap_or(0) => None,
            3 => self.open.last().copied().map(|f| Instr::EnElse { f }),
            4 => self.open.pop().map(|f| Instr::EnRestore { f }),
            _ if self.floor.is_some() => None,
            _ => Some(Instr::EnAll),
        }
    }

    fn some_fields(&mut self) -> Vec<Field> {
        let n = self.rng.range(1, 4);
        (0..n)
            .map(|_| {
                let f = self.any_format();
                self.field(f)
            })
            .collect()
    }

    fn out(&mut self) -> Option<Instr> {
        let name = self.rng.pick(&NAMES).to_string();
        Some(Instr::Out {
            name,
            fields: self.some_fields(),
        })
    }

    fn print(&mut self) -> Option<Instr> {
        Some(Instr::Print {
            text: "trace".into(),
            fields: self.some_fields(),
        })
    }

    fn backing(&mut self) -> Option<Instr> {
        if self.backing_bits == 0 {
            return None;
        }
        let f = self.any_format();
        let w = f.width();
        if w > self.backing_bits {
            return None;
        }
        let bf = BackingField {
            addr: self.rng.below(u64::from(self.backing_bits - w) + 1) as u32,
            width: w,
        };
        Some(if self.rng.chance(1, 2) {
            Instr::Load {
                d: self.dest(f),
                src: bf,
            }
        } else {
            Instr::Store {
                dst: bf,
                a: self.field(f),
            }
        })
    }
}

fn low_mask(w: u32) -> u64 {
    if w >= 64 { u64::MAX } else { (1u64 << w) - 1 }
}

// ---- coverage --------------------------------------------------------------------

/// The instruction variant of `i` as a coverage key: mnemonic plus operand kind
/// (`add.fixed`, `add.float`, `cvt.fixed>float`, `shl.imm`, `sel.float` …).
pub fn variant_key(i: &Instr) -> String {
    fn kind(f: Format) -> &'static str {
        if f.is_float() { "float" } else { "fixed" }
    }
    let src_fmt = |o: &Operand, d: Format| match o {
        Operand::Field(f) => f.fmt,
        Operand::Imm(imm) => imm.fmt.unwrap_or(d),
    };
    match i {
        Instr::Cvt { d, a, .. } => {
            format!(
                "{}.{}>{}",
                i.mnemonic(),
                kind(src_fmt(a, d.fmt)),
                kind(d.fmt)
            )
        }
        Instr::Un { d, .. } | Instr::Bin { d, .. } | Instr::Sel { d, .. } => {
            format!("{}.{}", i.mnemonic(), kind(d.fmt))
        }
        Instr::Cmp { a, b, .. } => {
            let f = a.field().or(b.field()).map(|f| f.fmt);
            let fa = match (a, f) {
                (Operand::Imm(imm), None) => imm.fmt.unwrap_or(Format::Fixed(FixedFmt::BOOL)),
                (_, Some(f)) => f,
                (Operand::Field(f), None) => f.fmt,
            };
            format!("{}.{}", i.mnemonic(), kind(fa))
        }
        Instr::Shift { amount, .. } => match amount {
            ShiftAmount::Imm(_) => format!("{}.imm", i.mnemonic()),
            ShiftAmount::Field(_) => format!("{}.field", i.mnemonic()),
        },
        _ => i.mnemonic().to_string(),
    }
}

/// Every variant key [`gen_stream`] is meant to produce.
pub fn all_variant_keys() -> Vec<String> {
    let mut v: Vec<String> = [
        "mov",
        "cvt.wrap.fixed>fixed",
        "lin",
        "quad",
        "en.and",
        "en.save",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for s in [
        "en.restore",
        "en.else",
        "en.all",
        "any",
        "skip.none",
        "out",
        "print",
        "load",
        "store",
    ] {
        v.push(s.into());
    }
    for a in ["fixed", "float"] {
        for d in ["fixed", "float"] {
            v.push(format!("cvt.{a}>{d}"));
        }
    }
    for op in UnOp::ALL {
        match op {
            UnOp::Not => v.push("not.fixed".into()),
            UnOp::Floor => v.push("floor.float".into()),
            _ => {
                v.push(format!("{}.fixed", op.mnemonic()));
                v.push(format!("{}.float", op.mnemonic()));
            }
        }
    }
    for op in BinOp::ALL {
        v.push(format!("{}.fixed", op.mnemonic()));
        if !matches!(op, BinOp::Rem | BinOp::And | BinOp::Or | BinOp::Xor) {
            v.push(format!("{}.float", op.mnemonic()));
        }
    }
    for op in CmpOp::ALL {
        v.push(format!("{}.fixed", op.mnemonic()));
        v.push(format!("{}.float", op.mnemonic()));
    }
    for s in [
        "shl.imm",
        "shl.field",
        "shr.imm",
        "shr.field",
        "sel.fixed",
        "sel.float",
    ] {
        v.push(s.into());
    }
    v
}

/// The format class of a format: `s.small` / `s.large` (signed fixed up to / over 16
/// bits), `u.small` / `u.large`, `float.single`, `float.narrow`.
pub fn format_class(f: Format) -> &'static str {
    match f {
        Format::Fixed(x) if x.signed && x.width() <= 16 => "s.small",
        Format::Fixed(x) if x.signed => "s.large",
        Format::Fixed(x) if x.width() <= 16 => "u.small",
        Format::Fixed(_) => "u.large",
        Format::Float(x) if x == FloatFmt::SINGLE => "float.single",
        Format::Float(_) => "float.narrow",
    }
}

/// The format classes every stream set should touch.
pub const ALL_FORMAT_CLASSES: [&str; 6] = [
    "s.small",
    "s.large",
    "u.small",
    "u.large",
    "float.single",
    "float.narrow",
];

/// Format classes of the fields and explicit immediates an instruction uses.
pub fn format_classes(i: &Instr) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = i.reads().iter().map(|f| format_class(f.fmt)).collect();
    if let Some(d) = i.dest() {
        v.push(format_class(d.fmt));
    }
    v
}
