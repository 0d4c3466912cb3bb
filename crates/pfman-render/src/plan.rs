//! The first half of a render: binding the scene's shaders, emitting one stream
//! per surface instance (and the imager's), laying out the G-buffer, and
//! checking that every stream is one the simulator accepts. Nothing runs on the
//! array; [`crate::execute`] does that.

use std::time::Instant;

use pfman_codegen::{CompiledUnit, ContextLayout, EmitOptions, Lights, UniformArgs};
use pfman_diag::{Diagnostic, Files};
use pfman_hir::hir::ShadingKind;
use pfman_hir::{Database, Program, SourceFile};
use pfman_scene::{Matrix, Scene, ShaderRef};
use pfman_sim::{Field, FloatFmt, Preset, Stream};

use crate::bind::{Binder, VaryingParam, files_to_read};
use crate::conflicts::conflicts_in;
use crate::execute::{cut_regions, rejected};
use crate::gbuffer::{GBUFFER_BASE, id_field, instance_layout, raster_memory, touches};
use crate::{Stats, cull, raster};
use pfman_hir::sources::ShaderSources;

/// A scene bound, compiled and emitted for one machine, ready to run
/// ([`crate::execute`]).
pub struct Plan<'s> {
    pub(crate) scene: &'s Scene,
    pub(crate) preset: &'s Preset,
    /// One per primitive (`None`: a primitive without an instance).
    pub(crate) instances: Vec<Option<Instance>>,
    /// Each primitive's varying parameters, for the rasterizer.
    pub(crate) specs: Vec<Vec<raster::ParamSpec>>,
    /// The G-buffer and the rasterizer's scratch.
    pub(crate) fields: raster::Fields,
    /// The imager's one stream (run once per region, on every pixel).
    pub(crate) imager: Option<Stream>,
    /// What planning cost (compiling and emitting; `host_seconds` is the time
    /// planning took).
    pub(crate) stats: Stats,
    /// What planning warns about: W0737 for each function of a file read that
    /// has errors but is not used by the scene.
    pub(crate) warnings: Vec<Diagnostic>,
}

impl Plan<'_> {
    /// The warnings of planning (W0737: errors in functions the scene does not
    /// use, which do not stop it).
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// The figures of planning: the shaders and functions compiled, the streams
    /// emitted, their peak memory.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Each surface instance's stream as emitted, with every light of the scene
    /// (what a region runs when no light is left out), in primitive order; for
    /// benchmarks of the simulator on real streams.
    pub fn surface_streams(&self) -> Vec<&Stream> {
        self.instances
            .iter()
            .flatten()
            .map(|i| &i.emitted)
            .collect()
    }
}

/// A surface instance: one primitive's surface shader with its bound values.
pub(crate) struct Instance {
    pub(crate) emitted: Stream,
    /// Where the rasterizer writes this instance's part of the G-buffer (its
    /// layout's context groups the stream reads, and its varying parameters).
    pub(crate) target: raster::Target,
    /// Its `px_rc_ci` fields (read back after it ran).
    pub(crate) ci: Vec<Field>,
    /// Its `px_rc_oi` fields when its stream has them (checked for non-finite
    /// values with `ci`).
    pub(crate) oi: Vec<Field>,
    /// Its surface shader's name (for the non-finite warning).
    pub(crate) shader: String,
    /// Its light-shader code: (first index, count) ranges of `emitted`.
    pub(crate) light_code: Vec<(usize, usize)>,
    /// Its streams with lights left out (one per distinct set the host
    /// decided cannot reach a region, `cull.rs`), and which regions run which
    /// (region index → index into `variants`; the others run `emitted`).
    pub(crate) variants: Vec<Variant>,
    pub(crate) by_region: std::collections::HashMap<usize, usize>,
}

/// An instance's stream with some lights left out, and what the rasterizer
/// writes for it (the groups that stream reads).
pub(crate) struct Variant {
    pub(crate) emitted: Stream,
    pub(crate) light_code: Vec<(usize, usize)>,
    pub(crate) target: raster::Target,
}

