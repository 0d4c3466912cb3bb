//! Expressions: literals, locals, globals, operators on whole values (elementwise,
//! contraction, wedge, cross, division by a matrix), logical operators, the
//! ternary, casts, array literals; calls go to `call.rs`, places to `place.rs`.

use pfman_hir::hir::{BinOp as HBin, Expr, ExprId, IncDec, LocalId, UnaryOp};
use pfman_hir::ty::Qual;
use pfman_sim::{BinOp, CmpOp, Instr, Operand, ShiftOp};

use super::einstein::uses_einstein;
use super::{EmitResult, Emitter, hir_base};
use crate::E_BINDING;
use crate::value::{Base, Elem, Value, operand, quantize};

impl<'u> Emitter<'u> {
    pub(crate) fn expr(&mut self, e: ExprId) -> EmitResult<Value> {
        let f = self.func();
        let ex = f.body.expr(e).clone();
        let ty = hir_base(&f.inf, e);
        match ex {
            Expr::Missing | Expr::BadCall { .. } | Expr::String(_) => {
                Err(self.unsupported("this expression", Some(e)))
            }
            Expr::Number(t) => {
                let v = pfman_hir::literal::parse_number(&t).map_or(0.0, |l| l.approx);
                let b = ty.map_or(Base::Float, |t| t.0);
                Ok(Value::konst(b, v))
            }
            Expr::Paren(x) => self.expr(x),
            Expr::Local(l) => self.read_local(l, e),
            Expr::Global(name) => self.global(&name, ty, e),
            Expr::Einstein(n) => {
                let v = self.ein.get(&n).copied().unwrap_or(0);
                Ok(Value::konst(Base::INT, v as f64))
            }
            Expr::Unary { op, expr } => self.unary(op, expr, ty),
            Expr::Binary { op, lhs, rhs } => {
                if matches!(op, HBin::And | HBin::Or) {
                    return self.logical(op, lhs, rhs);
                }
                let a = self.expr(lhs)?;
                let b = self.expr(rhs)?;
                let rt = ty.map(|t| (t.0, t.1));
                let r = self.binary(op, &a, &b, rt, e);
                self.release(&a);
                self.release(&b);
                r
            }
            Expr::Assign { op, lhs, rhs } => self.assign(op, lhs, rhs, e),
            Expr::IncDec { op, prefix, expr } => self.inc_dec(op, prefix, expr, e),
            Expr::Comma { lhs, rhs } => {
                let a = self.expr(lhs)?;
                self.release(&a);
                self.expr(rhs)
            }
            Expr::Ternary { cond, then, els } => self.ternary(cond, then, els, ty),
            Expr::Cast { expr, .. } => {
                let v = self.expr(expr)?;
                let rb = ty.map_or(v.base, |t| t.0);
                Ok(self.convert(v, rb))
            }
            Expr::Call { callee, args, .. } => self.call_memoized(e, &callee, &args),
            Expr::Index { base, index } => self.index(base, index, e),
            Expr::InlineArray(items) => self.inline_array(&items, ty),
        }
    }

    /// A global constant's value.
    fn global(
        &mut self,
        name: &str,
        ty: Option<(Base, Vec<u32>, Qual)>,
        e: ExprId,
    ) -> EmitResult<Value> {
        let f = self.func();
        let env = &self.unit().files[f.file].2;
        let Some(cv) = env.const_value(name) else {
            return Err(self.unsupported(&format!("`{name}`"), Some(e)));
        };
        let (b, dims, _) = ty.unwrap_or((Base::Float, vec![], Qual::Uniform));
        let elems = cv.flatten();
        Ok(Value {
            base: b,
            dims,
            elems: elems.into_iter().map(|x| Elem::K(quantize(x, b))).collect(),
        })
    }

