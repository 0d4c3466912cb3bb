//! Calls: user functions run on the host (a new call frame binding parameters
//! from arguments, the context, pixel fields, named uniform values or defaults),
//! intrinsics and built-ins, and `printf`.

use pfman_hir::env::Callee;
use pfman_hir::env::ParamSig;
use pfman_hir::hir::{Expr, ExprId, LocalId};
use pfman_hir::intrinsics::Intrinsic;
use pfman_hir::ty::Qual;
use pfman_sim::{Field, Instr};

use super::stmt::varying_return;
use super::{CallFrame, EmitResult, Emitter, Flow, hir_base};
use crate::value::{Base, Elem, Value, base_of, imm, quantize};
use crate::{CompiledUnit, E_BINDING, E_RUNAWAY, FnKey, FuncData, UniformArgs};

impl<'u> Emitter<'u> {
    pub(super) fn call(&mut self, e: ExprId, callee: &str, args: &[ExprId]) -> EmitResult<Value> {
        let f = self.func();
        let info = f.inf.calls.get(&e).cloned();
        let rt = hir_base(&f.inf, e);
        let Some(info) = info else {
            return Err(self.unsupported(&format!("the call of `{callee}`"), Some(e)));
        };
        match info.callee {
            Callee::Intrinsic(i) => self.intrinsic(i, e, args, rt),
            Callee::Fn(loc) => {
                let unit = self.unit();
                let is_prelude = Some(loc.file) == unit.prelude;
                let slot = unit.files.iter().position(|x| x.0 == loc.file);
                let key: Option<FnKey> = slot.map(|s| (s, loc.index));
                let key = key.map(|k| unit.links.get(&k).copied().unwrap_or(k));
                let target = key.and_then(|k| unit.funcs.get(&k).map(|fd| (k, fd)));
                match target {
                    Some((k, fd)) if fd.sig.has_body && !is_prelude => self.call_user(k, e, args),
                    _ => {
                        let mut vals = Vec::new();
                        for a in args {
                            vals.push(self.expr(*a)?);
                        }
                        let r = self.builtin(callee, &vals, rt.clone(), e);
                        for v in &vals {
                            self.release(v);
                        }
                        r
                    }
                }
            }
        }
    }

    pub(super) fn call_user(
        &mut self,
        key: FnKey,
        e: ExprId,
        args: &[ExprId],
    ) -> EmitResult<Value> {
        let unit = self.unit();
        let Some(fd) = unit.funcs.get(&key) else {
            return Err(self.unsupported("this call", Some(e)));
        };
        if self.frames.len() as u32 >= self.call_limit {
            let mut d = self.err(
                E_RUNAWAY,
                format!(
                    "the calls of `{}` nest more than {} deep on the host",
                    fd.name, self.call_limit
                ),
                Some(e),
            );
            d.help = Some("a uniform recursion must reach a case that does not recurse".into());
            return Err(d);
        }
        let mut vals = Vec::new();
        for a in args {
            vals.push(self.expr(*a)?);
        }
        self.run_function(unit, fd, vals, &UniformArgs::new())
    }

    /// Runs function `fd` with positional argument values (then `named` uniform
    /// values, then defaults) and returns its result.
    pub(crate) fn run_function(
        &mut self,
        unit: &'u CompiledUnit,
        fd: &'u FuncData,
        mut vals: Vec<Value>,
        named: &UniformArgs,
    ) -> EmitResult<Value> {
        let nloc = fd.body.locals.len();
        let caller = self.cur;
        self.frames.push(CallFrame {
            unit,
            f: fd,
            locals: vec![None; nloc],
            owned: vec![false; nloc],
            ret: None,
            alive: None,
            vdepth0: self.vdepth,
            loops: Vec::new(),
        });
        self.cur = self.frames.len() - 1;
        vals.reverse();
        let result = self.run_frame(fd, vals, named);
        self.pop_frame(caller);
        let r = result?;
        // the result slot becomes the caller's temporary
        for f in r.fields() {
            self.mem.make_temp(f.addr);
        }
        Ok(r)
    }

