//! Stream validation: everything that would make a stream unsafe or meaningless is
//! rejected before it runs, with an `E08xx` code, the instruction and the operand.

use std::fmt;

use crate::isa::*;
use crate::preset::Preset;

/// Why a stream cannot run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StreamError {
    /// Index of the offending instruction in the stream (`instrs.len()` for an
    /// error about the end of the stream, e.g. an unclosed save scope).
    pub index: usize,
    /// Position of the operand as written (0 = first after the mnemonic), if one.
    pub operand: Option<usize>,
    /// `E08xx`.
    pub code: &'static str,
    pub message: String,
    pub help: Option<String>,
}

impl fmt::Display for StreamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "error[{}]: instruction {}: {}",
            self.code, self.index, self.message
        )
    }
}

/// Format not accepted by the machine (exponent/fraction widths, sizes, exponents).
pub const E_BAD_FORMAT: &str = "E0807";
/// Width outside 1–64.
pub const E_WIDTH: &str = "E0808";
/// Field beyond pixel memory.
pub const E_BEYOND: &str = "E0809";
/// Field width differs from its format's.
pub const E_WIDTH_FMT: &str = "E0810";
/// Operand formats break the instruction's rule.
pub const E_FMT_MISMATCH: &str = "E0811";
/// Immediate does not fit its format.
pub const E_IMM: &str = "E0812";
/// Unbalanced enable save/restore.
pub const E_ENABLE: &str = "E0813";
/// A write into an open saved enable flag.
pub const E_CLOBBER: &str = "E0814";
/// Backing-store field outside the backing store.
pub const E_BACKING: &str = "E0815";
/// A `skip.none` whose range is not skippable.
pub const E_SKIP: &str = "E0818";

/// The validation state: the preset, the instruction being checked and the
/// errors found so far.
struct Checker<'a> {
    preset: &'a Preset,
    index: usize,
    errs: Vec<StreamError>,
}