impl Instance {
    /// The stream region `r` runs, and its light-code ranges.
    pub(crate) fn stream_for(&self, r: usize) -> (&Stream, &[(usize, usize)]) {
        match self.by_region.get(&r).and_then(|&v| self.variants.get(v)) {
            Some(v) => (&v.emitted, &v.light_code),
            None => (&self.emitted, &self.light_code),
        }
    }

    /// What the rasterizer writes in region `r`: the groups and varying
    /// parameters the stream `r` runs reads.
    pub(crate) fn target_for(&self, r: usize) -> &raster::Target {
        match self.by_region.get(&r).and_then(|&v| self.variants.get(v)) {
            Some(v) => &v.target,
            None => &self.target,
        }
    }
}

/// Binds, compiles and emits `scene` for `preset` with the shaders of
/// `shaders`, and checks every stream emitted (what [`crate::check_scene`]
/// reports). A shader name two user files define stops it first (E0735,
/// [`crate::shader_conflicts`]); the notes N0736 and the warnings W0737 are
/// [`Plan::warnings`] (and lead the errors when it fails). Shader files are added to `files` so diagnostics in them render.
pub fn plan<'s>(
    scene: &'s Scene,
    shaders: &ShaderSources,
    preset: &'s Preset,
    files: &mut Files,
) -> Result<Plan<'s>, Vec<Diagnostic>> {
    plan_culling(scene, shaders, preset, files, PlanOptions::default())
}

/// What planning may leave out (both on by default; off to compare), and the
/// precision knobs codegen takes ([`RenderOptions`](crate::RenderOptions)).
#[derive(Clone, Copy, Debug)]
pub(crate) struct PlanOptions<'o> {
    /// The host's per-region light decisions (`cull.rs`).
    pub cull_lights: bool,
    /// Rasterize only the G-buffer fields the stream a region runs reads, and
    /// give a varying parameter no stream reads no G-buffer field.
    pub cull_fields: bool,
    /// The format the shaders' `float` lowers to.
    pub float_format: FloatFmt,
    /// Fraction bits every fractional fixed format gains (negative: loses).
    pub fixed_shift: i32,
    /// The surface shaders `float_format` and `fixed_shift` apply to (all when
    /// empty).
    pub float_shaders: &'o [String],
    /// The bound automatic `fixed` formats meet at each surface's outputs.
    pub max_error: Option<f64>,
}

impl Default for PlanOptions<'_> {
    fn default() -> Self {
        PlanOptions {
            cull_lights: true,
            cull_fields: true,
            float_format: FloatFmt::SINGLE,
            fixed_shift: 0,
            float_shaders: &[],
            max_error: None,
        }
    }
}

/// [`plan`], with the host's per-region decisions (`cull.rs`, the fields
/// rasterized) on or off.
pub(crate) fn plan_culling<'s>(
    scene: &'s Scene,
    shaders: &ShaderSources,
    preset: &'s Preset,
    files: &mut Files,
    opts: PlanOptions<'_>,
) -> Result<Plan<'s>, Vec<Diagnostic>> {
    plan_in(
        scene,
        shaders,
        preset,
        files,
        opts,
        &mut SourceStore::default(),
    )
}

/// The salsa database a planner keeps across renders: one `SourceFile` input
/// per shader path (its text set again only when it changed) and one
/// `Program` input per list of files read, so that parsing, checking and
/// compiling (`pfman_codegen::compile_shader`, a tracked query) re-run only
/// for what an edit changed.
#[derive(Default)]
pub(crate) struct SourceStore {
    db: Database,
    files: std::collections::HashMap<String, SourceFile>,
    programs: std::collections::HashMap<Vec<SourceFile>, Program>,
}