    /// The body of [`Self::run_function`] in its new frame: binds the parameters
    /// (`vals` reversed, the next argument last), runs the body, writes the
    /// context outputs back and takes the result.
    fn run_frame(
        &mut self,
        fd: &'u FuncData,
        mut vals: Vec<Value>,
        named: &UniformArgs,
    ) -> EmitResult<Value> {
        for (pi, &l) in fd.body.params.iter().enumerate() {
            let Some(ps) = fd.sig.params.get(pi) else {
                continue;
            };
            let Some(pb) = base_of(ps.ty.base) else {
                continue;
            };
            if ps.is_rc {
                self.bind_context_param(fd, l, ps, pb)?;
                continue;
            }
            // a parameter of the root the pipeline wrote per pixel: its fields
            let pixel = if self.frames.len() == 1 {
                self.param_fields.get(&ps.name).cloned()
            } else {
                None
            };
            if let Some(fs) = pixel.filter(|_| vals.is_empty()) {
                self.bind_pixel_param(fd, l, ps, pb, &fs)?;
                continue;
            }
            let arg = self.argument_value(fd, pi, ps, pb, &mut vals, named)?;
            self.bind_argument(fd, l, ps, pb, arg)?;
        }
        self.run_body(fd)?;
        self.write_back_context(fd);
        let ret = self.frame_mut().ret.take();
        Ok(ret.unwrap_or(Value {
            base: Base::Float,
            dims: vec![],
            elems: vec![],
        }))
    }