impl Checker<'_> {
    fn err(&mut self, operand: Option<usize>, code: &'static str, msg: String, help: &str) {
        self.errs.push(StreamError {
            index: self.index,
            operand,
            code,
            message: msg,
            help: (!help.is_empty()).then(|| help.to_string()),
        });
    }

    fn format(&mut self, pos: usize, f: Format) -> bool {
        match f {
            Format::Fixed(x) if !x.is_valid() => {
                let w = x.width();
                if !(1..=64).contains(&w) {
                    self.err(
                        Some(pos),
                        E_BAD_FORMAT,
                        format!("format {x} takes {w} bits; fixed formats take 1 to 64"),
                        "signed sizes are 0-63 (the sign bit is extra), unsigned sizes 1-64",
                    );
                } else {
                    self.err(
                        Some(pos),
                        E_BAD_FORMAT,
                        format!(
                            "format {x} has exponent {}; exponents are {MIN_FIXED_EXP} to {MAX_FIXED_EXP}",
                            x.exp
                        ),
                        "",
                    );
                }
                false
            }
            Format::Float(x) if !x.is_valid() => {
                self.err(
                    Some(pos),
                    E_BAD_FORMAT,
                    format!(
                        "format {x} is not supported: exponent bits must be 2-8 and fraction bits 1-23"
                    ),
                    "IEEE single is float<8,23>; narrower floats trade accuracy for memory",
                );
                false
            }
            _ => true,
        }
    }

    fn field(&mut self, pos: usize, f: &Field) -> bool {
        if !(1..=64).contains(&f.width) {
            self.err(
                Some(pos),
                E_WIDTH,
                format!(
                    "field m[{}:{}] has width {}; widths are 1 to 64",
                    f.addr, f.width, f.width
                ),
                "split wider values into several fields",
            );
            return false;
        }
        if !self.format(pos, f.fmt) {
            return false;
        }
        if f.width != f.fmt.width() {
            self.err(
                Some(pos),
                E_WIDTH_FMT,
                format!(
                    "field m[{}:{}] is {} bits wide but its format {} takes {} bits",
                    f.addr,
                    f.width,
                    f.width,
                    f.fmt,
                    f.fmt.width()
                ),
                "make the width match the format (a signed fixed<s,e> takes s+1 bits)",
            );
            return false;
        }
        if f.end() > self.preset.mem_bits as u64 {
            self.err(
                Some(pos),
                E_BEYOND,
                format!(
                    "field m[{}:{}] ends at bit {}, beyond the {} bits of pixel memory of preset {}",
                    f.addr,
                    f.width,
                    f.end(),
                    self.preset.mem_bits,
                    self.preset.name
                ),
                "move the field below the end of memory or choose a preset with more memory",
            );
            return false;
        }
        true
    }

    fn backing(&mut self, pos: usize, b: &BackingField) -> bool {
        if !(1..=64).contains(&b.width) {
            self.err(
                Some(pos),
                E_WIDTH,
                format!(
                    "field b[{}:{}] has width {}; widths are 1 to 64",
                    b.addr, b.width, b.width
                ),
                "",
            );
            return false;
        }
        let end = b.addr as u64 + b.width as u64;
        if end > self.preset.backing_bits as u64 {
            let msg = if self.preset.backing_bits == 0 {
                format!("preset {} has no backing store", self.preset.name)
            } else {
                format!(
                    "field b[{}:{}] ends at bit {end}, beyond the {} bits of backing store",
                    b.addr, b.width, self.preset.backing_bits
                )
            };
            self.err(
                Some(pos),
                E_BACKING,
                msg,
                "backing-store loads and stores need a preset with a backing store (pxpl5)",
            );
            return false;
        }
        true
    }

    /// Checks an operand and returns its format (an immediate's context format).
    fn operand(&mut self, pos: usize, o: &Operand, ctx: Format) -> Option<Format> {
        match o {
            Operand::Field(f) => self.field(pos, f).then_some(f.fmt),
            Operand::Imm(i) => self.imm(pos, i, ctx),
        }
    }

    fn imm(&mut self, pos: usize, i: &Imm, ctx: Format) -> Option<Format> {
        let f = i.fmt.unwrap_or(ctx);
        if !self.format(pos, f) {
            return None;
        }
        match i.value {
            ImmValue::Bits(b) if f.width() < 64 && b >> f.width() != 0 => {
                self.err(
                    Some(pos),
                    E_IMM,
                    format!("immediate {b:#x} does not fit the {} bits of {f}", f.width()),
                    "raw-bit immediates must fit their format; write a number instead to have it rounded",
                );
                None
            }
            ImmValue::Real(x) if !x.is_finite() => {
                self.err(
                    Some(pos),
                    E_IMM,
                    "immediate is not a finite number".into(),
                    "write infinities and NaNs as raw bits (#0x7f800000)",
                );
                None
            }
            _ => Some(f),
        }
    }

    fn mismatch(&mut self, pos: usize, msg: String, help: &str) {
        self.err(Some(pos), E_FMT_MISMATCH, msg, help);
    }
}

/// The context format of immediates in an instruction: the first field source's
/// format, else the destination's.
fn ctx_of(d: &Field, srcs: &[&Operand]) -> Format {
    srcs.iter()
        .find_map(|o| o.field().map(|f| f.fmt))
        .unwrap_or(d.fmt)
}

fn kind(f: Format) -> &'static str {
    if f.is_float() { "float" } else { "fixed" }
}

fn exp(f: Format) -> i32 {
    f.fixed().map_or(0, |x| x.exp)
}