impl SourceStore {
    /// The inputs of `shaders`' sources, in order.
    fn sources(&mut self, shaders: &ShaderSources) -> Vec<SourceFile> {
        use salsa::Setter;
        let mut out = Vec::with_capacity(shaders.sources.len());
        for (path, text) in &shaders.sources {
            let f = match self.files.get(path) {
                Some(&f) => {
                    if f.text(&self.db) != text {
                        f.set_text(&mut self.db).to(text.clone());
                    }
                    f
                }
                None => {
                    let f = SourceFile::new(&self.db, path.clone(), text.clone());
                    self.files.insert(path.clone(), f);
                    f
                }
            };
            out.push(f);
        }
        out
    }
}

/// [`plan_culling`] on the database `store` keeps.
pub(crate) fn plan_in<'s>(
    scene: &'s Scene,
    shaders: &ShaderSources,
    preset: &'s Preset,
    files: &mut Files,
    opts: PlanOptions<'_>,
    store: &mut SourceStore,
) -> Result<Plan<'s>, Vec<Diagnostic>> {
    let started = Instant::now();
    let sources = store.sources(shaders);
    let (db, programs) = (&store.db, &mut store.programs);
    // two user files defining a shader the scene names: nothing else is sure;
    // a user file shadowing a standard shader is a note, kept with the rest
    let notes = conflicts_in(db, &sources, scene, shaders, files);
    if notes.iter().any(Diagnostic::is_error) {
        return Err(notes.into_iter().filter(Diagnostic::is_error).collect());
    }
    let with_notes = |mut ds: Vec<Diagnostic>| {
        let mut all = notes.clone();
        all.append(&mut ds);
        all
    };
    let mut plan = planned(
        scene,
        shaders,
        preset,
        files,
        opts,
        (db, programs),
        &sources,
    )
    .map_err(&with_notes)?;
    plan.warnings = with_notes(std::mem::take(&mut plan.warnings));
    plan.stats.host_seconds = started.elapsed().as_secs_f64();
    Ok(plan)
}

/// [`plan_culling`] once the sources are in `db` and not ambiguous.
fn planned<'s>(
    scene: &'s Scene,
    shaders: &ShaderSources,
    preset: &'s Preset,
    files: &mut Files,
    opts: PlanOptions<'_>,
    (db, programs): (
        &Database,
        &mut std::collections::HashMap<Vec<SourceFile>, Program>,
    ),
    sources: &[SourceFile],
) -> Result<Plan<'s>, Vec<Diagnostic>> {
    // only the files defining what the scene names (and what their prototypes
    // link to) are parsed and checked; the others are indexed by name
    let read = files_to_read(db, sources, shader_names(scene));
    let list: Vec<SourceFile> = read.iter().map(|&i| sources[i]).collect();
    let program = *programs
        .entry(list)
        .or_insert_with_key(|list| Program::new(db, list.clone()));
    let dbr = db;
    let mut binder = Binder::new(dbr, program, sources, shaders, files);
    let bound = bind_scene(&mut binder, scene)?;
    let mut stats = Stats {
        preset: preset.name.clone(),
        clock_hz: preset.clock_hz,
        files_indexed: sources.len(),
        files_read: read.iter().map(|&i| shaders.sources[i].0.clone()).collect(),
        functions_checked: read
            .iter()
            .flat_map(|&i| {
                let f = sources[i];
                pfman_hir::queries::defined_functions(dbr, f)
                    .into_iter()
                    .filter_map(move |k| pfman_hir::queries::fn_sig(dbr, f, k))
                    .map(|s| s.name.clone())
            })
            .collect(),
        ..std::mem::take(&mut binder.stats)
    };
    let warnings = binder.unused_errors();
    let specs: Vec<Vec<raster::ParamSpec>> = bound
        .varying
        .iter()
        .map(|vp| vp.iter().map(|v| v.spec.clone()).collect())
        .collect();
    let prepared = raster::prepare(scene, &specs);
    let cam = &scene.camera;
    let regions = cut_regions(&prepared, cam.width, cam.height, preset);
    let geometry = Geometry {
        cam,
        prepared: &prepared,
        regions: &regions,
        opts,
    };
    let (instances, gbuffer_end) = emit_instances(
        &binder,
        &bound,
        &geometry,
        preset,
        (opts.float_format, opts.fixed_shift, opts.float_shaders),
        &mut stats,
        opts.max_error,
    )?;
    let fields = raster::Fields::new(id_field(), gbuffer_end);
    // after the shaders' own memory check (E0601 from the code generator)
    if !scene.primitives.is_empty()
        && let Some(d) = raster_memory(&fields, preset, &scene.world_span)
    {
        return Err(vec![d]);
    }
    let imager = emit_imager(&binder, &bound, preset, &mut stats)?;
    validate_streams(&instances, imager.as_ref(), preset)?;
    Ok(Plan {
        scene,
        preset,
        instances,
        specs,
        fields,
        imager,
        stats,
        warnings,
    })
}