    /// Binds a `px_rc_*` parameter to the rendering context's value (a converted
    /// copy when the shader declares another format).
    fn bind_context_param(
        &mut self,
        fd: &FuncData,
        l: LocalId,
        ps: &ParamSig,
        pb: Base,
    ) -> EmitResult<()> {
        let nloc = fd.body.locals.len();
        let n = ps.ty.element_count() as usize;
        let v = match self.ctx_value(&ps.name) {
            Some(v) => v,
            // a surface reads these only inside illuminance, which binds them
            None if matches!(ps.name.as_str(), "px_rc_l" | "px_rc_cl") => Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: vec![Elem::K(0.0); n],
            },
            None => {
                return Err(self.err(
                    E_BINDING,
                    format!("the rendering context does not provide `{}` here", ps.name),
                    None,
                ));
            }
        };
        let v = if v.base == pb {
            v
        } else {
            // a shader declaring another format: a converted copy
            let fields: Vec<Field> = (0..n).map(|_| self.var_field(pb, &ps.name)).collect();
            for (d, s) in fields.iter().zip(v.elems.iter()) {
                self.store_elem(*d, *s, v.base);
            }
            self.frame_mut().owned.resize(nloc, false);
            Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: fields.into_iter().map(Elem::F).collect(),
            }
        };
        let owned = self.ctx.get(&ps.name).is_some_and(|c| c.base != v.base);
        self.set_local(l, v, owned);
        Ok(())
    }

    /// Binds a parameter of the root to the pixel fields the pipeline wrote
    /// ([`ContextLayout::params`](crate::ContextLayout::params)): read in place,
    /// or a converted copy in another format.
    fn bind_pixel_param(
        &mut self,
        fd: &FuncData,
        l: LocalId,
        ps: &ParamSig,
        pb: Base,
        fs: &[Field],
    ) -> EmitResult<()> {
        let n = ps.ty.element_count() as usize;
        let fb = fs
            .first()
            .and_then(|f| Base::of_format(f.fmt))
            .unwrap_or(pb);
        let q = fd.inf.local_type(l).map_or(ps.qual, |t| t.1);
        if fs.len() != n || q == Qual::Uniform {
            return Err(self.err(
                E_BINDING,
                if q == Qual::Uniform {
                    format!("uniform parameter `{}` bound to pixel fields", ps.name)
                } else {
                    format!(
                        "parameter `{}` takes {n} value(s); {} pixel fields were bound",
                        ps.name,
                        fs.len()
                    )
                },
                None,
            ));
        }
        if fs.iter().any(|f| Base::of_format(f.fmt).is_none()) {
            // binary32 fields under a narrower `float`: a converted copy
            let fields: Vec<Field> = fs
                .iter()
                .map(|w| {
                    let d = self.var_field(pb, &ps.name);
                    self.emit(pfman_sim::Instr::Cvt {
                        d,
                        a: pfman_sim::Operand::Field(*w),
                        mode: pfman_sim::CvtMode::Round,
                    });
                    d
                })
                .collect();
            let c = Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: fields.into_iter().map(Elem::F).collect(),
            };
            self.set_local(l, c, true);
            return Ok(());
        }
        let v = Value {
            base: fb,
            dims: ps.ty.dims.clone(),
            elems: fs.iter().map(|f| Elem::F(*f)).collect(),
        };
        if fb == pb {
            // read in place: the G-buffer's copy is this pixel's own
            self.set_local(l, v, false);
        } else {
            // another format: a converted copy
            let fields: Vec<Field> = (0..n).map(|_| self.var_field(pb, &ps.name)).collect();
            for (d, s) in fields.iter().zip(v.elems.iter()) {
                self.store_elem(*d, *s, fb);
            }
            let c = Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: fields.into_iter().map(Elem::F).collect(),
            };
            self.set_local(l, c, true);
        }
        Ok(())
    }

    /// The value of parameter `pi`: the next positional argument, else the
    /// named uniform value, else its default (E0605 when there is none).
    fn argument_value(
        &mut self,
        fd: &FuncData,
        pi: usize,
        ps: &ParamSig,
        pb: Base,
        vals: &mut Vec<Value>,
        named: &UniformArgs,
    ) -> EmitResult<Value> {
        let n = ps.ty.element_count() as usize;
        let arg = if let Some(v) = vals.pop() {
            v
        } else if let Some(xs) = named.get(&ps.name) {
            if xs.len() != n && xs.len() != 1 {
                return Err(self.err(
                    E_BINDING,
                    format!(
                        "parameter `{}` takes {n} value(s); {} were given",
                        ps.name,
                        xs.len()
                    ),
                    None,
                ));
            }
            Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: (0..n)
                    .map(|i| Elem::K(quantize(*xs.get(i).or(xs.first()).unwrap_or(&0.0), pb)))
                    .collect(),
            }
        } else if let Some(Some(cv)) = fd.defaults.get(pi) {
            let el = cv.flatten();
            Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: (0..n)
                    .map(|i| Elem::K(quantize(*el.get(i).or(el.first()).unwrap_or(&0.0), pb)))
                    .collect(),
            }
        } else {
            return Err(self.err(
                E_BINDING,
                format!("parameter `{}` has no value and no default", ps.name),
                None,
            ));
        };
        Ok(arg)
    }

    /// Binds an argument value to its parameter: a uniform one as it is, a
    /// varying one by value (a copy the callee may write).
    fn bind_argument(
        &mut self,
        fd: &FuncData,
        l: LocalId,
        ps: &ParamSig,
        pb: Base,
        arg: Value,
    ) -> EmitResult<()> {
        let n = ps.ty.element_count() as usize;
        let arg = self.convert(arg, pb);
        let arg = self.broadcast(arg, n);
        let q = fd.inf.local_type(l).map_or(ps.qual, |t| t.1);
        if arg.is_uniform() {
            let mut a = arg;
            a.dims = ps.ty.dims.clone();
            self.set_local(l, a, false);
        } else if q == Qual::Uniform {
            return Err(self.err(
                E_BINDING,
                format!("a varying value passed to uniform parameter `{}`", ps.name),
                None,
            ));
        } else {
            // pass by value: a copy the callee may write
            let fields: Vec<Field> = (0..n).map(|_| self.var_field(pb, &ps.name)).collect();
            for (d, s) in fields.iter().zip(arg.elems.iter()) {
                self.store_elem(*d, *s, pb);
            }
            self.release(&arg);
            let v = Value {
                base: pb,
                dims: ps.ty.dims.clone(),
                elems: fields.into_iter().map(Elem::F).collect(),
            };
            self.set_local(l, v, true);
        }
        Ok(())
    }

    /// Runs the function's body; one with a `return` under varying control runs
    /// in an enable scope with a "still running" flag its returns clear.
    fn run_body(&mut self, fd: &FuncData) -> EmitResult<()> {
        let has_vret = fd
            .body
            .root
            .is_some_and(|r| varying_return(&fd.body, &fd.inf, r, false));
        let save = if has_vret {
            let s = self.en_save("saved enable (function)");
            let a = self.flag(&format!("`{}` still running", fd.name));
            self.emit(Instr::Mov {
                d: a,
                a: imm(1.0, Base::BOOL),
            });
            self.exits.push(a);
            self.frame_mut().alive = Some(a);
            Some(s)
        } else {
            None
        };
        let r = match fd.body.root {
            Some(root) => self.stmt(root),
            None => Ok(Flow::Normal),
        };
        if let Some(s) = save {
            self.exits.pop();
            if let Some(a) = self.frame().alive {
                self.mem.free(a.addr);
            }
            self.en_restore(s);
        }
        r?;
        Ok(())
    }

    /// Outputs the shader declared in another format than the context's:
    /// converted back into the context's fields.
    fn write_back_context(&mut self, fd: &FuncData) {
        for (pi, &l) in fd.body.params.iter().enumerate() {
            let Some(ps) = fd.sig.params.get(pi) else {
                continue;
            };
            if !ps.is_rc
                || !matches!(
                    ps.name.as_str(),
                    "px_rc_ci" | "px_rc_oi" | "px_rc_cl" | "px_rc_l"
                )
            {
                continue;
            }
            let (Some(ctxv), Some(Some(v))) = (
                self.ctx.get(&ps.name).cloned(),
                self.frame().locals.get(l.index()).cloned(),
            ) else {
                continue;
            };
            if ctxv.base != v.base {
                for (d, src) in ctxv.fields().zip(v.elems.iter()) {
                    self.store_elem(d, *src, v.base);
                }
            }
        }
    }

    /// Leaves the current frame for `caller`'s, freeing the fields of the
    /// variables the frame owned.
    fn pop_frame(&mut self, caller: usize) {
        let frame = self.frames.pop();
        self.cur = caller;
        if let Some(frame) = frame {
            for (v, owned) in frame.locals.iter().zip(frame.owned.iter()) {
                if let (Some(v), true) = (v, owned) {
                    for f in v.fields() {
                        self.mem.free(f.addr);
                    }
                }
            }
        }
    }

    pub(super) fn intrinsic(
        &mut self,
        i: Intrinsic,
        e: ExprId,
        args: &[ExprId],
        rt: Option<(Base, Vec<u32>, Qual)>,
    ) -> EmitResult<Value> {
        match i {
            Intrinsic::Printf => self.printf(e, args),
            Intrinsic::Diffuse | Intrinsic::Specular | Intrinsic::Phong => {
                // not prefetched (inside an illuminance body or a nested call): its own pass
                self.prefetch_one(e)?;
                let key = (self.cur_id(), e);
                match self.memo.remove(&key) {
                    Some(v) => {
                        for f in v.fields() {
                            self.mem.make_temp(f.addr);
                        }
                        Ok(v)
                    }
                    None => Err(self.unsupported("this light-loop call", Some(e))),
                }
            }
            _ => {
                let mut vals = Vec::new();
                for a in args {
                    vals.push(self.expr(*a)?);
                }
                let name = i.name();
                let r = self.builtin(name, &vals, rt, e);
                for v in &vals {
                    self.release(v);
                }
                r
            }
        }
    }

    pub(super) fn printf(&mut self, _e: ExprId, args: &[ExprId]) -> EmitResult<Value> {
        let body = &self.func().body;
        let fmt = match args.first().map(|a| body.expr(body.unparen(*a))) {
            Some(Expr::String(s)) => s.trim_matches('"').to_string(),
            _ => String::new(),
        };
        let mut vals = Vec::new();
        for a in args.iter().skip(1) {
            vals.push(self.expr(*a)?);
        }
        // uniform values are formatted on the host; varying ones are traced fields
        let mut text = String::new();
        let mut fields = Vec::new();
        let mut it = vals.iter();
        let mut chars = fmt.chars().peekable();
        while let Some(c) = chars.next() {
            if c == '%' {
                if chars.peek() == Some(&'%') {
                    chars.next();
                    text.push('%');
                    continue;
                }
                while let Some(&d) = chars.peek() {
                    chars.next();
                    if d.is_ascii_alphabetic() {
                        break;
                    }
                }
                if let Some(v) = it.next() {
                    for (k, el) in v.elems.iter().enumerate() {
                        if k > 0 {
                            text.push(' ');
                        }
                        match el {
                            // a float is a binary32: the shortest spelling that
                            // reads back, as the simulator prints a varying one
                            Elem::K(x) => text.push_str(&match v.base {
                                Base::Float => format!("{}", *x as f32),
                                Base::Fixed(_) => format!("{x}"),
                            }),
                            Elem::F(f) => {
                                text.push_str(&format!("<m[{}]>", f.addr));
                                fields.push(*f);
                            }
                        }
                    }
                }
            } else if c == '\\' && chars.peek() == Some(&'n') {
                chars.next();
            } else {
                text.push(c);
            }
        }
        self.emit(Instr::Print { text, fields });
        for v in &vals {
            self.release(v);
        }
        Ok(Value {
            base: Base::Float,
            dims: vec![],
            elems: vec![],
        })
    }
}