/// Validates a stream against a preset. Collects every error (each instruction is
/// checked independently; the enable save scopes are tracked across the stream).
pub fn validate(stream: &Stream, preset: &Preset) -> Result<(), Vec<StreamError>> {
    let mut v = Checker {
        preset,
        index: 0,
        errs: Vec::new(),
    };
    let mut scopes: Vec<Field> = Vec::new();
    // where each open scope was opened, and for each en.restore / en.else the
    // opening en.save of the scope it closes or inverts (for the skip rule)
    let mut opened_at: Vec<usize> = Vec::new();
    let mut opener = vec![usize::MAX; stream.instrs.len()];
    for (index, instr) in stream.instrs.iter().enumerate() {
        v.index = index;
        check_instr(&mut v, instr);
        match instr {
            Instr::EnSave { .. } => opened_at.push(index),
            Instr::EnRestore { .. } => {
                if let Some(p) = opened_at.pop() {
                    opener[index] = p;
                }
            }
            Instr::EnElse { .. } => {
                if let Some(&p) = opened_at.last() {
                    opener[index] = p;
                }
            }
            _ => {}
        }
        // writes into an open saved flag
        if let Some(d) = instr.dest()
            && let Some(s) = scopes.iter().find(|s| s.overlaps(d))
        {
            let s = *s;
            v.err(
                Some(0),
                E_CLOBBER,
                format!(
                    "this writes m[{}:{}], which overlaps the saved enable flag m[{}:{}] of an open en.save",
                    d.addr, d.width, s.addr, s.width
                ),
                "saved enable flags must survive until their en.restore: use another field",
            );
        }
        match instr {
            Instr::EnSave { f } => scopes.push(*f),
            Instr::EnRestore { f } => match scopes.last() {
                Some(top) if top.addr == f.addr && top.width == f.width => {
                    scopes.pop();
                }
                Some(top) => {
                    let top = *top;
                    v.err(
                        Some(0),
                        E_ENABLE,
                        format!(
                            "en.restore m[{}:{}] does not match the innermost en.save m[{}:{}]",
                            f.addr, f.width, top.addr, top.width
                        ),
                        "restore save scopes innermost first",
                    );
                    scopes.pop();
                }
                None => v.err(
                    Some(0),
                    E_ENABLE,
                    "en.restore without an open en.save".into(),
                    "every en.restore needs an earlier en.save of the same field",
                ),
            },
            Instr::EnElse { f } => match scopes.last() {
                Some(top) if top.addr == f.addr && top.width == f.width => {}
                Some(top) => {
                    let top = *top;
                    v.err(
                        Some(0),
                        E_ENABLE,
                        format!(
                            "en.else m[{}:{}] is not the innermost saved flag m[{}:{}]",
                            f.addr, f.width, top.addr, top.width
                        ),
                        "en.else inverts within the innermost en.save; name its field",
                    );
                }
                None => v.err(
                    Some(0),
                    E_ENABLE,
                    "en.else outside any en.save scope".into(),
                    "save the parent flag with en.save first",
                ),
            },
            _ => {}
        }
    }
    check_skips(&mut v, stream, &opener);
    if let Some(top) = scopes.last() {
        v.index = stream.instrs.len();
        v.err(
            None,
            E_ENABLE,
            format!(
                "the stream ends with {} open en.save scope(s); the innermost saved m[{}:{}]",
                scopes.len(),
                top.addr,
                top.width
            ),
            "close every en.save with an en.restore of the same field",
        );
    }
    if v.errs.is_empty() {
        Ok(())
    } else {
        Err(v.errs)
    }
}

/// A segment tree answering the minimum (or, negated, the maximum) of a range.
struct MinTree {
    n: usize,
    t: Vec<usize>,
}

impl MinTree {
    fn new(xs: &[usize]) -> MinTree {
        let n = xs.len().max(1);
        let mut t = vec![usize::MAX; 2 * n];
        t[n..n + xs.len()].copy_from_slice(xs);
        for i in (1..n).rev() {
            t[i] = t[2 * i].min(t[2 * i + 1]);
        }
        MinTree { n, t }
    }
    /// The minimum over `lo..hi` (`usize::MAX` when empty).
    fn min(&self, lo: usize, hi: usize) -> usize {
        let (mut l, mut r) = (lo + self.n, hi.min(self.n) + self.n);
        let mut m = usize::MAX;
        while l < r {
            if l & 1 == 1 {
                m = m.min(self.t[l]);
                l += 1;
            }
            if r & 1 == 1 {
                r -= 1;
                m = m.min(self.t[r]);
            }
            l /= 2;
            r /= 2;
        }
        m
    }
}

