//! Choosing automatic `fixed` formats at least cost (docs/language.md, R-AUTO-8):
//! the range and error analysis are `pfman_hir::autofix`'s; this module adds
//! the machine: for one shader instance it picks the fraction bits of every
//! automatic value so that the bound on the outputs' error holds, at the least
//! cycles on the preset's cost table (then the fewest peak pixel-memory bits),
//! and substitutes the chosen formats into the unit before it emits.
//!
//! The search: integer bits follow from each value's baseline range; one
//! fraction width for all values is found first (the smallest meeting the
//! bound); then each value in turn is narrowed as far as the bound allows, and
//! the narrowing is kept when the emitted stream is no more costly. Every
//! candidate's error is the analysis' sound bound, never a measurement.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use pfman_hir::autofix::{Analysis, FnData, Instance, Source, Substituted, format_for};
use pfman_hir::checks::FileDiagnostic;
use pfman_hir::hir::LocalId;
use pfman_hir::item_tree::ItemLoc;
use pfman_hir::ty::{Base, FixedFmt, Ty};
use pfman_sim::Preset;

use crate::{CompiledUnit, ContextLayout, EmitOptions, UniformArgs};

/// Cannot choose automatic formats: no formats meet the bound, or an automatic
/// value is somewhere the backend cannot substitute yet.
pub const E_AUTO: &str = "E0606";

/// The default bound: half a step of an 8-bit image (R-AUTO-7).
pub const DEFAULT_MAX_ERROR: f64 = 0.5 / 255.0;

/// Widest fraction the search tries.
const MAX_FRAC: i32 = 48;

/// One automatic value's choice (a row of `pfman emit --explain-formats`).
#[derive(Clone, Debug, PartialEq)]
pub struct FormatRow {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    pub format: FixedFmt,
    /// Storage bits per element (sign included).
    pub bits: u32,
    /// This value's share of the output error: the bound with only its
    /// rounding, over the bound with all of them.
    pub share: f64,
    /// What set its range (the values stored into it).
    pub sources: Vec<String>,
}

/// The formats chosen for one shader instance and what they achieve.
#[derive(Clone, Debug, PartialEq)]
pub struct ChosenFormats {
    pub formats: BTreeMap<LocalId, FixedFmt>,
    pub rows: Vec<FormatRow>,
    pub bound: f64,
    /// The analysis' bound on the outputs' error with these formats.
    pub error: f64,
    pub cycles: u64,
    pub peak_bits: u32,
    pub discontinuities: u32,
    pub assumptions: Vec<String>,
}

/// The cache of choices of one unit, by instance.
pub(crate) type ChoiceCache = Arc<Mutex<Vec<(String, Arc<ChosenFormats>)>>>;

struct UnitSource<'a> {
    unit: &'a CompiledUnit,
}

impl Source for UnitSource<'_> {
    fn function(&self, loc: ItemLoc) -> Option<FnData<'_>> {
        let slot = self.unit.files.iter().position(|f| f.0 == loc.file)?;
        let key = (slot, loc.index);
        let key = self.unit.links.get(&key).copied().unwrap_or(key);
        let fd = self.unit.funcs.get(&key)?;
        Some(FnData {
            body: &fd.body,
            inf: &fd.inf,
            env: &self.unit.files.get(fd.file)?.2,
            sig: &fd.sig,
            defaults: fd.defaults.clone(),
        })
    }
}

impl CompiledUnit {
    fn root_loc(&self) -> Option<ItemLoc> {
        Some(ItemLoc {
            file: self.files.get(self.root.0)?.0,
            index: self.root.1,
        })
    }

    /// The root's automatic values (bare `fixed` locals and parameters).
    pub fn auto_values(&self) -> Vec<pfman_hir::autofix::AutoValue> {
        self.funcs
            .get(&self.root)
            .map(|f| pfman_hir::autofix::auto_values(&f.body, &f.inf))
            .unwrap_or_default()
    }

    /// Whether any function of the unit has an automatic value.
    pub fn has_auto(&self) -> bool {
        self.funcs
            .values()
            .any(|f| !pfman_hir::autofix::auto_values(&f.body, &f.inf).is_empty())
    }

