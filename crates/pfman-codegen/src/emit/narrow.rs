//! A `float` narrower than the rendering context's (`EmitOptions::float_format`):
//! the G-buffer keeps binary32 fields, the shader computes in its own format. A
//! context field is converted into a field of the shader's format the first time
//! the shader (or a light it runs) reads it, and the outputs the pipeline reads
//! back (`px_rc_ci`, `px_rc_oi`) are converted back at the end. With the default
//! format nothing here runs: the context is bound in place.

use pfman_sim::{CvtMode, Field, Instr, Operand};

use super::Emitter;
use crate::value::{Base, Elem, Value};

/// The context fields the pipeline reads after a surface shader (the imager's
/// colour and opacity): written back into the binary32 layout.
const WRITTEN_BACK: &[&str] = &["px_rc_ci", "px_rc_oi"];

/// Context fields kept in a float format other than the shader's `float`.
#[derive(Default)]
pub(crate) struct WideContext {
    /// Not yet read: the layout's fields, by name.
    pending: std::collections::BTreeMap<String, Vec<Field>>,
    /// Read: the layout's fields and the shader-format copy, by name.
    converted: Vec<(String, Vec<Field>, Vec<Field>)>,
}

impl WideContext {
    pub(crate) fn add(&mut self, name: &str, fields: &[Field]) {
        self.pending.insert(name.to_string(), fields.to_vec());
    }
}

impl Emitter<'_> {
    /// The rendering context's value `name`: bound in place, or (a binary32
    /// field under a narrower `float`) converted into the shader's format on
    /// its first read and kept for the rest of the emission.
    pub(crate) fn ctx_value(&mut self, name: &str) -> Option<Value> {
        if let Some(v) = self.ctx.get(name) {
            return Some(v.clone());
        }
        let wide = self.wide.pending.remove(name)?;
        let narrow: Vec<Field> = wide
            .iter()
            .map(|w| {
                let d = self.var_field(Base::Float, name);
                self.emit(Instr::Cvt {
                    d,
                    a: Operand::Field(*w),
                    mode: CvtMode::Round,
                });
                d
            })
            .collect();
        let v = Value {
            base: Base::Float,
            dims: if narrow.len() > 1 {
                vec![narrow.len() as u32]
            } else {
                vec![]
            },
            elems: narrow.iter().map(|f| Elem::F(*f)).collect(),
        };
        self.ctx.insert(name.to_string(), v.clone());
        self.wide.converted.push((name.to_string(), wide, narrow));
        Some(v)
    }

    /// Converts the outputs the shader read (so bound) back into the layout.
    pub(crate) fn write_back_wide_context(&mut self) {
        let conv = std::mem::take(&mut self.wide.converted);
        for (name, wide, narrow) in &conv {
            if !WRITTEN_BACK.contains(&name.as_str()) {
                continue;
            }
            for (w, n) in wide.iter().zip(narrow) {
                self.emit(Instr::Cvt {
                    d: *w,
                    a: Operand::Field(*n),
                    mode: CvtMode::Round,
                });
            }
        }
    }
}

/// Whether `float` is narrower than the built-in library's binary32 now.
pub(crate) fn narrow_now() -> bool {
    crate::value::float_fmt() != pfman_sim::FloatFmt::SINGLE
}