/// The `skip.none` rule (see [`Instr::SkipNone`] and `docs/igstream.md`): for each
/// `skip.none #N` at `i`, the range `i+1 .. i+1+N`
/// 1. ends within the stream;
/// 2. closes or inverts no scope opened before it (every `en.restore`/`en.else` in
///    it belongs to an `en.save` in it) and leaves no scope open: the scope depth
///    at its end is the depth at its start;
/// 3. holds no `en.all`, `any` or `out`;
/// 4. holds the whole range of every `skip.none` in it;
/// 5. no instruction after the range reads a flag saved by an `en.save` in the
///    range before some instruction writes it.
///
/// Each check is a range query, so a stream with one skip per loop iteration is
/// validated in `O(n log n)`, not in the product of skips and range lengths.
fn check_skips(v: &mut Checker, stream: &Stream, opener: &[usize]) {
    let instrs = &stream.instrs;
    let len = instrs.len();
    if !instrs.iter().any(|i| matches!(i, Instr::SkipNone { .. })) {
        return;
    }
    // scope depth before each instruction (and at the end)
    let mut depth = Vec::with_capacity(len + 1);
    let mut d: usize = 0;
    // forbidden instructions: prefix counts
    let mut forbidden = Vec::with_capacity(len + 1);
    let mut nf = 0usize;
    // negated ends of nested skips (a minimum of negated ends is the maximum end)
    let mut neg_end = vec![usize::MAX; len];
    for (j, i) in instrs.iter().enumerate() {
        depth.push(d);
        forbidden.push(nf);
        match i {
            Instr::EnSave { .. } => d += 1,
            Instr::EnRestore { .. } => d = d.saturating_sub(1),
            Instr::EnAll | Instr::Any | Instr::Out { .. } => nf += 1,
            Instr::SkipNone { n } => {
                neg_end[j] = usize::MAX - (j + 1).saturating_add(*n as usize);
            }
            _ => {}
        }
    }
    depth.push(d);
    forbidden.push(nf);
    let openers = MinTree::new(opener);
    let ends = MinTree::new(&neg_end);
    // flags saved anywhere: their saves, and every read or write touching them
    let saved_bits: std::collections::BTreeSet<u32> = instrs
        .iter()
        .filter_map(|i| match i {
            Instr::EnSave { f } if f.width == 1 => Some(f.addr),
            _ => None,
        })
        .collect();
    let mut saves: std::collections::BTreeMap<u32, Vec<usize>> = Default::default();
    // (position, whether the first touch there reads)
    let mut touches: std::collections::BTreeMap<u32, Vec<(usize, bool)>> = Default::default();
    for (j, i) in instrs.iter().enumerate() {
        if let Instr::EnSave { f } = i
            && f.width == 1
        {
            saves.entry(f.addr).or_default().push(j);
        }
        let mut hit = |f: &Field, read: bool| {
            let end = f.addr.saturating_add(f.width);
            for &b in saved_bits.range(f.addr..end) {
                let t = touches.entry(b).or_default();
                match t.last_mut() {
                    Some((p, r)) if *p == j => *r |= read,
                    _ => t.push((j, read)),
                }
            }
        };
        // reads first: an instruction reads its sources before it writes
        for f in i.reads() {
            hit(&f, true);
        }
        if let Some(f) = i.dest() {
            hit(f, false);
        }
    }
    for (i, instr) in instrs.iter().enumerate() {
        let Instr::SkipNone { n } = instr else {
            continue;
        };
        v.index = i;
        let end = (i + 1).saturating_add(*n as usize);
        if end > len {
            v.err(
                Some(0),
                E_SKIP,
                format!(
                    "skip.none #{n} skips past the end of the stream: only {} instruction(s) follow it",
                    len - i - 1
                ),
                "skip.none jumps forward within the stream; count the instructions to skip",
            );
            continue;
        }
        let lo = i + 1;
        let o = openers.min(lo, end);
        if o <= i {
            let at = (lo..end).find(|&j| opener[j] <= i).unwrap_or(lo);
            v.err(
                Some(0),
                E_SKIP,
                format!(
                    "the skipped range holds instruction {at} ({}), which changes the enable of a scope opened before the skip; with no PE enabled it could enable some",
                    instrs[at].mnemonic()
                ),
                "end the skipped range before the en.restore or en.else of an enclosing scope",
            );
        } else if depth[end] != depth[lo] {
            v.err(
                Some(0),
                E_SKIP,
                format!(
                    "the skipped range leaves {} en.save scope(s) open",
                    depth[end].saturating_sub(depth[lo])
                ),
                "a skipped range must close every scope it opens",
            );
        }
        if forbidden[end] != forbidden[lo] {
            let at = (lo..end)
                .find(|&j| matches!(instrs[j], Instr::EnAll | Instr::Any | Instr::Out { .. }))
                .unwrap_or(lo);
            v.err(
                Some(0),
                E_SKIP,
                format!(
                    "the skipped range holds instruction {at} (`{}`), which acts whatever the enable flags",
                    instrs[at].mnemonic()
                ),
                "en.all, any and out must run whether or not a pixel is enabled: keep them out of skipped ranges",
            );
        }
        let far = usize::MAX - ends.min(lo, end);
        if ends.min(lo, end) != usize::MAX && far > end {
            v.err(
                Some(0),
                E_SKIP,
                format!(
                    "a skip.none inside the skipped range jumps to instruction {far}, past this range's end at {end}"
                ),
                "nest skipped ranges: an inner one must end where the outer one ends or before",
            );
        }
        // flags saved inside the range: first touch after it must not read them
        for (b, ps) in &saves {
            let k = ps.partition_point(|&p| p < lo);
            if ps.get(k).is_none_or(|&p| p >= end) {
                continue;
            }
            let Some(t) = touches.get(b) else { continue };
            let k = t.partition_point(|&(p, _)| p < end);
            if let Some(&(p, true)) = t.get(k) {
                v.err(
                    Some(0),
                    E_SKIP,
                    format!(
                        "instruction {p} ({}) reads m[{b}:1], a flag saved inside the skipped range, before writing it; skipping leaves that flag as it was, running the range would have cleared it",
                        instrs[p].mnemonic()
                    ),
                    "a flag saved inside a skipped range is dead after it: write it before reading it again",
                );
                break;
            }
        }
    }
}