    /// The unit with `formats` substituted for the root's automatic values: the
    /// root is inferred again with them, so every intermediate format derives
    /// from them.
    pub fn with_formats(&self, formats: &BTreeMap<LocalId, FixedFmt>) -> CompiledUnit {
        let mut u = self.clone();
        u.auto_cache = Arc::new(Mutex::new(Vec::new()));
        if let Some(fd) = u.funcs.get_mut(&self.root) {
            let env = &self.files[fd.file].2;
            fd.inf = pfman_hir::infer::infer_body_with(&fd.body, env, &fd.sig, formats);
            for (pi, &l) in fd.body.params.iter().enumerate() {
                if let (Some(f), Some(p)) = (formats.get(&l), fd.sig.params.get_mut(pi)) {
                    p.ty = Ty::array(Base::Fixed(*f), p.ty.dims.clone());
                }
            }
        }
        u
    }

    /// The analysis' bound on the outputs' error with `formats` for the root's
    /// automatic values (infinite when it cannot be bounded).
    pub fn error_with(&self, inst: &Instance, formats: &BTreeMap<LocalId, FixedFmt>) -> f64 {
        match self.analyze_with(inst, Some(formats)) {
            Some(a) if a.problems.is_empty() => a.output_error,
            _ => f64::INFINITY,
        }
    }

    /// The baseline ranges of the root's automatic values for `inst`.
    pub fn auto_ranges(&self, inst: &Instance) -> Vec<pfman_hir::autofix::ValueReport> {
        self.analyze_with(inst, None)
            .map(|a| a.values)
            .unwrap_or_default()
    }

    fn analyze_with(
        &self,
        inst: &Instance,
        formats: Option<&BTreeMap<LocalId, FixedFmt>>,
    ) -> Option<Analysis> {
        let root = self.root_loc()?;
        let src = UnitSource { unit: self };
        match formats {
            None => pfman_hir::autofix::analyze(&src, root, inst, None),
            Some(fm) => {
                let fd = self.funcs.get(&self.root)?;
                let env = &self.files.get(fd.file)?.2;
                let inf = pfman_hir::infer::infer_body_with(&fd.body, env, &fd.sig, fm);
                let s = Substituted {
                    inner: src,
                    root,
                    inf: &inf,
                };
                pfman_hir::autofix::analyze(&s, root, inst, Some(fm))
            }
        }
    }

    fn auto_error(
        &self,
        message: String,
        notes: Vec<String>,
        local: Option<LocalId>,
    ) -> FileDiagnostic {
        let fd = self.funcs.get(&self.root);
        let range = fd.and_then(|f| local.and_then(|l| f.map.local_names.get(l.index()).copied()));
        let mut d = match fd {
            Some(f) => self.diag(f, E_AUTO, message, range),
            None => FileDiagnostic {
                code: E_AUTO.into(),
                severity: pfman_diag::Severity::Error,
                message,
                file: self.root_file,
                range: pfman_syntax::TextRange::default(),
                label: String::new(),
                labels: vec![],
                notes: vec![],
                help: None,
                fix: None,
            },
        };
        d.notes = notes;
        d.help = Some(
            "give the value an explicit format, keep it in float, or allow a larger error (--max-error E)"
                .into(),
        );
        d
    }

    /// The instance the analysis sees for `args` and the scene's `lights`.
    pub fn instance_of(
        &self,
        args: &UniformArgs,
        lights: &crate::Lights<'_>,
        from_scene: bool,
    ) -> Instance {
        let mut inst = Instance {
            uniforms: args.clone(),
            from_scene,
            ..Instance::default()
        };
        if from_scene {
            let (mut n, mut amb, mut cmax) = (0u32, 0u32, 0f64);
            for (lu, la) in &lights.lights {
                if lu.is_ambient_light() {
                    amb += 1;
                } else {
                    n += 1;
                }
                let intensity = la
                    .get("intensity")
                    .and_then(|v| v.first().copied())
                    .unwrap_or(1.0);
                let color = la
                    .get("lightcolor")
                    .map(|v| v.iter().copied().fold(0.0, f64::max))
                    .unwrap_or(1.0);
                cmax = cmax.max(intensity.abs() * color.abs());
            }
            inst.lights = n;
            inst.ambient_lights = amb;
            inst.light_color_max = if lights.lights.is_empty() { 0.0 } else { cmax };
        }
        inst
    }