/// The built-in library under a narrower `float`: it computes in binary32 (its
/// range reductions, splits and bit manipulations are binary32's), so its float
/// arguments are converted up on entry and its float results rounded back to the
/// shader's format on exit. Each entry point of `builtins.rs` calls one of these
/// first when [`narrow_now`] and returns what it gives.
impl Emitter<'_> {
    /// `v` (in the shader's formats) as binary32, for use inside a
    /// [`FloatScope`](crate::value::FloatScope) of binary32; the new temporaries
    /// go into `temps`.
    fn widen(&mut self, v: &Value, temps: &mut Vec<Field>) -> Value {
        if v.base != Base::Float {
            return v.clone();
        }
        let elems = v
            .elems
            .iter()
            .map(|e| match e {
                Elem::K(x) => Elem::K(*x),
                Elem::F(f) => {
                    let d = self.temp(Base::Float);
                    self.emit(Instr::Cvt {
                        d,
                        a: Operand::Field(*f),
                        mode: CvtMode::Round,
                    });
                    temps.push(d);
                    Elem::F(d)
                }
            })
            .collect();
        Value {
            base: Base::Float,
            dims: v.dims.clone(),
            elems,
        }
    }

    /// A binary32 result element rounded into the shader's `float` (outside the
    /// binary32 scope); its binary32 temporary is freed.
    fn narrow_elem(&mut self, e: Elem) -> Elem {
        match e {
            Elem::K(x) => Elem::K(crate::value::quantize(x, Base::Float)),
            Elem::F(f) if f.fmt.is_float() && Base::of_format(f.fmt).is_none() => {
                let d = self.temp(Base::Float);
                self.emit(Instr::Cvt {
                    d,
                    a: Operand::Field(f),
                    mode: CvtMode::Round,
                });
                self.mem.free_temp(f.addr);
                Elem::F(d)
            }
            Elem::F(f) => Elem::F(f),
        }
    }

    fn narrow_value(&mut self, v: Value) -> Value {
        if v.base != Base::Float {
            return v;
        }
        let elems = v.elems.iter().map(|&e| self.narrow_elem(e)).collect();
        Value {
            base: Base::Float,
            dims: v.dims,
            elems,
        }
    }

    /// Runs `f` on `args` widened to binary32 and returns its result (a
    /// value or an element; `out` narrows it).
    fn in_binary32<A, R>(
        &mut self,
        args: &[&Value],
        f: impl FnOnce(&mut Self, Vec<Value>) -> A,
        out: impl FnOnce(&mut Self, A) -> R,
    ) -> R {
        let mut temps = Vec::new();
        let r = {
            let _single = crate::value::FloatScope::new(pfman_sim::FloatFmt::SINGLE);
            let wide: Vec<Value> = args.iter().map(|v| self.widen(v, &mut temps)).collect();
            f(self, wide)
        };
        for t in temps {
            self.mem.free_temp(t.addr);
        }
        out(self, r)
    }

    pub(crate) fn builtin32(
        &mut self,
        name: &str,
        args: &[Value],
        rt: Option<(Base, Vec<u32>, pfman_hir::ty::Qual)>,
        e: pfman_hir::hir::ExprId,
    ) -> super::EmitResult<Value> {
        let refs: Vec<&Value> = args.iter().collect();
        self.in_binary32(
            &refs,
            |em, a| em.builtin(name, &a, rt, e),
            |em, r| r.map(|v| em.narrow_value(v)),
        )
    }

    pub(crate) fn dot32(&mut self, a: &Value, b: &Value) -> Elem {
        self.in_binary32(&[a, b], |em, v| em.dot(&v[0], &v[1]), Self::narrow_elem)
    }

    pub(crate) fn normalize32(&mut self, v: &Value) -> Value {
        self.in_binary32(&[v], |em, v| em.normalize(&v[0]), Self::narrow_value)
    }

    pub(crate) fn inverse32(&mut self, m: &Value, n: usize) -> Value {
        self.in_binary32(&[m], |em, v| em.inverse(&v[0], n), Self::narrow_value)
    }

    pub(crate) fn cos_elem32(&mut self, x: Elem, b: Base) -> Elem {
        let v = Value::scalar(b, x);
        self.in_binary32(
            &[&v],
            |em, v| em.cos_elem(v[0].elems[0], v[0].base),
            Self::narrow_elem,
        )
    }

    pub(crate) fn light_term32(
        &mut self,
        call: &super::LightCall,
        ln: &Value,
    ) -> super::EmitResult<Elem> {
        use super::LightCall as C;
        let vals: Vec<&Value> = match call {
            C::Diffuse { n } => vec![ln, n],
            C::Specular { n, v, rough } => vec![ln, n, v, rough],
            C::Phong { n, v, size } => vec![ln, n, v, size],
        };
        self.in_binary32(
            &vals,
            |em, w| {
                let mut w = w.into_iter();
                let mut next = || w.next().unwrap_or_else(|| Value::konst(Base::Float, 0.0));
                let l = next();
                let c = match call {
                    C::Diffuse { .. } => C::Diffuse { n: next() },
                    C::Specular { .. } => C::Specular {
                        n: next(),
                        v: next(),
                        rough: next(),
                    },
                    C::Phong { .. } => C::Phong {
                        n: next(),
                        v: next(),
                        size: next(),
                    },
                };
                em.light_term(&c, &l)
            },
            |em, r| r.map(|e| em.narrow_elem(e)),
        )
    }
}