fn check_flag(v: &mut Checker, pos: usize, f: &Field) {
    if v.field(pos, f) && f.width != 1 {
        v.mismatch(
            pos,
            format!(
                "enable flags are 1-bit fields, but m[{}:{}] has {} bits",
                f.addr, f.width, f.width
            ),
            "use a u.fixed<1,0> field",
        );
    }
}

fn check_instr(v: &mut Checker, instr: &Instr) {
    match instr {
        Instr::Mov { d, a } => check_mov(v, d, a),
        Instr::Cvt { d, a, mode } => check_cvt(v, d, a, *mode),
        Instr::Un { op, d, a } => check_un(v, *op, d, a),
        Instr::Bin { op, d, a, b } => check_bin(v, *op, d, a, b),
        Instr::Shift { op, d, a, amount } => check_shift(v, *op, d, a, amount),
        Instr::Cmp { op, d, a, b } => check_cmp(v, *op, d, a, b),
        Instr::Sel { d, c, a, b } => check_sel(v, d, c, a, b),
        Instr::Lin { d, coef } => check_eval(v, d, coef),
        Instr::Quad { d, coef } => check_eval(v, d, coef),
        Instr::EnAnd { f } | Instr::EnSave { f } | Instr::EnRestore { f } | Instr::EnElse { f } => {
            check_flag(v, 0, f)
        }
        Instr::EnAll | Instr::Any | Instr::SkipNone { .. } => {}
        Instr::Out { fields, .. } | Instr::Print { fields, .. } => {
            for (i, f) in fields.iter().enumerate() {
                v.field(i + 1, f);
            }
        }
        Instr::Load { d, src } => check_load(v, d, src),
        Instr::Store { dst, a } => check_store(v, dst, a),
    }
}

/// `mov`: the source has the destination's format (it copies bits).
fn check_mov(v: &mut Checker, d: &Field, a: &Operand) {
    if !v.field(0, d) {
        return;
    }
    if let Some(fa) = v.operand(1, a, d.fmt)
        && fa != d.fmt
    {
        v.mismatch(
            1,
            format!(
                "mov copies bits: the source is {fa} but the destination is {}",
                d.fmt
            ),
            "use cvt to change format",
        );
    }
}

/// `cvt`: `cvt.wrap` is fixed to fixed only.
fn check_cvt(v: &mut Checker, d: &Field, a: &Operand, mode: CvtMode) {
    if !v.field(0, d) {
        return;
    }
    if let Some(fa) = v.operand(1, a, d.fmt)
        && mode == CvtMode::Wrap
        && (fa.is_float() || d.fmt.is_float())
    {
        v.mismatch(
            1,
            format!("cvt.wrap converts fixed to fixed, not {fa} to {}", d.fmt),
            "use cvt (round and saturate) for conversions with floats",
        );
    }
}

