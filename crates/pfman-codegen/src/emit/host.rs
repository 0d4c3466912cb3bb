//! The host program's entry: [`CompiledUnit::emit_with`] sets up the emitter on a
//! thread with a large stack, binds the rendering context, runs the root
//! function, packs the stream into pixel memory and checks what the machine
//! cannot take (fixed exponents, pixel memory).

use std::collections::{BTreeMap, HashMap};

use pfman_hir::checks::FileDiagnostic;
use pfman_sim::{Field, Instr, Preset, Stream};

use super::{AnyOracle, AssumeAny, EmitOptions, EmitStats, Emitted, Emitter};
use crate::alloc::{Alloc, Packing, pack};
use crate::layout::ContextLayout;
use crate::value::{Base, Elem, Value};
use crate::{CompiledUnit, E_BINDING, E_MEMORY, E_UNSUPPORTED, FuncData, UniformArgs};

/// Stack of the host program's thread.
pub(super) const HOST_STACK: usize = 64 << 20;

/// The largest fixed-point exponent magnitude the machine's formats take.
pub(super) const MAX_EXPONENT: i32 = 256;

impl CompiledUnit {
    /// Runs the host program: binds the context, the uniform arguments and the
    /// lights, runs the root function and returns the stream, or the first E06xx
    /// error (out of memory, runaway loop, unsupported construct, binding).
    ///
    /// The host program runs on a helper thread with a large stack, so deep
    /// uniform recursion stops at the call limit (E0602), not at the host's stack.
    #[allow(clippy::result_large_err)] // one diagnostic per emission, on the error path
    pub fn emit_with<'a>(
        &'a self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        opts: &mut EmitOptions<'a>,
    ) -> Result<Emitted, FileDiagnostic> {
        if !self.has_auto() {
            return self.emit_direct(args, layout, preset, opts);
        }
        // automatic formats: chosen for this instance (cached on the unit),
        // substituted, then emitted (R-AUTO-8)
        let bound = opts.max_error.unwrap_or(crate::autofix::DEFAULT_MAX_ERROR);
        let chosen = self.chosen_cached(args, layout, preset, &opts.lights, bound)?;
        let unit = self.with_formats(&chosen.formats);
        let lights: crate::Lights<'_> = opts.lights.clone();
        let mut inner = EmitOptions {
            lights,
            any: std::mem::replace(&mut opts.any, Box::new(AssumeAny)),
            loop_limit: opts.loop_limit,
            call_limit: opts.call_limit,
            omit_lights: opts.omit_lights.clone(),
            max_error: opts.max_error,
            float_format: opts.float_format,
            fixed_shift: opts.fixed_shift,
        };
        unit.emit_direct(args, layout, preset, &mut inner)
    }

    /// [`Self::emit_with`] without choosing automatic formats (the unit's
    /// formats are all chosen, or the emission fails on an automatic one).
    #[allow(clippy::result_large_err)]
    pub(crate) fn emit_direct<'a>(
        &'a self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        opts: &mut EmitOptions<'a>,
    ) -> Result<Emitted, FileDiagnostic> {
        let run = std::thread::scope(|sc| {
            std::thread::Builder::new()
                .stack_size(HOST_STACK)
                .spawn_scoped(sc, || self.emit_on_this_thread(args, layout, preset, opts))
                .ok()
                .map(|h| h.join())
        });
        match run {
            Some(Ok(r)) => r,
            // no thread could be made (or it failed): run here
            _ => self.emit_on_this_thread(args, layout, preset, opts),
        }
    }

    #[allow(clippy::result_large_err)]
    fn emit_on_this_thread<'a>(
        &'a self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        opts: &mut EmitOptions<'a>,
    ) -> Result<Emitted, FileDiagnostic> {
        let Some(fd) = self.funcs.get(&self.root) else {
            return Err(FileDiagnostic {
                code: E_BINDING.into(),
                severity: pfman_diag::Severity::Error,
                message: "the unit has no root function".into(),
                file: self.root_file,
                range: pfman_syntax::TextRange::default(),
                label: String::new(),
                labels: vec![],
                notes: vec![],
                help: None,
                fix: None,
            });
        };
        let _float = crate::value::FloatScope::new(opts.float_format);
        let _fixed = crate::value::FixedShiftScope::new(opts.fixed_shift);
        let any = std::mem::replace(&mut opts.any, Box::new(AssumeAny));
        let mut em = Emitter::new(layout, opts, any);
        em.mem_bits = preset.mem_bits;
        em.bind_context(layout, fd);
        self.check_named_args(fd, args)?;
        let r = em.run_function(self, fd, Vec::new(), args);
        opts.any = std::mem::replace(&mut em.any, Box::new(AssumeAny));
        let v = r.map_err(|b| *b)?;
        em.release(&v);
        em.write_back_wide_context();
        // context fields the shader wrote in another format were converted at entry:
        // nothing to write back for float layouts (the common case)
        let mut out = std::mem::take(&mut em.out);
        let packing = pack(&mut out, &em.mem, &em.reserved);
        self.check_exponents(fd, &mut out)?;
        self.check_memory(fd, &packing, preset)?;
        let stats = EmitStats {
            peak_bits: packing.peak,
            light_runs: em.light_runs,
            instructions: out.len(),
            light_code: light_code_ranges(&em.light_code),
            cones: std::mem::take(&mut em.cones),
            omitted: std::mem::take(&mut em.omitted),
        };
        Ok(Emitted {
            stream: Stream::new(out),
            stats,
        })
    }

    /// E0605 when `args` names a parameter the root function does not have.
    #[allow(clippy::result_large_err)]
    fn check_named_args(&self, fd: &FuncData, args: &UniformArgs) -> Result<(), FileDiagnostic> {
        for k in args.keys() {
            if !fd.sig.params.iter().any(|p| &p.name == k && !p.is_rc) {
                let mut d = self.diag(
                    fd,
                    E_BINDING,
                    format!("`{}` has no parameter `{k}`", fd.name),
                    None,
                );
                d.help = Some(format!(
                    "its parameters are: {}",
                    fd.sig
                        .params
                        .iter()
                        .filter(|p| !p.is_rc)
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                return Err(d);
            }
        }
        Ok(())
    }

    /// E0603 when the packed stream computes in a fixed format the machine does
    /// not have: its formats have exponents in −256..=256, and a format the
    /// language allows (or a product of two) can pass that.
    #[allow(clippy::result_large_err)]
    fn check_exponents(&self, fd: &FuncData, out: &mut [Instr]) -> Result<(), FileDiagnostic> {
        let mut far: Option<i32> = None;
        for ins in out.iter_mut() {
            crate::alloc::fields_mut(ins, &mut |f: &mut Field| {
                if let Some(x) = f.fmt.fixed()
                    && !(-MAX_EXPONENT..=MAX_EXPONENT).contains(&x.exp)
                    && far.is_none_or(|e| x.exp.abs() > e.abs())
                {
                    far = Some(x.exp);
                }
            });
        }
        if let Some(exp) = far {
            let mut d = self.diag(
                fd,
                E_UNSUPPORTED,
                format!(
                    "`{}` computes in a fixed format with exponent {exp}, beyond the machine's −{MAX_EXPONENT}..={MAX_EXPONENT}",
                    fd.name
                ),
                None,
            );
            d.help = Some("use fixed formats whose exponents (and those of their products) stay within ±256, or float".into());
            return Err(d);
        }
        Ok(())
    }

    /// E0601 when the packed stream's peak does not fit the preset's pixel
    /// memory, with the largest owners at the peak.
    #[allow(clippy::result_large_err)]
    fn check_memory(
        &self,
        fd: &FuncData,
        packing: &Packing,
        preset: &Preset,
    ) -> Result<(), FileDiagnostic> {
        let peak = packing.peak;
        if peak > preset.mem_bits {
            let mut d = self.diag(
                fd,
                E_MEMORY,
                format!(
                    "`{}` needs {peak} bits of pixel memory; the `{}` preset has {}",
                    fd.name, preset.name, preset.mem_bits
                ),
                None,
            );
            let largest: Vec<String> = packing
                .at_peak
                .iter()
                .take(6)
                .map(|(n, w)| format!("{n}: {w} bits"))
                .collect();
            d.label = "does not fit".into();
            d.notes
                .push(format!("largest at the peak: {}", largest.join(", ")));
            d.help = Some("use narrower fixed formats, fewer live arrays, or a preset with more memory (--set mem_bits=N)".into());
            return Err(d);
        }
        Ok(())
    }
}

/// Per instruction whether it is light-shader code → (first index, count) runs.
fn light_code_ranges(flags: &[bool]) -> Vec<(usize, usize)> {
    let mut light_code: Vec<(usize, usize)> = Vec::new();
    for (i, _) in flags.iter().enumerate().filter(|(_, l)| **l) {
        match light_code.last_mut() {
            Some((s, n)) if *s + *n == i => *n += 1,
            _ => light_code.push((i, 1)),
        }
    }
    light_code
}

impl<'u> Emitter<'u> {
    /// An emitter with nothing emitted yet, for `layout`'s reserved ranges and
    /// root parameters and `opts`' lights and limits.
    fn new(
        layout: &ContextLayout,
        opts: &EmitOptions<'u>,
        any: Box<dyn AnyOracle + Send + 'u>,
    ) -> Self {
        Emitter {
            out: Vec::new(),
            light_code: Vec::new(),
            in_light: false,
            mem: Alloc::new(),
            reserved: layout.ranges(),
            frames: Vec::new(),
            cur: 0,
            open: Vec::new(),
            exits: Vec::new(),
            vdepth: 0,
            ein: BTreeMap::new(),
            memo: HashMap::new(),
            ctx: BTreeMap::new(),
            lights: opts.lights.lights.clone(),
            any,
            loop_limit: opts.loop_limit,
            call_limit: opts.call_limit,
            mem_bits: u32::MAX,
            light_work: None,
            light_runs: 0,
            light_surface: None,
            cur_light: None,
            omit_lights: opts.omit_lights.clone(),
            cones: Vec::new(),
            omitted: Vec::new(),
            param_fields: layout.params.clone(),
            wide: super::narrow::WideContext::default(),
        }
    }

    /// Binds the rendering context: every field of `layout`, and for a light
    /// shader `px_rc_l` / `px_rc_cl` storage of its own when the layout has none
    /// (a light run outside the light pass).
    fn bind_context(&mut self, layout: &ContextLayout, fd: &FuncData) {
        for (name, fields) in &layout.fields {
            let Some(b) = fields.first().and_then(|f| Base::of_format(f.fmt)) else {
                if fields.first().is_some_and(|f| f.fmt.is_float()) {
                    // binary32 under a narrower `float`: converted when read
                    self.wide.add(name, fields);
                }
                continue;
            };
            self.ctx.insert(
                name.clone(),
                Value {
                    base: b,
                    dims: if fields.len() > 1 {
                        vec![fields.len() as u32]
                    } else {
                        vec![]
                    },
                    elems: fields.iter().map(|f| Elem::F(*f)).collect(),
                },
            );
        }
        if fd.sig.kind == Some(pfman_hir::hir::ShadingKind::Light) {
            for n in ["px_rc_l", "px_rc_cl"] {
                if !self.ctx.contains_key(n) {
                    let fs: Vec<Field> = (0..3).map(|_| self.var_field(Base::Float, n)).collect();
                    self.ctx.insert(
                        n.into(),
                        Value {
                            base: Base::Float,
                            dims: vec![3],
                            elems: fs.into_iter().map(Elem::F).collect(),
                        },
                    );
                }
            }
        }
    }
}