    /// `+x`, `-x` (elementwise), `!x`.
    fn unary(
        &mut self,
        op: UnaryOp,
        expr: ExprId,
        ty: Option<(Base, Vec<u32>, Qual)>,
    ) -> EmitResult<Value> {
        let v = self.expr(expr)?;
        let (rb, _, _) = ty.unwrap_or((v.base, vec![], Qual::Uniform));
        match op {
            UnaryOp::Plus => Ok(v),
            UnaryOp::Neg => {
                let r = self.map1(&v, rb, |em, x, b| em.neg(x, b, rb));
                self.release(&v);
                Ok(r)
            }
            UnaryOp::Not => {
                let x = v.elems.first().copied().unwrap_or(Elem::K(0.0));
                let r = self.cmp_elem(CmpOp::Eq, x, v.base, Elem::K(0.0), v.base);
                self.release(&v);
                Ok(Value::scalar(Base::BOOL, r))
            }
        }
    }

    /// `++x`, `x++`, `--x`, `x--`: stores the new value; yields the new or the
    /// old one.
    fn inc_dec(&mut self, op: IncDec, prefix: bool, expr: ExprId, e: ExprId) -> EmitResult<Value> {
        let old = self.expr(expr)?;
        let one = Value::konst(old.base, 1.0);
        let bop = if op == IncDec::Inc {
            HBin::Add
        } else {
            HBin::Sub
        };
        let new = self.binary(bop, &old, &one, Some((old.base, old.dims.clone())), e)?;
        let keep = if prefix {
            None
        } else {
            Some(self.copy_value(&old))
        };
        self.store_to(expr, new.clone())?;
        Ok(keep.unwrap_or(new))
    }

    /// `c ? a : b`: on the host for a uniform condition, else both sides and a
    /// select per element.
    fn ternary(
        &mut self,
        cond: ExprId,
        then: ExprId,
        els: ExprId,
        ty: Option<(Base, Vec<u32>, Qual)>,
    ) -> EmitResult<Value> {
        let c = self.expr(cond)?;
        if let Some(k) = c.as_const() {
            let v = if k != 0.0 {
                self.expr(then)?
            } else {
                self.expr(els)?
            };
            let rb = ty.map_or(v.base, |t| t.0);
            return Ok(self.convert(v, rb));
        }
        let t = self.truth(&c);
        let a = self.expr(then)?;
        let b = self.expr(els)?;
        let rb = ty.map_or(a.base, |t| t.0);
        let n = a.elems.len().max(b.elems.len());
        let a = self.broadcast(a, n);
        let b = self.broadcast(b, n);
        let mut elems = Vec::new();
        for i in 0..n {
            let x = a.elems.get(i).copied().unwrap_or(Elem::K(0.0));
            let y = b.elems.get(i).copied().unwrap_or(Elem::K(0.0));
            elems.push(self.sel(Elem::F(t), x, a.base, y, b.base, rb));
        }
        self.release(&a);
        self.release(&b);
        if t != c.fields().next().unwrap_or(t) || !self.mem.is_temp(t.addr) {
            self.mem.free_temp(t.addr);
        }
        self.release(&c);
        Ok(Value {
            base: rb,
            dims: if a.dims.is_empty() { b.dims } else { a.dims },
            elems,
        })
    }

    /// A call, its result kept in the memo while an Einstein statement repeats
    /// it with the same arguments (arguments that use no Einstein index).
    fn call_memoized(&mut self, e: ExprId, callee: &str, args: &[ExprId]) -> EmitResult<Value> {
        let f = self.func();
        let memo_ok = !self.ein.is_empty() && !args.iter().any(|a| uses_einstein(&f.body, *a));
        let key = (self.cur_id(), e);
        if let Some(v) = self.memo.get(&key) {
            return Ok(v.clone());
        }
        let v = self.call(e, callee, args)?;
        if memo_ok {
            for fl in v.fields() {
                self.mem.adopt(fl.addr, &format!("result of `{callee}`"));
            }
            self.memo.insert(key, v.clone());
        }
        Ok(v)
    }

    /// An array literal `{a, b, …}` in the element base of its type.
    fn inline_array(
        &mut self,
        items: &[ExprId],
        ty: Option<(Base, Vec<u32>, Qual)>,
    ) -> EmitResult<Value> {
        let mut elems = Vec::new();
        let mut dims_in: Vec<u32> = Vec::new();
        let rb = ty.as_ref().map_or(Base::Float, |t| t.0);
        for it in items {
            let v = self.expr(*it)?;
            dims_in = v.dims.clone();
            let v = self.convert(v, rb);
            elems.extend(v.elems);
        }
        let mut dims = vec![items.len() as u32];
        dims.extend(dims_in);
        Ok(Value {
            base: rb,
            dims,
            elems,
        })
    }