/// Unary operations: one kind on both sides, and each operation's own rule.
fn check_un(v: &mut Checker, op: UnOp, d: &Field, a: &Operand) {
    if !v.field(0, d) {
        return;
    }
    let Some(fa) = v.operand(1, a, d.fmt) else {
        return;
    };
    let name = op.mnemonic();
    if fa.is_float() != d.fmt.is_float() {
        v.mismatch(
            1,
            format!(
                "{name} mixes {} and {}: {fa} into {}",
                kind(fa),
                kind(d.fmt),
                d.fmt
            ),
            "convert with cvt first",
        );
        return;
    }
    match (op, fa) {
        (UnOp::Not, Format::Float(_)) | (UnOp::Floor, Format::Fixed(_)) => v.mismatch(
            1,
            format!("{name} is not defined on {} values ({fa})", kind(fa)),
            if op == UnOp::Not {
                "not works on fixed bits"
            } else {
                "floor works on floats; for fixed use cvt to an integer format"
            },
        ),
        (UnOp::Not, _) if fa != d.fmt => v.mismatch(
            1,
            format!(
                "not needs the same format on both sides: {fa} into {}",
                d.fmt
            ),
            "",
        ),
        (UnOp::Sqrt, Format::Fixed(x)) => {
            let k = 2 * exp(d.fmt) as i64 - x.exp as i64;
            if !(0..=64).contains(&k) {
                v.mismatch(
                    1,
                    format!(
                        "sqrt from {fa} into {} needs 2*e_d - e_a in 0..=64, but it is {k}",
                        d.fmt
                    ),
                    "choose a destination exponent of about half the source's",
                );
            }
        }
        (_, Format::Float(_)) if fa != d.fmt => v.mismatch(
            1,
            format!(
                "float {name} needs the same format on both sides: {fa} into {}",
                d.fmt
            ),
            "convert with cvt first",
        ),
        _ => {}
    }
}

/// Binary operations: floats in one format; fixed sources at the exponents the
/// operation needs.
fn check_bin(v: &mut Checker, op: BinOp, d: &Field, a: &Operand, b: &Operand) {
    if !v.field(0, d) {
        return;
    }
    let ctx = ctx_of(d, &[a, b]);
    let (Some(fa), Some(fb)) = (v.operand(1, a, ctx), v.operand(2, b, ctx)) else {
        return;
    };
    let name = op.mnemonic();
    let any_float = fa.is_float() || fb.is_float() || d.fmt.is_float();
    if any_float {
        if matches!(op, BinOp::Rem | BinOp::And | BinOp::Or | BinOp::Xor) {
            v.mismatch(1, format!("{name} is defined on fixed values only"), "");
        } else if fa != d.fmt || fb != d.fmt {
            v.mismatch(
                if fa != d.fmt { 1 } else { 2 },
                format!(
                    "float {name} needs one format for all operands: {} = {fa} {name} {fb}",
                    d.fmt
                ),
                "convert with cvt first",
            );
        }
        return;
    }
    let (ea, eb, ed) = (exp(fa), exp(fb), exp(d.fmt));
    match op {
        BinOp::Add | BinOp::Sub | BinOp::Min | BinOp::Max | BinOp::Rem if ea != eb => v.mismatch(
            2,
            format!("{name} needs sources with one exponent, but they are {fa} and {fb}"),
            "align the binary points with cvt first",
        ),
        BinOp::Div => {
            let k = ed as i64 + eb as i64 - ea as i64;
            if !(-64..=64).contains(&k) {
                v.mismatch(
                    0,
                    format!(
                        "div {} = {fa} / {fb} needs e_d + e_b - e_a in -64..=64, but it is {k}",
                        d.fmt
                    ),
                    "choose formats whose exponents are closer",
                );
            }
        }
        BinOp::And | BinOp::Or | BinOp::Xor if fa != d.fmt || fb != d.fmt => v.mismatch(
            if fa != d.fmt { 1 } else { 2 },
            format!(
                "{name} works on bits: all operands need one format, but {} = {fa} {name} {fb}",
                d.fmt
            ),
            "",
        ),
        _ => {}
    }
}

