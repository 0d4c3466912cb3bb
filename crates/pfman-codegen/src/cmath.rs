//! The C math functions (`atan2`, `fabs`, `fmod`, `fmin`, `fmax`, `hypot`,
//! `exp2`, `log2`, `log10`, `round`, `trunc`, `copysign`, `sinh`, `cosh`,
//! `tanh`, `cbrt`; docs/builtins.md): their steps are `pfman_hir::cmath`'s,
//! which the semantic model also folds constants with; here they run over the
//! emitter's element operations, so a constant operand folds on the host in
//! binary32 and a varying one emits the same step as an instruction. A
//! constant, a uniform and a varying call give the same bits.

use pfman_hir::cmath::{self, Bits, Cmp, Op1, Op2, Ops};
use pfman_sim::{BinOp, CmpOp, Field, FixedFmt, FloatFmt, Format, Imm, Instr, Operand};
use pfman_sim::{ShiftAmount, ShiftOp, UnOp};

use crate::emit::Emitter;
use crate::value::{Base, Elem};

const F: Base = Base::Float;

/// Whether `name` with `arity` float arguments is one of these functions.
pub(crate) fn handles(name: &str, arity: usize) -> bool {
    cmath::handles(name, arity)
}

/// The emitter as [`Ops`]: every temporary it makes is recorded in the
/// innermost scope and freed when the scope closes (the arguments never).
struct EmitOps<'a, 'u> {
    em: &'a mut Emitter<'u>,
    scopes: Vec<Vec<Elem>>,
    args: Vec<Elem>,
}

impl EmitOps<'_, '_> {
    fn made(&mut self, e: Elem) -> Elem {
        if let Some(s) = self.scopes.last_mut() {
            s.push(e);
        }
        e
    }
    fn u32_view(&mut self, f: Field) -> Field {
        Field::fixed(f.addr, FixedFmt::u(32, 0))
    }
    /// `op` of the bits of field `a` and the constant `bits` into a new field.
    fn mask(&mut self, op: BinOp, a: Field, bits: u64) -> Field {
        let u32f = FixedFmt::u(32, 0);
        let d = self.em.temp(Base::Fixed(u32f));
        self.em.emit(Instr::Bin {
            op,
            d,
            a: Operand::Field(a),
            b: Operand::Imm(Imm::bits(bits).with_fmt(Format::Fixed(u32f))),
        });
        d
    }
    fn float_view(d: Field) -> Elem {
        Elem::F(Field::float(d.addr, FloatFmt::SINGLE))
    }
}

impl Ops for EmitOps<'_, '_> {
    type V = Elem;
    type M = Elem;
    fn k(&mut self, c: f32) -> Elem {
        Elem::K(f64::from(c))
    }
    fn bin(&mut self, op: Op2, a: Elem, b: Elem) -> Elem {
        let op = match op {
            Op2::Add => BinOp::Add,
            Op2::Sub => BinOp::Sub,
            Op2::Mul => BinOp::Mul,
            Op2::Div => BinOp::Div,
            Op2::Min => BinOp::Min,
            Op2::Max => BinOp::Max,
        };
        let r = self.em.arith(op, a, F, b, F, F);
        self.made(r)
    }
    fn un(&mut self, op: Op1, a: Elem) -> Elem {
        let op = match op {
            Op1::Neg => UnOp::Neg,
            Op1::Abs => UnOp::Abs,
            Op1::Floor => UnOp::Floor,
            Op1::Sqrt => UnOp::Sqrt,
        };
        let r = self.em.un(op, a, F);
        self.made(r)
    }
    fn cmp(&mut self, op: Cmp, a: Elem, b: Elem) -> Elem {
        let op = match op {
            Cmp::Lt => CmpOp::Lt,
            Cmp::Le => CmpOp::Le,
            Cmp::Eq => CmpOp::Eq,
            Cmp::Gt => CmpOp::Gt,
        };
        let r = self.em.cmp_elem(op, a, F, b, F);
        self.made(r)
    }
    fn sel(&mut self, c: Elem, a: Elem, b: Elem) -> Elem {
        let r = self.em.sel(c, a, F, b, F, F);
        self.made(r)
    }
    fn bits(&mut self, op: Bits, x: Elem) -> Elem {
        let f = match x {
            Elem::K(v) => return Elem::K(f64::from(cmath::host_bits(op, v as f32))),
            Elem::F(f) => f,
        };
        let u32f = FixedFmt::u(32, 0);
        let view = self.u32_view(f);
        let r = match op {
            Bits::Exponent => {
                let d = self.em.temp(Base::Fixed(u32f));
                self.em.emit(Instr::Shift {
                    op: ShiftOp::Shr,
                    d,
                    a: Operand::Field(view),
                    amount: ShiftAmount::Imm(23),
                });
                let e = self.mask(BinOp::And, d, 0xff);
                self.em.release_elem(Elem::F(d));
                let ef = self.em.conv(Elem::F(e), Base::Fixed(u32f), F);
                self.em.release_elem(Elem::F(e));
                let r = self.em.arith(BinOp::Sub, ef, F, Elem::K(127.0), F, F);
                self.em.release_elem(ef);
                r
            }
            Bits::Mantissa => {
                let d = self.mask(BinOp::And, view, 0x007f_ffff);
                let m = self.mask(BinOp::Or, d, 0x3f80_0000);
                self.em.release_elem(Elem::F(d));
                Self::float_view(m)
            }
            Bits::Pow2 => {
                let b = self.em.arith(BinOp::Add, x, F, Elem::K(127.0), F, F);
                let e = self.em.conv(b, F, Base::Fixed(u32f));
                self.em.release_elem(b);
                let Elem::F(ef) = e else {
                    return self.made(e);
                };
                let d = self.em.temp(Base::Fixed(u32f));
                self.em.emit(Instr::Shift {
                    op: ShiftOp::Shl,
                    d,
                    a: Operand::Field(ef),
                    amount: ShiftAmount::Imm(23),
                });
                self.em.release_elem(e);
                Self::float_view(d)
            }
            Bits::Pow2Floor => Self::float_view(self.mask(BinOp::And, view, 0x7f80_0000)),
            Bits::Hi12 => Self::float_view(self.mask(BinOp::And, view, 0xffff_f000)),
        };
        self.made(r)
    }
    fn open(&mut self) {
        self.scopes.push(Vec::new());
    }
    fn close(&mut self, keep: &[Elem]) {
        let Some(s) = self.scopes.pop() else { return };
        for e in s {
            if keep.contains(&e) {
                self.made(e);
            } else if !self.args.contains(&e) {
                self.em.release_elem(e);
            }
        }
    }
}

impl Emitter<'_> {
    /// A call of one of the C math functions on float elements (not consumed):
    /// its result, a fresh temporary or a constant.
    pub(crate) fn cmath(&mut self, name: &str, args: &[Elem]) -> Vec<Elem> {
        let mut ops = EmitOps {
            em: self,
            scopes: vec![Vec::new()],
            args: args.to_vec(),
        };
        let keep: Vec<Elem> = cmath::call(&mut ops, name, args).into_iter().collect();
        ops.close(&keep);
        keep
    }
}
