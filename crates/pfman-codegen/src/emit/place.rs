//! Places: assignment (plain and compound), reading and writing an element of an
//! array by a uniform index (on the host) or a varying one (one flag per index
//! value and a select per element).

use pfman_hir::hir::{BinOp as HBin, Expr, ExprId, LocalId};
use pfman_sim::{BinOp, CmpOp, Field, Instr, Operand, UnOp};

use super::{EmitResult, Emitter};
use crate::E_BINDING;
use crate::value::{Base, Elem, Value, base_of, imm, quantize};

impl<'u> Emitter<'u> {
    pub(super) fn assign(
        &mut self,
        op: Option<HBin>,
        lhs: ExprId,
        rhs: ExprId,
        e: ExprId,
    ) -> EmitResult<Value> {
        let v = self.ein_sum(rhs)?;
        let v = match op {
            None => v,
            Some(bop) => {
                let old = self.expr(lhs)?;
                let f = self.func();
                let rb = match (old.base, v.base) {
                    (Base::Fixed(x), Base::Fixed(y)) => {
                        let hx = pfman_hir::ty::FixedFmt {
                            signed: x.signed,
                            size: x.size,
                            exp: x.exp,
                        };
                        let hy = pfman_hir::ty::FixedFmt {
                            signed: y.signed,
                            size: y.size,
                            exp: y.exp,
                        };
                        let aop = match bop {
                            HBin::Add => Some(pfman_hir::ty::ArithOp::Add),
                            HBin::Sub => Some(pfman_hir::ty::ArithOp::Sub),
                            HBin::Mul => Some(pfman_hir::ty::ArithOp::Mul),
                            HBin::Div => Some(pfman_hir::ty::ArithOp::Div),
                            HBin::Rem => Some(pfman_hir::ty::ArithOp::Rem),
                            _ => None,
                        };
                        match aop {
                            Some(aop) => base_of(pfman_hir::ty::arith_base(
                                aop,
                                pfman_hir::ty::Base::Fixed(hx),
                                pfman_hir::ty::Base::Fixed(hy),
                            ))
                            .unwrap_or(old.base),
                            None => old.base,
                        }
                    }
                    (Base::Float, _) | (_, Base::Float) => Base::Float,
                };
                let _ = f;
                let dims = if old.dims.is_empty() && bop == HBin::Mul && !v.dims.is_empty() {
                    v.dims.clone()
                } else {
                    old.dims.clone()
                };
                let r = self.binary(bop, &old, &v, Some((rb, dims)), e)?;
                self.release(&v);
                r
            }
        };
        self.store_to(lhs, v)?;
        self.expr_after_store(lhs)
    }

    pub(super) fn expr_after_store(&mut self, lhs: ExprId) -> EmitResult<Value> {
        // the value of an assignment: the stored place, re-read (cheap: no copy)
        let body = &self.func().body;
        match body.expr(body.unparen(lhs)) {
            Expr::Local(l) => {
                let l = *l;
                self.read_local(l, lhs)
            }
            _ => Ok(Value {
                base: Base::Float,
                dims: vec![],
                elems: vec![Elem::K(0.0)],
            }),
        }
    }

    /// Resolves a place: the local and, per choice of a varying index, the
    /// condition flag and the element indices.
    pub(super) fn place(&mut self, e: ExprId) -> EmitResult<Place> {
        let body = &self.func().body;
        match body.expr(body.unparen(e)).clone() {
            Expr::Local(l) => {
                let v = self.read_local(l, e)?;
                Ok((l, vec![(None, (0..v.elems.len()).collect())], v.dims))
            }
            Expr::Index { base, index } => {
                let (l, choices, dims) = self.place(base)?;
                let Some((&n, rest)) = dims.split_first() else {
                    return Err(self.unsupported("indexing a scalar", Some(e)));
                };
                let stride: usize = rest.iter().map(|&d| d as usize).product();
                let iv = self.expr(index)?;
                let mut out = Vec::new();
                if let Some(k) = iv.as_const() {
                    let k = clamp_index(k, n);
                    for (c, idx) in choices {
                        out.push((c, idx[k * stride..(k + 1) * stride].to_vec()));
                    }
                } else {
                    let flags = self.index_flags(&iv, n);
                    for (c, idx) in &choices {
                        for (k, fl) in flags.iter().enumerate() {
                            let cond = match c {
                                None => *fl,
                                Some(cf) => {
                                    let d = self.flag("index condition");
                                    self.emit(Instr::Bin {
                                        op: BinOp::And,
                                        d,
                                        a: Operand::Field(*cf),
                                        b: Operand::Field(*fl),
                                    });
                                    d
                                }
                            };
                            out.push((Some(cond), idx[k * stride..(k + 1) * stride].to_vec()));
                        }
                    }
                }
                self.release(&iv);
                Ok((l, out, rest.to_vec()))
            }
            _ => Err(self.unsupported("assignment to this expression", Some(e))),
        }
    }