/// Shifts: fixed bits within one format, by an unsigned integer amount.
fn check_shift(v: &mut Checker, op: ShiftOp, d: &Field, a: &Operand, amount: &ShiftAmount) {
    if !v.field(0, d) {
        return;
    }
    let Some(fa) = v.operand(1, a, d.fmt) else {
        return;
    };
    if fa.is_float() || fa != d.fmt {
        v.mismatch(
            1,
            format!(
                "{} shifts fixed bits within one format, but it is {fa} into {}",
                op.mnemonic(),
                d.fmt
            ),
            "",
        );
    }
    if let ShiftAmount::Field(k) = amount
        && v.field(2, k)
        && !matches!(
            k.fmt,
            Format::Fixed(FixedFmt {
                signed: false,
                exp: 0,
                ..
            })
        )
    {
        v.mismatch(
            2,
            format!("a shift amount is an unsigned integer field, not {}", k.fmt),
            "use u.fixed<k,0>",
        );
    }
}

/// Comparisons: a 1-bit result from sources of one kind at one exponent.
fn check_cmp(v: &mut Checker, op: CmpOp, d: &Field, a: &Operand, b: &Operand) {
    if !v.field(0, d) {
        return;
    }
    if d.fmt != Format::Fixed(FixedFmt::BOOL) {
        v.mismatch(
            0,
            format!("{} writes u.fixed<1,0>, not {}", op.mnemonic(), d.fmt),
            "",
        );
    }
    let ctx = ctx_of(d, &[a, b]);
    let (Some(fa), Some(fb)) = (v.operand(1, a, ctx), v.operand(2, b, ctx)) else {
        return;
    };
    let bad = match (fa, fb) {
        (Format::Float(_), _) | (_, Format::Float(_)) => fa != fb,
        (Format::Fixed(x), Format::Fixed(y)) => x.exp != y.exp,
    };
    if bad {
        v.mismatch(
            2,
            format!(
                "{} compares one kind at one exponent, but the sources are {fa} and {fb}",
                op.mnemonic()
            ),
            "convert one side with cvt first",
        );
    }
}

/// `sel`: a 1-bit condition; fixed sources at one exponent, or one float format
/// for all.
fn check_sel(v: &mut Checker, d: &Field, c: &Operand, a: &Operand, b: &Operand) {
    if !v.field(0, d) {
        return;
    }
    match c {
        Operand::Field(f) => check_flag(v, 1, f),
        Operand::Imm(i) => {
            v.imm(1, i, Format::Fixed(FixedFmt::BOOL));
        }
    }
    let ctx = ctx_of(d, &[a, b]);
    let (Some(fa), Some(fb)) = (v.operand(2, a, ctx), v.operand(3, b, ctx)) else {
        return;
    };
    let bad = if fa.is_float() || fb.is_float() || d.fmt.is_float() {
        fa != d.fmt || fb != d.fmt
    } else {
        exp(fa) != exp(fb)
    };
    if bad {
        v.mismatch(
            3,
            format!("sel needs fixed sources at one exponent or one float format for all: {} = c ? {fa} : {fb}", d.fmt),
            "",
        );
    }
}

/// `load`: a backing field into a pixel field of its width.
fn check_load(v: &mut Checker, d: &Field, src: &BackingField) {
    if v.field(0, d) && v.backing(1, src) && d.width != src.width {
        v.mismatch(
            1,
            format!(
                "load copies {} bits into a {}-bit field",
                src.width, d.width
            ),
            "",
        );
    }
}

/// `store`: a pixel field into a backing field of its width.
fn check_store(v: &mut Checker, dst: &BackingField, a: &Field) {
    if v.backing(0, dst) && v.field(1, a) && a.width != dst.width {
        v.mismatch(
            1,
            format!(
                "store copies {} bits into {} backing bits",
                a.width, dst.width
            ),
            "",
        );
    }
}

fn check_eval(v: &mut Checker, d: &Field, coef: &[Imm]) {
    if !v.field(0, d) {
        return;
    }
    if d.fmt.is_float() {
        v.mismatch(
            0,
            format!(
                "the expression evaluators write fixed fields, not {}",
                d.fmt
            ),
            "evaluate into fixed and convert with cvt",
        );
        return;
    }
    for (i, c) in coef.iter().enumerate() {
        if let ImmValue::Real(x) = c.value
            && !x.is_finite()
        {
            v.err(
                Some(i + 1),
                E_IMM,
                "coefficient is not a finite number".into(),
                "",
            );
        }
        if let Some(f) = c.fmt {
            v.format(i + 1, f);
        }
    }
}