    /// Chooses the automatic formats of the root for one instance (see the
    /// module): the cheapest found that meets `bound`, or E0510/E0511/E0606.
    #[allow(clippy::result_large_err)]
    pub fn choose_formats(
        &self,
        inst: &Instance,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        lights: &crate::Lights<'_>,
        bound: f64,
    ) -> Result<ChosenFormats, FileDiagnostic> {
        for (k, f) in &self.funcs {
            if *k != self.root && !pfman_hir::autofix::auto_values(&f.body, &f.inf).is_empty() {
                return Err(self.auto_error(
                    format!(
                        "`{}` has bare `fixed` values and is called from `{}`: formats are chosen only for a shading function's own values so far",
                        f.name, self.name
                    ),
                    vec!["the instantiation of ordinary functions per argument format is not implemented yet".into()],
                    None,
                ));
            }
        }
        let base = self.analyze_with(inst, None).ok_or_else(|| {
            self.auto_error("the shader has no body to analyze".into(), vec![], None)
        })?;
        if let Some(p) = base.problems.first() {
            let mut d = self.auto_error(
                p.message.clone(),
                p.chain.iter().map(|c| format!("because {c}")).collect(),
                p.local,
            );
            d.code = p.code.to_string();
            return Err(d);
        }
        let values = base.values.clone();
        let fmt_at = |fracs: &[i32]| -> Option<BTreeMap<LocalId, FixedFmt>> {
            values
                .iter()
                .zip(fracs)
                .map(|(v, &f)| Some((v.local, format_for(v.lo, v.hi, v.signed, f)?)))
                .collect()
        };
        let n = values.len();
        let map_error = |fm: &BTreeMap<LocalId, FixedFmt>| -> (f64, u32) {
            match self.analyze_with(inst, Some(fm)) {
                Some(a) if a.problems.is_empty() => (a.output_error, a.discontinuities),
                Some(a) => (f64::INFINITY, a.discontinuities),
                None => (f64::INFINITY, 0),
            }
        };
        let cost_of = |fm: &BTreeMap<LocalId, FixedFmt>| -> Option<(u64, u32)> {
            let u = self.with_formats(fm);
            let mut opts = EmitOptions {
                lights: lights.clone(),
                ..EmitOptions::default()
            };
            let e = u.emit_direct(args, layout, preset, &mut opts).ok()?;
            let cycles: u64 = e
                .stream
                .instrs
                .iter()
                .map(|i| pfman_sim::cost::cost(i, preset))
                .sum();
            Some((cycles, e.stats.peak_bits))
        };
        // the start: the cheapest single format (one size and exponent for
        // every value, holding every range) that meets the bound
        let any_signed = values.iter().any(|v| v.signed);
        let single_at = |frac: i32| -> Option<BTreeMap<LocalId, FixedFmt>> {
            let widest = values
                .iter()
                .map(|v| format_for(v.lo, v.hi, any_signed, frac))
                .collect::<Option<Vec<_>>>()?
                .into_iter()
                .max_by_key(|f| f.size)?;
            Some(values.iter().map(|v| (v.local, widest)).collect())
        };
        let mut start = None;
        for f in 0..=MAX_FRAC {
            if let Some(fm) = single_at(f)
                && map_error(&fm).0 <= bound
            {
                start = Some(fm);
                break;
            }
        }
        let Some(mut current) = start else {
            let probe = self.analyze_with(inst, fmt_at(&vec![MAX_FRAC; n]).as_ref());
            let mut notes = Vec::new();
            if let Some(p) = probe.as_ref().and_then(|a| a.problems.first()) {
                notes.push(p.message.clone());
                notes.extend(p.chain.iter().map(|c| format!("because {c}")));
            } else if let Some(a) = &probe {
                notes.push(format!(
                    "at {MAX_FRAC} fraction bits the bound on the error is still {:.3e}",
                    a.output_error
                ));
            }
            return Err(self.auto_error(
                format!(
                    "no automatic formats of `{}` meet the error bound {bound:.3e}",
                    self.name
                ),
                notes,
                None,
            ));
        };
        let mut best = cost_of(&current).ok_or_else(|| {
            self.auto_error(
                "the shader does not emit with the automatic formats".into(),
                vec![],
                None,
            )
        })?;
        // per value: its own integer bits and the smallest fraction meeting the
        // bound with the others as they are; kept when the stream costs no more
        // cycles and no more peak bits (and less of one, or fewer value bits)
        for _pass in 0..3 {
            let mut changed = false;
            for v in &values {
                let cur = current
                    .get(&v.local)
                    .copied()
                    .unwrap_or(FixedFmt::auto(v.signed));
                let with = |f: i32| -> Option<BTreeMap<LocalId, FixedFmt>> {
                    let mut t = current.clone();
                    t.insert(v.local, format_for(v.lo, v.hi, v.signed, f)?);
                    Some(t)
                };
                let (mut lo, mut hi) = (-16, cur.exp.max(-16));
                if with(hi).is_none_or(|t| map_error(&t).0 > bound) {
                    continue;
                }
                while lo < hi {
                    let mid = (lo + hi).div_euclid(2);
                    match with(mid) {
                        Some(t) if map_error(&t).0 <= bound => hi = mid,
                        _ => lo = mid + 1,
                    }
                }
                let mut tried = vec![hi];
                if hi != cur.exp {
                    tried.push(cur.exp);
                }
                for f in tried {
                    let Some(t) = with(f) else { continue };
                    if t == current {
                        continue;
                    }
                    let Some(c) = cost_of(&t) else { continue };
                    let bits = |m: &BTreeMap<LocalId, FixedFmt>| -> u32 {
                        m.values().map(|f| f.storage()).sum()
                    };
                    let better = c.0 <= best.0
                        && c.1 <= best.1
                        && (c.0 < best.0 || c.1 < best.1 || bits(&t) < bits(&current));
                    if better {
                        best = c;
                        current = t;
                        changed = true;
                        break;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let formats = current;
        let fracs: Vec<i32> = values
            .iter()
            .map(|v| formats.get(&v.local).map_or(MAX_FRAC, |f| f.exp))
            .collect();
        let (error, disc) = map_error(&formats);
        let mut rows = Vec::new();
        for (i, v) in values.iter().enumerate() {
            // this value's rounding alone: the others at the widest fraction
            let format = formats
                .get(&v.local)
                .copied()
                .unwrap_or(FixedFmt::auto(v.signed));
            let alone = match fmt_at(&vec![MAX_FRAC; n]) {
                Some(mut t) => {
                    t.insert(v.local, format);
                    let _ = fracs.get(i);
                    map_error(&t).0
                }
                None => 0.0,
            };
            rows.push(FormatRow {
                name: v.name.clone(),
                lo: v.lo,
                hi: v.hi,
                format,
                bits: format.storage(),
                share: if error > 0.0 {
                    (alone / error).min(1.0)
                } else {
                    0.0
                },
                sources: v.sources.clone(),
            });
        }
        Ok(ChosenFormats {
            formats,
            rows,
            bound,
            error,
            cycles: best.0,
            peak_bits: best.1,
            discontinuities: disc,
            assumptions: inst.assumptions(),
        })
    }

    /// The formats [`CompiledUnit::emit_with`] chooses for `args` with no
    /// lights and the scene-less assumptions (what `pfman emit
    /// --explain-formats` prints).
    #[allow(clippy::result_large_err)]
    pub fn explain_formats(
        &self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        bound: f64,
    ) -> Result<Arc<ChosenFormats>, FileDiagnostic> {
        self.chosen_cached(args, layout, preset, &crate::Lights::default(), bound)
    }

    /// [`Self::choose_formats`] cached per instance on this unit.
    #[allow(clippy::result_large_err)]
    pub(crate) fn chosen_cached(
        &self,
        args: &UniformArgs,
        layout: &ContextLayout,
        preset: &Preset,
        lights: &crate::Lights<'_>,
        bound: f64,
    ) -> Result<Arc<ChosenFormats>, FileDiagnostic> {
        let from_scene = !lights.lights.is_empty();
        let key = format!(
            "{args:?}|{:?}|{}|{}|{}",
            lights
                .lights
                .iter()
                .map(|(u, a)| (u.name.clone(), a.clone()))
                .collect::<Vec<_>>(),
            bound.to_bits(),
            preset.name,
            from_scene
        );
        if let Ok(c) = self.auto_cache.lock()
            && let Some((_, v)) = c.iter().find(|(k, _)| *k == key)
        {
            return Ok(v.clone());
        }
        let inst = self.instance_of(args, lights, from_scene);
        let chosen = Arc::new(self.choose_formats(&inst, args, layout, preset, lights, bound)?);
        if let Ok(mut c) = self.auto_cache.lock() {
            c.push((key, chosen.clone()));
        }
        Ok(chosen)
    }
}

/// The `--explain-formats` table of `chosen` for shader `name`, as `.pfs`
/// comment lines.
pub fn explain_table(name: &str, chosen: &ChosenFormats) -> String {
    let mut out = format!(
        "; automatic formats of `{name}`: bound {:.3e}, the analysis' bound with these formats {:.3e}; {} cycles, peak {} bits\n",
        chosen.bound, chosen.error, chosen.cycles, chosen.peak_bits
    );
    for a in &chosen.assumptions {
        out.push_str(&format!("; assumed: {a}\n"));
    }
    if chosen.discontinuities > 0 {
        out.push_str(&format!(
            "; {} discontinuities (comparisons, varying conditions, steps) are not bounded: pixels where a flip lies within the error are outside the bound\n",
            chosen.discontinuities
        ));
    }
    out.push_str(&format!(
        "; {:<14} {:<22} {:<22} {:>4} {:>7}  {}\n",
        "value", "range", "format", "bits", "share", "set by"
    ));
    for r in &chosen.rows {
        out.push_str(&format!(
            "; {:<14} {:<22} {:<22} {:>4} {:>6.0}%  {}\n",
            r.name,
            format!("[{}, {}]", short(r.lo), short(r.hi)),
            r.format.to_string(),
            r.bits,
            r.share * 100.0,
            r.sources.join(", ")
        ));
    }
    out
}

fn short(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// The automatic formats of shading function `fn_index` of `file` without a
/// scene: its defaults, the scene-less assumptions (R-AUTO-9), no lights in the
/// stream, the standard G-buffer, the `pixelflow` preset and the default bound
/// (what hover and inlay hints show). A salsa query over [`crate::compile_shader`]'s
/// unit: it runs again only when the unit is compiled again (an edit in another
/// file's unrelated function does not; any edit to the shader's file moves its
/// positions and does).
#[salsa::tracked(returns(ref), no_eq)]
#[allow(clippy::result_large_err)] // one diagnostic, on the error path
pub fn chosen_formats(
    db: &dyn pfman_hir::Db,
    program: pfman_hir::Program,
    file: pfman_hir::SourceFile,
    fn_index: u32,
) -> Result<ChosenFormats, FileDiagnostic> {
    let unit = match crate::compiled_unit(db, program, file, fn_index) {
        Ok(u) => u,
        Err(ds) => {
            return Err(ds.first().cloned().unwrap_or_else(|| FileDiagnostic {
                code: E_AUTO.into(),
                severity: pfman_diag::Severity::Error,
                message: "the shader does not compile".into(),
                file,
                range: pfman_syntax::TextRange::default(),
                label: String::new(),
                labels: vec![],
                notes: vec![],
                help: None,
                fix: None,
            }));
        }
    };
    unit.choose_formats(
        &Instance::default(),
        &UniformArgs::new(),
        &ContextLayout::standard(),
        &Preset::pixelflow(),
        &crate::Lights::default(),
        DEFAULT_MAX_ERROR,
    )
}