/// Every shader name the scene binds: its lights', its imager's, its
/// surfaces' (and `constant`, which a primitive without a surface gets).
fn shader_names(scene: &Scene) -> Vec<&str> {
    let mut names: Vec<&str> = scene
        .lights
        .iter()
        .map(|l| l.shader.name.as_str())
        .collect();
    names.extend(scene.imager.iter().map(|i| i.name.as_str()));
    for prim in &scene.primitives {
        names.push(
            scene
                .surface_of(prim)
                .map_or("constant", |s| s.name.as_str()),
        );
    }
    names.sort_unstable();
    names.dedup();
    names
}

/// A surface's binding: its shader's name, uniform values, and the lights that
/// illuminate it (indices into the scene's lights).
struct SurfaceBinding {
    name: String,
    args: UniformArgs,
    lights: Vec<usize>,
}

/// The scene's shader references bound: one entry per light and primitive
/// (`None` where binding failed), and the imager.
struct Bound {
    lights: Vec<Option<(String, UniformArgs)>>,
    imager: Option<(String, UniformArgs)>,
    surfaces: Vec<Option<SurfaceBinding>>,
    /// Each primitive's varying parameters.
    varying: Vec<Vec<VaryingParam>>,
}

/// Binds every light (once each), the imager (with its parameters as the scene
/// gives them) and every primitive's surface (`constant` when it has none); all
/// the binding errors, or the bindings.
fn bind_scene(binder: &mut Binder<'_>, scene: &Scene) -> Result<Bound, Vec<Diagnostic>> {
    let w2e = scene.camera.world_to_camera;
    let mut errors = Vec::new();
    let mut lights = Vec::new();
    for l in &scene.lights {
        let to_eye = w2e.mul(&l.light_to_world);
        match binder.bind(&l.shader, ShadingKind::Light, &to_eye) {
            Ok(args) => lights.push(Some((l.shader.name.clone(), args))),
            Err(d) => {
                errors.extend(d);
                lights.push(None);
            }
        }
    }
    let mut imager = None;
    if let Some(im) = &scene.imager {
        match binder.bind(im, ShadingKind::Image, &Matrix::IDENTITY) {
            Ok(args) => imager = Some((im.name.clone(), args)),
            Err(d) => errors.extend(d),
        }
    }
    let default_surface = ShaderRef {
        name: "constant".into(),
        name_span: scene.world_span.clone(),
        span: scene.world_span.clone(),
        params: Vec::new(),
    };
    let mut surfaces = Vec::new();
    let mut varying = Vec::new();
    for prim in &scene.primitives {
        let sref = scene.surface_of(prim).unwrap_or(&default_surface);
        let to_eye = w2e.mul(&prim.object_to_world);
        match binder.bind_surface(sref, &to_eye, prim) {
            Ok((args, vp)) => {
                surfaces.push(Some(SurfaceBinding {
                    name: sref.name.clone(),
                    args,
                    lights: prim.attributes.lights.iter().map(|l| l.0).collect(),
                }));
                varying.push(vp);
            }
            Err(d) => {
                errors.extend(d);
                surfaces.push(None);
                varying.push(Vec::new());
            }
        }
    }
    if errors.is_empty() {
        Ok(Bound {
            lights,
            imager,
            surfaces,
            varying,
        })
    } else {
        Err(errors)
    }
}