    pub(super) fn cur_id(&self) -> usize {
        self.cur
    }

    pub(super) fn copy_value(&mut self, v: &Value) -> Value {
        let elems = v
            .elems
            .iter()
            .map(|&e| match e {
                Elem::K(k) => Elem::K(k),
                Elem::F(f) => {
                    let d = self.temp(v.base);
                    self.emit(Instr::Mov {
                        d,
                        a: Operand::Field(f),
                    });
                    Elem::F(d)
                }
            })
            .collect();
        Value {
            base: v.base,
            dims: v.dims.clone(),
            elems,
        }
    }

    pub(super) fn read_local(&mut self, l: LocalId, e: ExprId) -> EmitResult<Value> {
        match self.frame().locals.get(l.index()).cloned().flatten() {
            Some(v) => Ok(v),
            None => {
                let name = self
                    .func()
                    .body
                    .local(l)
                    .map(|x| x.name.clone())
                    .unwrap_or_default();
                Err(self.err(
                    E_BINDING,
                    format!("`{name}` is read before it has a value here"),
                    Some(e),
                ))
            }
        }
    }

    pub(super) fn logical(&mut self, op: HBin, lhs: ExprId, rhs: ExprId) -> EmitResult<Value> {
        let a = self.expr(lhs)?;
        if let Some(k) = a.as_const() {
            // uniform: short-circuit on the host
            if (op == HBin::And && k == 0.0) || (op == HBin::Or && k != 0.0) {
                return Ok(Value::konst(Base::BOOL, if k != 0.0 { 1.0 } else { 0.0 }));
            }
            let b = self.expr(rhs)?;
            let x = b.elems.first().copied().unwrap_or(Elem::K(0.0));
            let r = self.cmp_elem(CmpOp::Ne, x, b.base, Elem::K(0.0), b.base);
            self.release(&b);
            return Ok(Value::scalar(Base::BOOL, r));
        }
        let b = self.expr(rhs)?;
        let ta = self.truth(&a);
        let tb = if let Some(k) = b.as_const() {
            Elem::K(if k != 0.0 { 1.0 } else { 0.0 })
        } else {
            Elem::F(self.truth(&b))
        };
        let d = self.temp(Base::BOOL);
        let bop = if op == HBin::And {
            BinOp::And
        } else {
            BinOp::Or
        };
        self.emit(Instr::Bin {
            op: bop,
            d,
            a: Operand::Field(ta),
            b: operand(tb, Base::BOOL),
        });
        if a.fields().next() != Some(ta) {
            self.mem.free_temp(ta.addr);
        }
        if let Elem::F(t) = tb
            && b.fields().next() != Some(t)
        {
            self.mem.free_temp(t.addr);
        }
        self.release(&a);
        self.release(&b);
        Ok(Value::scalar(Base::BOOL, Elem::F(d)))
    }

    /// Elementwise map of a value to base `rb`.
    pub(crate) fn map1(
        &mut self,
        v: &Value,
        rb: Base,
        mut f: impl FnMut(&mut Self, Elem, Base) -> Elem,
    ) -> Value {
        let elems = v.elems.iter().map(|&x| f(self, x, v.base)).collect();
        Value {
            base: rb,
            dims: v.dims.clone(),
            elems,
        }
    }