    /// One flag per index value: 1 where the (clamped, floored) index equals it.
    pub(super) fn index_flags(&mut self, iv: &Value, n: u32) -> Vec<Field> {
        let x = iv.elems.first().copied().unwrap_or(Elem::K(0.0));
        let ib = iv.base;
        // floor a float index
        let (x, xb) = if ib == Base::Float {
            let f = self.materialize(x, ib);
            let d = self.temp(Base::Float);
            self.emit(Instr::Un {
                op: UnOp::Floor,
                d,
                a: Operand::Field(f),
            });
            (Elem::F(d), Base::Float)
        } else {
            (x, ib)
        };
        let mut flags = Vec::new();
        for k in 0..n {
            let d = self.flag("index condition");
            let (op, kv) = if k == 0 && n > 1 {
                (CmpOp::Le, 0.0)
            } else if k + 1 == n && n > 1 {
                (CmpOp::Ge, f64::from(k))
            } else if n == 1 {
                (CmpOp::Ne, f64::NAN)
            } else {
                (CmpOp::Eq, f64::from(k))
            };
            if n == 1 {
                self.emit(Instr::Mov {
                    d,
                    a: imm(1.0, Base::BOOL),
                });
            } else {
                let r = self.cmp_elem(op, x, xb, Elem::K(kv), Base::INT);
                self.store_elem(d, r, Base::BOOL);
                self.release_elem(r);
            }
            flags.push(d);
        }
        if xb == Base::Float && ib == Base::Float {
            self.release_elem(x);
        }
        flags
    }

    pub(super) fn store_to(&mut self, lhs: ExprId, v: Value) -> EmitResult<()> {
        let (l, choices, _) = self.place(lhs)?;
        let Some(cur) = self.frame().locals.get(l.index()).cloned().flatten() else {
            return Err(self.err(
                E_BINDING,
                "assignment to a variable without storage".into(),
                Some(lhs),
            ));
        };
        let mut cur = cur;
        let total: usize = choices.first().map_or(0, |c| c.1.len());
        let v = self.broadcast(v, total);
        for (cond, idx) in &choices {
            for (j, &i) in idx.iter().enumerate() {
                let src = *v.elems.get(j).or(v.elems.first()).unwrap_or(&Elem::K(0.0));
                let Some(slot) = cur.elems.get(i).copied() else {
                    continue;
                };
                match (slot, cond) {
                    (Elem::K(_), None) => {
                        if let Elem::K(x) = src {
                            let conv = quantize(quantize(x, v.base), cur.base);
                            cur.elems[i] = Elem::K(conv);
                        } else {
                            return Err(self.err(
                                E_BINDING,
                                "a varying value stored into a uniform variable".into(),
                                Some(lhs),
                            ));
                        }
                    }
                    (Elem::F(d), None) => self.store_elem(d, src, v.base),
                    (Elem::F(d), Some(c)) => {
                        let r = self.sel(Elem::F(*c), src, v.base, Elem::F(d), cur.base, cur.base);
                        self.store_elem(d, r, cur.base);
                        self.release_elem(r);
                    }
                    (Elem::K(_), Some(_)) => {
                        return Err(self.err(
                            E_BINDING,
                            "a varying index into a uniform array".into(),
                            Some(lhs),
                        ));
                    }
                }
            }
        }
        for (c, _) in &choices {
            if let Some(c) = c {
                self.mem.free(c.addr);
            }
        }
        self.release(&v);
        self.set_local_keep(l, cur);
        Ok(())
    }

    pub(super) fn set_local_keep(&mut self, l: LocalId, v: Value) {
        if let Some(slot) = self.frame_mut().locals.get_mut(l.index()) {
            *slot = Some(v);
        }
    }

    pub(super) fn index(&mut self, base: ExprId, index: ExprId, e: ExprId) -> EmitResult<Value> {
        let bv = self.expr(base)?;
        let Some((&n, rest)) = bv.dims.split_first() else {
            return Err(self.unsupported("indexing a scalar", Some(e)));
        };
        let rest = rest.to_vec();
        let stride: usize = rest.iter().map(|&d| d as usize).product();
        let iv = self.expr(index)?;
        if let Some(k) = iv.as_const() {
            let k = clamp_index(k, n);
            let elems = bv
                .elems
                .get(k * stride..(k + 1) * stride)
                .map(<[Elem]>::to_vec)
                .unwrap_or_default();
            // release the parts of a temporary base that are not taken
            for (i, el) in bv.elems.iter().enumerate() {
                if i < k * stride || i >= (k + 1) * stride {
                    self.release_elem(*el);
                }
            }
            return Ok(Value {
                base: bv.base,
                dims: rest,
                elems,
            });
        }
        let flags = self.index_flags(&iv, n);
        self.release(&iv);
        let mut elems = Vec::new();
        for j in 0..stride {
            let mut acc = bv.elems.get(j).copied().unwrap_or(Elem::K(0.0));
            let mut acc_new = false;
            for (k, fl) in flags.iter().enumerate().skip(1) {
                let x = bv
                    .elems
                    .get(k * stride + j)
                    .copied()
                    .unwrap_or(Elem::K(0.0));
                let r = self.sel(Elem::F(*fl), x, bv.base, acc, bv.base, bv.base);
                if acc_new {
                    self.release_elem(acc);
                }
                acc = r;
                acc_new = true;
            }
            if !acc_new {
                acc = Elem::F(self.copy_elem(acc, bv.base));
            }
            elems.push(acc);
        }
        for f in flags {
            self.mem.free(f.addr);
        }
        self.release(&bv);
        Ok(Value {
            base: bv.base,
            dims: rest,
            elems,
        })
    }

    pub(super) fn copy_elem(&mut self, e: Elem, b: Base) -> Field {
        let d = self.temp(b);
        self.store_elem(d, e, b);
        d
    }
}

/// A place: the local, per choice of a varying index its condition flag and
/// element indices, and the remaining dimensions.
pub(super) type Place = (LocalId, Vec<(Option<Field>, Vec<usize>)>, Vec<u32>);

pub(super) fn clamp_index(k: f64, n: u32) -> usize {
    let k = k.floor();
    if k.is_nan() || k < 0.0 {
        0
    } else {
        (k as u64).min(u64::from(n.saturating_sub(1))) as usize
    }
}