/// One surface instance to emit: its unit, values, lights, varying parameters
/// and G-buffer layout.
struct Planned<'b> {
    unit: &'b CompiledUnit,
    binding: &'b SurfaceBinding,
    varying: &'b [VaryingParam],
    layout: ContextLayout,
}

/// Emits one stream per surface instance, with its lights and its own G-buffer
/// layout: a first emission with every context group finds the groups its
/// stream touches; once every instance's part is known, the second emission
/// keeps its temporaries above the whole union, since an `en.save` writes its
/// flag in every pixel (another surface's G-buffer there included). The
/// instances, and where the G-buffer ends.
/// The camera, the prepared primitives and the regions, for deciding lights
/// per region on the host.
struct Geometry<'g> {
    cam: &'g pfman_scene::Camera,
    prepared: &'g [raster::Prepared],
    regions: &'g [([u32; 4], Vec<usize>)],
    opts: PlanOptions<'g>,
}

fn emit_instances(
    binder: &Binder<'_>,
    bound: &Bound,
    geometry: &Geometry<'_>,
    preset: &Preset,
    (float_format, fixed_shift, float_shaders): (FloatFmt, i32, &[String]),
    stats: &mut Stats,
    max_error: Option<f64>,
) -> Result<(Vec<Option<Instance>>, u32), Vec<Diagnostic>> {
    let lights_of = |lids: &[usize]| {
        let mut lights = Lights::default();
        for id in lids {
            if let Some(Some((lname, largs))) = bound.lights.get(*id)
                && let Some(lu) = binder.units.get(lname)
            {
                lights.lights.push((lu, largs.clone()));
            }
        }
        lights
    };
    let applies =
        |p: &Planned<'_>| float_shaders.is_empty() || float_shaders.contains(&p.binding.name);
    let emit_omitting = |p: &Planned<'_>, layout: &ContextLayout, omit: &[usize]| {
        let mut opts = EmitOptions {
            lights: lights_of(&p.binding.lights),
            omit_lights: omit.to_vec(),
            float_format: if applies(p) {
                float_format
            } else {
                FloatFmt::SINGLE
            },
            fixed_shift: if applies(p) { fixed_shift } else { 0 },
            max_error,
            ..EmitOptions::default()
        };
        p.unit
            .emit_with(&p.binding.args, layout, preset, &mut opts)
            .map_err(|d| vec![binder.diagnostic(&d)])
    };
    let emit = |p: &Planned<'_>, layout: &ContextLayout| emit_omitting(p, layout, &[]);
    // per primitive: the layout of the groups its stream touches
    let mut planned = Vec::new();
    let mut gbuffer_end = GBUFFER_BASE;
    for (binding, vp) in bound.surfaces.iter().zip(&bound.varying) {
        let Some(binding) = binding else {
            planned.push(None);
            continue;
        };
        let Some(unit) = binder.units.get(&binding.name) else {
            planned.push(None);
            continue;
        };
        let sig = unit.signature();
        let mut p = Planned {
            unit,
            binding,
            varying: vp,
            layout: instance_layout(sig, vp, &|_| true, &|_| true),
        };
        let probe = emit(&p, &p.layout)?;
        // `px_rc_ci` is read back; a light pass binds `illuminate` to the
        // surface position; every context parameter the shader declares is
        // bound (one it never reads costs memory, not raster work); a varying
        // parameter the stream never reads (its use folded away on the host
        // with a uniform `if` or loop) gets no field: the code generator
        // binds it to its default, which nothing reads either
        let wide = &p.layout;
        let every_field = !geometry.opts.cull_fields;
        let kept = |n: &str| {
            n == "px_rc_ci"
                || (n == "px_rc_p" && !binding.lights.is_empty())
                || sig.is_some_and(|s| s.params.iter().any(|p| p.is_rc && p.name == n))
                || wide
                    .fields
                    .get(n)
                    .is_some_and(|fs| touches(&probe.stream, fs, true))
        };
        let kept_param = |n: &str| {
            every_field
                || wide
                    .params
                    .get(n)
                    .is_some_and(|fs| touches(&probe.stream, fs, true))
        };
        let layout = instance_layout(sig, vp, &kept, &kept_param);
        gbuffer_end = gbuffer_end.max(layout.end());
        p.layout = layout;
        planned.push(Some(p));
    }
    let every_field = !geometry.opts.cull_fields;
    let mut instances = Vec::new();
    for (prim, p) in planned.into_iter().enumerate() {
        let Some(mut p) = p else {
            instances.push(None);
            continue;
        };
        let own_end = p.layout.end();
        if gbuffer_end > own_end {
            p.layout.reserved.push((
                own_end,
                gbuffer_end - own_end,
                "other surfaces' G-buffer".to_string(),
            ));
        }
        let e = emit(&p, &p.layout)?;
        stats.streams_emitted += 1;
        // lights the host can decide per region: one stream per outcome
        let mut variants: Vec<(Vec<usize>, Variant)> = Vec::new();
        let mut by_region = std::collections::HashMap::new();
        if !e.stats.cones.is_empty() && geometry.opts.cull_lights {
            for (r, (bounds, touching)) in geometry.regions.iter().enumerate() {
                let Some(pp) = touching
                    .iter()
                    .filter_map(|&i| geometry.prepared.get(i))
                    .find(|pp| pp.index == prim)
                else {
                    continue;
                };
                let misses = |c: &pfman_codegen::LightCone| {
                    cull::misses_region(c, geometry.cam, pp, *bounds, 0)
                };
                let mut out: Vec<usize> = e.stats.cones.iter().map(|c| c.light).collect();
                out.sort_unstable();
                out.dedup();
                // a light is left out when every cone of it misses
                out.retain(|l| e.stats.cones.iter().filter(|c| c.light == *l).all(misses));
                if out.is_empty() {
                    continue;
                }
                let v = match variants.iter().position(|(o, _)| *o == out) {
                    Some(v) => v,
                    None => {
                        let ve = emit_omitting(&p, &p.layout, &out)?;
                        stats.streams_emitted += 1;
                        stats.peak_bits = stats.peak_bits.max(ve.stats.peak_bits);
                        let target = target_of(&p, &ve.stream, every_field);
                        variants.push((
                            out.clone(),
                            Variant {
                                emitted: ve.stream,
                                light_code: ve.stats.light_code,
                                target,
                            },
                        ));
                        variants.len() - 1
                    }
                };
                by_region.insert(r, v);
                for l in &out {
                    let name = p
                        .binding
                        .lights
                        .get(*l)
                        .and_then(|id| bound.lights.get(*id))
                        .and_then(|b| b.as_ref())
                        .map_or_else(String::new, |(n, _)| n.clone());
                    stats.lights_not_emitted.push(crate::LightSkip {
                        region: r,
                        primitive: prim,
                        light: p.binding.lights.get(*l).copied().unwrap_or(*l),
                        shader: name,
                        reason: cull::CONE_MISSES.to_string(),
                    });
                }
            }
        }
        stats.light_runs += u64::from(e.stats.light_runs);
        stats.peak_bits = stats.peak_bits.max(e.stats.peak_bits);
        // the rasterizer writes the groups the stream reads
        let layout = &p.layout;
        let target = target_of(&p, &e.stream, every_field);
        let oi = layout
            .fields
            .get("px_rc_oi")
            .filter(|fs| touches(&e.stream, fs, true))
            .cloned()
            .unwrap_or_default();
        let variants: Vec<Variant> = variants.into_iter().map(|(_, v)| v).collect();
        if geometry.opts.cull_fields {
            not_rasterized(geometry, prim, &p, &target, &variants, &by_region, stats);
        }
        instances.push(Some(Instance {
            light_code: e.stats.light_code,
            emitted: e.stream,
            target,
            ci: layout.fields.get("px_rc_ci").cloned().unwrap_or_default(),
            oi,
            shader: p.binding.name.clone(),
            variants,
            by_region,
        }));
    }
    Ok((instances, gbuffer_end))
}