    /// `a op b` on whole values, into `rt` (base and dimensions) when the types
    /// say: comparisons (of whole arrays too), contraction, wedge and cross
    /// products, division by a matrix, else elementwise with scalar broadcast.
    pub(super) fn binary(
        &mut self,
        op: HBin,
        a: &Value,
        b: &Value,
        rt: Option<(Base, Vec<u32>)>,
        e: ExprId,
    ) -> EmitResult<Value> {
        let (rb, rdims) = rt.unwrap_or((a.base, a.dims.clone()));
        if matches!(op, HBin::Eq | HBin::Ne) && (a.elems.len() > 1 || b.elems.len() > 1) {
            return Ok(self.array_equality(op, a, b));
        }
        if op.is_comparison() {
            let x = a.elems.first().copied().unwrap_or(Elem::K(0.0));
            let y = b.elems.first().copied().unwrap_or(Elem::K(0.0));
            let c = match op {
                HBin::Lt => CmpOp::Lt,
                HBin::Le => CmpOp::Le,
                HBin::Gt => CmpOp::Gt,
                HBin::Ge => CmpOp::Ge,
                HBin::Eq => CmpOp::Eq,
                _ => CmpOp::Ne,
            };
            let r = self.cmp_elem(c, x, a.base, y, b.base);
            return Ok(Value::scalar(Base::BOOL, r));
        }
        match op {
            HBin::Mul if !a.dims.is_empty() && !b.dims.is_empty() => {
                self.contraction(a, b, rb, rdims, e)
            }
            HBin::Caret if a.elems.len() == 3 && b.elems.len() == 3 => {
                let c = self.cross(a, b, rb);
                Ok(c)
            }
            HBin::Caret if !a.dims.is_empty() && !b.dims.is_empty() => {
                Ok(self.wedge(a, b, rb, rdims))
            }
            HBin::Div if !b.dims.is_empty() => self.divide_by_matrix(a, b, rb, rdims, e),
            _ => self.elementwise(op, a, b, rb, e),
        }
    }

    /// `a == b` / `a != b` on arrays: equal when every element is.
    fn array_equality(&mut self, op: HBin, a: &Value, b: &Value) -> Value {
        let n = a.elems.len().max(b.elems.len());
        let mut all = Elem::K(1.0);
        for i in 0..n {
            let x = *a.elems.get(i).or(a.elems.first()).unwrap_or(&Elem::K(0.0));
            let y = *b.elems.get(i).or(b.elems.first()).unwrap_or(&Elem::K(0.0));
            let c = self.cmp_elem(CmpOp::Eq, x, a.base, y, b.base);
            all = match (all, c) {
                (Elem::K(k), c) if k != 0.0 => c,
                (Elem::K(_), _) | (_, Elem::K(0.0)) => Elem::K(0.0),
                (x, Elem::K(_)) => x,
                (x, c) => {
                    let r = self.arith(BinOp::And, x, Base::BOOL, c, Base::BOOL, Base::BOOL);
                    self.release_elem(x);
                    self.release_elem(c);
                    r
                }
            };
        }
        if op == HBin::Ne {
            let r = self.cmp_elem(CmpOp::Eq, all, Base::BOOL, Elem::K(0.0), Base::BOOL);
            self.release_elem(all);
            all = r;
        }
        Value::scalar(Base::BOOL, all)
    }

    /// The contraction of two arrays: the last dimension of `a` with the first
    /// of `b`.
    fn contraction(
        &mut self,
        a: &Value,
        b: &Value,
        rb: Base,
        rdims: Vec<u32>,
        e: ExprId,
    ) -> EmitResult<Value> {
        let (Some(&n), Some(&m)) = (a.dims.last(), b.dims.first()) else {
            return Err(self.unsupported("this product", Some(e)));
        };
        if n != m {
            return Err(self.unsupported("this product", Some(e)));
        }
        let n = n as usize;
        let outer = a.elems.len() / n.max(1);
        let inner = b.elems.len() / n.max(1);
        let mut elems = Vec::new();
        for i in 0..outer {
            for j in 0..inner {
                let mut acc: Option<Elem> = None;
                for k in 0..n {
                    let x = a.elems.get(i * n + k).copied().unwrap_or(Elem::K(0.0));
                    let y = b.elems.get(k * inner + j).copied().unwrap_or(Elem::K(0.0));
                    let p = self.arith(BinOp::Mul, x, a.base, y, b.base, rb);
                    acc = Some(match acc {
                        None => p,
                        Some(s) => {
                            let r = self.arith(BinOp::Add, s, rb, p, rb, rb);
                            self.release_elem(s);
                            self.release_elem(p);
                            r
                        }
                    });
                }
                elems.push(acc.unwrap_or(Elem::K(0.0)));
            }
        }
        Ok(Value {
            base: rb,
            dims: rdims,
            elems,
        })
    }