/// What the rasterizer writes for an instance whose stream is `stream`: the
/// context groups of its layout and the varying parameters that stream reads
/// (`every`: all of its layout's, for comparing).
fn target_of(p: &Planned<'_>, stream: &Stream, every: bool) -> raster::Target {
    let layout = &p.layout;
    let read = |fs: &&Vec<Field>| every || touches(stream, fs, false);
    let mut target = raster::Target::of(|n| layout.fields.get(n).filter(read).cloned());
    target.params = p
        .varying
        .iter()
        .map(|v| {
            (
                layout
                    .params
                    .get(&v.spec.name)
                    .filter(read)
                    .cloned()
                    .unwrap_or_default(),
                v.spec.unit,
            )
        })
        .collect();
    target
}

/// Records, per region primitive `prim` touches, each value the rasterizer
/// could write (the context groups it computes and the primitive's varying
/// parameters) that no stream run there reads, so is not rasterized.
fn not_rasterized(
    geometry: &Geometry<'_>,
    prim: usize,
    p: &Planned<'_>,
    target: &raster::Target,
    variants: &[Variant],
    by_region: &std::collections::HashMap<usize, usize>,
    stats: &mut Stats,
) {
    for (r, (_, touching)) in geometry.regions.iter().enumerate() {
        let touches_prim = touching
            .iter()
            .filter_map(|&i| geometry.prepared.get(i))
            .any(|pp| pp.index == prim);
        if !touches_prim {
            continue;
        }
        let t = by_region
            .get(&r)
            .and_then(|&v| variants.get(v))
            .map_or(target, |v| &v.target);
        let groups = [
            ("px_rc_p", t.p.is_some()),
            ("px_rc_n", t.n.is_some()),
            ("px_rc_i", t.i.is_some()),
            ("px_rc_s", t.s.is_some()),
            ("px_rc_t", t.t.is_some()),
            ("px_rc_cs", t.cs.is_some()),
            ("px_rc_os", t.os.is_some()),
        ];
        let params = p
            .varying
            .iter()
            .zip(&t.params)
            .map(|(v, (fs, _))| (v.spec.name.as_str(), !fs.is_empty()));
        for (field, written) in groups.into_iter().chain(params) {
            if !written {
                stats.fields_not_rasterized.push(crate::FieldSkip {
                    region: r,
                    primitive: prim,
                    field: field.to_string(),
                    shader: p.binding.name.clone(),
                    reason: format!("no reached shader reads `{field}`"),
                });
            }
        }
    }
}