    /// The wedge product (R-LA-4): `w[i][j] = a[i]·b[j] − a[j]·b[i]`.
    fn wedge(&mut self, a: &Value, b: &Value, rb: Base, rdims: Vec<u32>) -> Value {
        let n = a.elems.len().min(b.elems.len());
        let mut elems = vec![Elem::K(0.0); n * n];
        for i in 0..n {
            for j in i + 1..n {
                let p = self.arith(BinOp::Mul, a.elems[i], a.base, b.elems[j], b.base, rb);
                let q = self.arith(BinOp::Mul, a.elems[j], a.base, b.elems[i], b.base, rb);
                let d = self.arith(BinOp::Sub, p, rb, q, rb, rb);
                let nd = self.neg(d, rb, rb);
                self.release_elem(p);
                self.release_elem(q);
                elems[i * n + j] = d;
                elems[j * n + i] = nd;
            }
        }
        Value {
            base: rb,
            dims: rdims,
            elems,
        }
    }

    /// Division by a square matrix: `s / m` is `s` times the inverse of `m`;
    /// `b / m` is `b * (1 / m)`.
    fn divide_by_matrix(
        &mut self,
        a: &Value,
        b: &Value,
        rb: Base,
        rdims: Vec<u32>,
        e: ExprId,
    ) -> EmitResult<Value> {
        let n = match b.dims.as_slice() {
            [r, c] if r == c => *r as usize,
            _ => {
                return Err(
                    self.unsupported("division by an array that is not a square matrix", Some(e))
                );
            }
        };
        let inv = self.inverse(b, n);
        if !a.dims.is_empty() {
            let r = self.binary(HBin::Mul, a, &inv, Some((rb, rdims)), e);
            self.release(&inv);
            return r;
        }
        let x = a.elems.first().copied().unwrap_or(Elem::K(1.0));
        if x == Elem::K(1.0) {
            return Ok(inv);
        }
        let elems = inv
            .elems
            .iter()
            .map(|&y| self.arith(BinOp::Mul, x, a.base, y, Base::Float, Base::Float))
            .collect();
        self.release(&inv);
        Ok(Value {
            base: Base::Float,
            dims: inv.dims,
            elems,
        })
    }

    /// An arithmetic, bitwise or shift operator element by element, a scalar
    /// operand broadcast.
    fn elementwise(
        &mut self,
        op: HBin,
        a: &Value,
        b: &Value,
        rb: Base,
        e: ExprId,
    ) -> EmitResult<Value> {
        let n = a.elems.len().max(b.elems.len());
        let mut elems = Vec::new();
        for i in 0..n {
            let x = *a.elems.get(i).or(a.elems.first()).unwrap_or(&Elem::K(0.0));
            let y = *b.elems.get(i).or(b.elems.first()).unwrap_or(&Elem::K(0.0));
            let r = match op {
                HBin::Add => self.arith(BinOp::Add, x, a.base, y, b.base, rb),
                HBin::Sub => self.arith(BinOp::Sub, x, a.base, y, b.base, rb),
                HBin::Mul => self.arith(BinOp::Mul, x, a.base, y, b.base, rb),
                HBin::Div => self.arith(BinOp::Div, x, a.base, y, b.base, rb),
                HBin::Rem => self.rem(x, a.base, y, b.base, rb),
                HBin::BitAnd => self.arith(BinOp::And, x, a.base, y, b.base, rb),
                HBin::BitOr => self.arith(BinOp::Or, x, a.base, y, b.base, rb),
                HBin::Caret => self.arith(BinOp::Xor, x, a.base, y, b.base, rb),
                HBin::Shl | HBin::Shr => {
                    let sop = if op == HBin::Shl {
                        ShiftOp::Shl
                    } else {
                        ShiftOp::Shr
                    };
                    self.shift(sop, x, a.base, y, b.base, rb)
                }
                _ => return Err(self.unsupported("this operator", Some(e))),
            };
            elems.push(r);
        }
        let dims = if n > 1 {
            if a.dims.is_empty() {
                b.dims.clone()
            } else {
                a.dims.clone()
            }
        } else {
            Vec::new()
        };
        Ok(Value {
            base: rb,
            dims,
            elems,
        })
    }
}