/// The imager's one stream, emitted on the standard context (it runs in a
/// region of its own).
fn emit_imager(
    binder: &Binder<'_>,
    bound: &Bound,
    preset: &Preset,
    stats: &mut Stats,
) -> Result<Option<Stream>, Vec<Diagnostic>> {
    let Some((name, args)) = &bound.imager else {
        return Ok(None);
    };
    let Some(unit) = binder.units.get(name) else {
        return Ok(None);
    };
    let layout = ContextLayout::standard();
    let e = unit
        .emit_with(args, &layout, preset, &mut EmitOptions::default())
        .map_err(|d| vec![binder.diagnostic(&d)])?;
    stats.streams_emitted += 1;
    stats.peak_bits = stats.peak_bits.max(e.stats.peak_bits);
    Ok(Some(e.stream))
}

/// Every stream emitted is one the simulator accepts.
fn validate_streams(
    instances: &[Option<Instance>],
    imager: Option<&Stream>,
    preset: &Preset,
) -> Result<(), Vec<Diagnostic>> {
    for (k, inst) in instances.iter().enumerate() {
        let Some(inst) = inst else { continue };
        for stream in std::iter::once(&inst.emitted).chain(inst.variants.iter().map(|v| &v.emitted))
        {
            if let Err(es) = pfman_sim::validate(stream, preset) {
                return Err(rejected(&es, &format!("primitive {k}")));
            }
        }
    }
    if let Some(stream) = imager
        && let Err(es) = pfman_sim::validate(stream, preset)
    {
        return Err(rejected(&es, "the imager"));
    }
    Ok(())
}
