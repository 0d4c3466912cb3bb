//! `pfman-render`: the PixelFlow rendering pipeline. It owns turning a scene
//! (`pfman-scene`) into an image on the simulated array (`pfman-sim`), with the
//! shaders compiled by `pfman-codegen`, following the rules of
//! `docs/rendering.md` (the same ones the reference renderer `pfman-ref` follows).
//!
//! # Entry points
//! - `pfman_hir::sources::ShaderSources`: the shader sources a scene may name,
//!   searched in order (`ShaderSources::for_dirs(&scene.shader_dirs())`,
//!   `standard()`, `add`, `add_dir`), shared with the reference renderer.
//! - [`render`]`(scene, shaders, preset, files) -> Result<Frame, Vec<Diagnostic>>`:
//!   binds the scene's surfaces and lights to compiled units (only the shaders the
//!   scene names are compiled), cuts the image into regions of the preset's array
//!   size, and per region and sample rasterizes on the array (the G-buffer and
//!   z-buffer written by `lin`/`quad` streams, `raster.rs`), runs each shader
//!   instance present with the enable flags of its own pixels (selected on the
//!   array by a compare on the G-buffer's surface-id field and an `en.and`), and
//!   reads `px_rc_ci` back.
//! - [`coverage`]`(scene, preset)`: the primitive each pixel's first sample sees,
//!   from the same rasterization streams without shading.
//! - [`Frame`]: the RGB8 image and [`Stats`].
//! - [`shader_conflicts`]: a shader name two user files define (E0735) or one
//!   that shadows a standard shader (note N0736); `render` and `check_scene`
//!   report them.
//! - [`DIAGNOSTIC_CODES`]: the binding errors E0730–E0735 ([`codes`]); a G-buffer
//!   and raster scratch that do not fit pixel memory are E0601, the code
//!   generator's out-of-memory code.
//!
//! The stages, the raster streams, their fixed formats and error budget are
//! described in `docs/pipeline.md`. Spheres (with their z and angle cuts) and
//! polygons (triangle fans with the tie rule) are rasterized, with per-vertex
//! `Cs`, `Os`, `N`, `st`, `s`, `t` interpolated perspective-correctly by their
//! class. The G-buffer is a union keyed by surface id: after the 32-bit id
//! (bit 0), each surface instance has its own layout from [`GBUFFER_BASE`] —
//! the context groups its stream touches, in the formats its shader declares,
//! and its *varying parameters* (a primitive variable that varies over the
//! primitive and names a `varying` shader parameter, interpolated like the
//! context and read by the stream in place, `ContextLayout::params`). The
//! rasterizer writes only the groups the stream reads, converting with `cvt`
//! into fixed fields. A varying variable for a parameter the shader has
//! uniform is E0734.
//!
//! # Invariants
//! Nothing panics on a scene or a shader: every problem is a coded diagnostic.
//! Output is deterministic: two renders of one scene give identical bytes.

pub mod codes;
mod conflicts;
mod raster;

use std::collections::BTreeMap;
use std::time::Instant;

use rayon::prelude::*;

use pfman_codegen::{CompiledUnit, ContextLayout, EmitOptions, Lights, UniformArgs};
use pfman_diag::{Diagnostic, FileId, Files};
use pfman_hir::env::rc_param;
use pfman_hir::hir::{Attr, ShadingKind};
use pfman_hir::sources::ShaderSources;
use pfman_hir::{Database, Program, SourceFile};
use pfman_scene::{Matrix, Scene, ShaderRef};
use pfman_sim::{CmpOp, Field, FixedFmt, Imm, Instr, Operand, Preset, Region, RunOptions, Stream};

pub use codes::DIAGNOSTIC_CODES;
pub use conflicts::shader_conflicts;

/// What a render cost.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// The shading functions compiled, by name, in the order first bound.
    pub shaders_compiled: Vec<String>,
    /// Functions compiled in all (the shading functions and what they call).
    pub functions_compiled: usize,
    /// Their names, each once, in the order first compiled.
    pub functions: Vec<String>,
    /// Streams emitted (one per surface instance).
    pub streams_emitted: usize,
    /// Instructions issued to the array (every run of every stream), and by
    /// stage.
    pub instructions: u64,
    pub raster_instructions: u64,
    pub select_instructions: u64,
    pub shade_instructions: u64,
    pub imager_instructions: u64,
    /// Surface-instance runs: one per instance present in a region, per sample
    /// pass.
    pub shade_runs: u64,
    /// Shading instructions the host skipped (`skip.none`: no pixel of the
    /// region was enabled, e.g. a spotlight's cone missed it), and their cycles;
    /// not part of any stage's figures.
    pub skipped_instructions: u64,
    pub skipped_cycles: u64,
    /// Sample passes per pixel (`PixelSamples` x · y; 1 without it).
    pub samples: u32,
    /// Cycles spent by shading runs (surface code and the light code inlined
    /// into it).
    pub shade_cycles: u64,
    /// Cycles of the rasterization streams run on the array (per region and
    /// sample pass: the z-buffer's clear and every primitive touching the
    /// region; 0 for a region no primitive touches).
    pub raster_cycles: u64,
    /// Cycles spent selecting each instance's pixels (a compare on the surface id,
    /// an `en.and`) and clearing their `px_rc_ci`.
    pub select_cycles: u64,
    /// Light-shader bodies emitted into surface streams (0 without lights).
    pub light_runs: u64,
    /// The light stage: the instructions of the lights' own code (inlined into
    /// the surface streams by the light pass and `ambient()`) that ran, and their
    /// cycles (part of `shade_cycles`; instructions `skip.none` skipped are not
    /// counted). 0 without lights.
    pub light_instructions: u64,
    pub light_cycles: u64,
    /// Cycles of the imager stage (0 without an `Imager`), and the regions it
    /// ran on (every region: an imager sees the whole image).
    pub imager_cycles: u64,
    pub imager_runs: u64,
    /// Cycles of each region (raster + select + shade), row-major; 0 for a
    /// region no primitive touches.
    pub region_cycles: Vec<u64>,
    /// Regions cut from the image, and those shaded (touched by a primitive).
    pub regions: usize,
    pub regions_shaded: usize,
    /// Simulated frame time at the preset clock, in seconds (raster + select +
    /// shade cycles).
    pub simulated_seconds: f64,
    /// The highest pixel-memory bit any stream used, + 1 (shading streams and,
    /// when one ran, the rasterizer's scratch).
    pub peak_bits: u32,
    /// Host wall-clock time of the render, in seconds.
    pub host_seconds: f64,
    /// The preset's name and clock.
    pub preset: String,
    pub clock_hz: u64,
}

/// A rendered frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// RGB, 8 bits per channel, row-major from the top-left pixel.
    pub rgb8: Vec<u8>,
    /// RGB, 16 bits per channel, the same values quantized to 65,535 levels
    /// (`docs/rendering.md`'s exposure rule with 65,535 for 255).
    pub rgb16: Vec<u16>,
    /// What `printf` printed at [`RenderOptions::debug_pixel`], in run order:
    /// one line per `print` for each sample pass and stream that covered it.
    pub debug_trace: Vec<String>,
    pub stats: Stats,
}

/// How a render is run, beyond the scene and the machine.
#[derive(Clone, Default)]
pub struct RenderOptions {
    /// The pixel `(x, y)` (from the top-left) whose `printf` output is kept in
    /// [`Frame::debug_trace`]; `None`: `printf` is silent.
    pub debug_pixel: Option<(u32, u32)>,
    /// Called as regions finish, with `(regions done, regions in all)`, from the
    /// rendering threads; for a progress bar.
    pub progress: Option<std::sync::Arc<dyn Fn(usize, usize) + Send + Sync>>,
    /// Stop after binding, compiling and emitting ([`check_scene`]): no region
    /// runs and the frame is empty.
    pub bind_only: bool,
}

impl std::fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderOptions")
            .field("debug_pixel", &self.debug_pixel)
            .field("progress", &self.progress.is_some())
            .field("bind_only", &self.bind_only)
            .finish()
    }
}

/// Bits of the G-buffer's surface-id field (`u.fixed<32,0>` at bit 0: 0 = no
/// primitive, primitive index + 1 otherwise; a scene cannot hold 2³²
/// primitives in memory).
const SURFACE_ID_BITS: u32 = 32;
/// Where every surface instance's part of the G-buffer (the union keyed by
/// surface id) starts: after the surface id.
pub const GBUFFER_BASE: u32 = SURFACE_ID_BITS;

/// A layout with only the G-buffer's fixed part: the surface id, reserved.
fn header_layout() -> ContextLayout {
    let mut l = ContextLayout::default();
    l.reserved
        .push((0, SURFACE_ID_BITS, "surface id".to_string()));
    l
}

/// Places groups of fields `(is parameter, name, element format, elements)`
/// from [`GBUFFER_BASE`] the way the simulator runs fastest (`docs/performance.md`):
/// fields of 32 bits or more at multiples of 32, in order, then the narrower
/// ones first-fit into 32-bit words, so none straddles a word.
#[allow(clippy::type_complexity)]
fn place_fields(
    groups: &[(bool, String, pfman_codegen::value::Base, usize)],
) -> Vec<(bool, String, pfman_codegen::value::Base, Vec<Field>)> {
    let mut at = GBUFFER_BASE.div_ceil(32) * 32;
    let mut out: Vec<(bool, String, pfman_codegen::value::Base, Vec<Field>)> = groups
        .iter()
        .map(|(p, n, b, _)| (*p, n.clone(), *b, Vec::new()))
        .collect();
    for (g, (_, _, base, n)) in groups.iter().enumerate() {
        let w = base.width();
        if w >= 32 {
            for _ in 0..*n {
                out[g].3.push(Field::new(at, base.format()));
                at += w.div_ceil(32) * 32;
            }
        }
    }
    // open words: (start, bits used)
    let mut words: Vec<(u32, u32)> = Vec::new();
    for (g, (_, _, base, n)) in groups.iter().enumerate() {
        let w = base.width();
        if w >= 32 {
            continue;
        }
        for _ in 0..*n {
            let slot = match words.iter_mut().find(|(_, used)| used + w <= 32) {
                Some(word) => word,
                None => {
                    words.push((at, 0));
                    at += 32;
                    let last = words.len() - 1;
                    &mut words[last]
                }
            };
            out[g].3.push(Field::new(slot.0 + slot.1, base.format()));
            slot.1 += w;
        }
    }
    out
}

/// The surface-id field.
fn id_field() -> Field {
    Field::fixed(0, FixedFmt::u(SURFACE_ID_BITS, 0))
}

/// A surface instance: one primitive's surface shader with its bound values.
struct Instance {
    emitted: Stream,
    /// Where the rasterizer writes this instance's part of the G-buffer (its
    /// layout's context groups the stream reads, and its varying parameters).
    target: raster::Target,
    /// Its `px_rc_ci` fields (read back after it ran).
    ci: Vec<Field>,
    /// Its light-shader code: (first index, count) ranges of `emitted`.
    light_code: Vec<(usize, usize)>,
}

/// A varying parameter of one primitive's surface: what the rasterizer
/// interpolates, and the element format the shader declares.
struct VaryingParam {
    spec: raster::ParamSpec,
    base: pfman_codegen::value::Base,
}

/// Whether any instruction of `stream` reads a field overlapping `fs`
/// (`writes`: or writes one).
fn touches(stream: &Stream, fs: &[Field], writes: bool) -> bool {
    stream.instrs.iter().any(|i| {
        i.reads().iter().any(|r| fs.iter().any(|g| r.overlaps(g)))
            || (writes && i.dest().is_some_and(|d| fs.iter().any(|g| d.overlaps(g))))
    })
}

/// The G-buffer layout of one surface instance, from [`GBUFFER_BASE`]: each
/// context group `keep` accepts, in the element format the shader declares for
/// it (single when it does not declare it), then the varying parameters in
/// their declared formats; the surface id and match flag reserved.
fn instance_layout(
    sig: Option<&pfman_hir::env::FnSig>,
    varying: &[VaryingParam],
    keep: &dyn Fn(&str) -> bool,
) -> ContextLayout {
    let mut l = header_layout();
    let mut groups: Vec<(bool, String, pfman_codegen::value::Base, usize)> = Vec::new();
    for (name, n) in pfman_codegen::layout::STANDARD_FIELDS {
        if !keep(name) {
            continue;
        }
        let declared = sig
            .and_then(|s| s.params.iter().find(|p| p.is_rc && p.name == *name))
            .and_then(|p| pfman_codegen::value::base_of(p.ty.base))
            .unwrap_or(pfman_codegen::value::Base::Float);
        groups.push((false, (*name).to_string(), declared, *n as usize));
    }
    for v in varying {
        groups.push((true, v.spec.name.clone(), v.base, v.spec.count));
    }
    for (is_param, name, _, fs) in place_fields(&groups) {
        if is_param {
            l.params.insert(name, fs);
        } else {
            l.fields.insert(name, fs);
        }
    }
    l
}

/// Renders `scene` on the simulated array of `preset` with the shaders of
/// `shaders`. Shader files are added to `files` so diagnostics in them render.
pub fn render(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
) -> Result<Frame, Vec<Diagnostic>> {
    render_with(scene, shaders, preset, files, &RenderOptions::default())
}

/// What `pfman check scene.rib` reports beyond the scene's syntax: every
/// binding error (unknown shaders, undeclared parameters, values of the wrong
/// count, shaders of the wrong kind), the shaders' own errors, and whether each
/// instance's stream and the G-buffer fit `preset`'s pixel memory, without
/// rendering.
pub fn check_scene(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
) -> Vec<Diagnostic> {
    let options = RenderOptions {
        bind_only: true,
        ..RenderOptions::default()
    };
    // two user files defining a shader the scene names: nothing else is sure
    let mut found = shader_conflicts(scene, shaders, files);
    if found.iter().any(Diagnostic::is_error) {
        return found;
    }
    found.extend(
        render_with(scene, shaders, preset, files, &options)
            .err()
            .unwrap_or_default(),
    );
    found
}

/// [`render`] with options: a debug pixel whose `printf` output is kept, a
/// progress callback.
pub fn render_with(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
    options: &RenderOptions,
) -> Result<Frame, Vec<Diagnostic>> {
    let started = Instant::now();
    let ambiguous: Vec<Diagnostic> = shader_conflicts(scene, shaders, files)
        .into_iter()
        .filter(Diagnostic::is_error)
        .collect();
    if !ambiguous.is_empty() {
        return Err(ambiguous);
    }
    let mut stats = Stats {
        preset: preset.name.clone(),
        clock_hz: preset.clock_hz,
        ..Stats::default()
    };
    let db = Database::new();
    let sources: Vec<SourceFile> = shaders.source_files(&db);
    let program = Program::new(&db, sources.clone());
    let mut binder = Binder {
        db: &db,
        program,
        sources: &sources,
        shaders,
        files,
        ids: Vec::new(),
        units: BTreeMap::new(),
        locs: BTreeMap::new(),
        defaults: BTreeMap::new(),
        stats: &mut stats,
    };
    let w2e = scene.camera.world_to_camera;

    // lights, bound once each
    let mut light_args: Vec<Option<(String, UniformArgs)>> = Vec::new();
    let mut errors = Vec::new();
    for l in &scene.lights {
        let to_eye = w2e.mul(&l.light_to_world);
        match binder.bind(&l.shader, ShadingKind::Light, &to_eye) {
            Ok(args) => light_args.push(Some((l.shader.name.clone(), args))),
            Err(d) => {
                errors.extend(d);
                light_args.push(None);
            }
        }
    }
    // the imager, with its parameters as the scene gives them
    let mut imager_args = None;
    if let Some(im) = &scene.imager {
        match binder.bind(im, ShadingKind::Image, &Matrix::IDENTITY) {
            Ok(args) => imager_args = Some((im.name.clone(), args)),
            Err(d) => errors.extend(d),
        }
    }
    // surfaces
    let default_surface = ShaderRef {
        name: "constant".into(),
        name_span: scene.world_span.clone(),
        span: scene.world_span.clone(),
        params: Vec::new(),
    };
    let mut surface_args: Vec<Option<(String, UniformArgs, Vec<usize>)>> = Vec::new();
    let mut varying: Vec<Vec<VaryingParam>> = Vec::new();
    for prim in &scene.primitives {
        let sref = scene.surface_of(prim).unwrap_or(&default_surface);
        let to_eye = w2e.mul(&prim.object_to_world);
        match binder.bind_surface(sref, &to_eye, prim) {
            Ok((args, vp)) => {
                surface_args.push(Some((
                    sref.name.clone(),
                    args,
                    prim.attributes.lights.iter().map(|l| l.0).collect(),
                )));
                varying.push(vp);
            }
            Err(d) => {
                errors.extend(d);
                surface_args.push(None);
                varying.push(Vec::new());
            }
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    // emit one stream per surface instance, with its lights and its own
    // G-buffer layout: a first emission with every context group finds the
    // groups its stream touches; once every instance's part is known, the
    // second emission keeps its temporaries above the whole union, since an
    // `en.save` writes its flag in every pixel (another surface's G-buffer
    // there included)
    let lights_of = |lids: &[usize]| {
        let mut lights = Lights::default();
        for id in lids {
            if let Some(Some((lname, largs))) = light_args.get(*id)
                && let Some(lu) = binder.units.get(lname)
            {
                lights.lights.push((lu, largs.clone()));
            }
        }
        lights
    };
    #[allow(clippy::result_large_err)] // one diagnostic per emission, on the error path
    let emit = |unit: &CompiledUnit, args: &UniformArgs, lids: &[usize], layout: &ContextLayout| {
        let mut opts = EmitOptions {
            lights: lights_of(lids),
            ..EmitOptions::default()
        };
        unit.emit_with(args, layout, preset, &mut opts)
    };
    let fail = |d: pfman_hir::checks::FileDiagnostic| {
        let ids = &binder.ids;
        let id_of = |f: SourceFile| ids.iter().find(|x| x.0 == f).map(|x| x.1);
        vec![d.to_diagnostic(&db, &id_of)]
    };
    // per primitive: its unit, values, lights, varying parameters and layout
    let mut planned = Vec::new();
    let mut gbuffer_end = GBUFFER_BASE;
    for (sa, vp) in surface_args.iter().zip(&varying) {
        let Some((name, args, lids)) = sa else {
            planned.push(None);
            continue;
        };
        let Some(unit) = binder.units.get(name) else {
            planned.push(None);
            continue;
        };
        let sig = unit.signature();
        let wide = instance_layout(sig, vp, &|_| true);
        let probe = emit(unit, args, lids, &wide).map_err(fail)?;
        // `px_rc_ci` is read back; a light pass binds `illuminate` to the
        // surface position; every context parameter the shader declares is
        // bound (one it never reads costs memory, not raster work)
        let kept = |n: &str| {
            n == "px_rc_ci"
                || (n == "px_rc_p" && !lids.is_empty())
                || sig.is_some_and(|s| s.params.iter().any(|p| p.is_rc && p.name == n))
                || wide
                    .fields
                    .get(n)
                    .is_some_and(|fs| touches(&probe.stream, fs, true))
        };
        let layout = instance_layout(sig, vp, &kept);
        gbuffer_end = gbuffer_end.max(layout.end());
        planned.push(Some((unit, args, lids, vp, layout)));
    }
    let mut instances: Vec<Option<Instance>> = Vec::new();
    for plan in planned {
        let Some((unit, args, lids, vp, mut layout)) = plan else {
            instances.push(None);
            continue;
        };
        let own_end = layout.end();
        if gbuffer_end > own_end {
            layout.reserved.push((
                own_end,
                gbuffer_end - own_end,
                "other surfaces' G-buffer".to_string(),
            ));
        }
        let e = emit(unit, args, lids, &layout).map_err(fail)?;
        binder.stats.streams_emitted += 1;
        binder.stats.light_runs += u64::from(e.stats.light_runs);
        binder.stats.peak_bits = binder.stats.peak_bits.max(e.stats.peak_bits);
        // the rasterizer writes the groups the stream reads
        let mut target = raster::Target::of(|n| {
            layout
                .fields
                .get(n)
                .filter(|fs| touches(&e.stream, fs, false))
                .cloned()
        });
        target.params = vp
            .iter()
            .map(|v| {
                (
                    layout.params.get(&v.spec.name).cloned().unwrap_or_default(),
                    v.spec.unit,
                )
            })
            .collect();
        instances.push(Some(Instance {
            light_code: e.stats.light_code,
            emitted: e.stream,
            target,
            ci: layout.fields.get("px_rc_ci").cloned().unwrap_or_default(),
        }));
    }
    let fields = raster::Fields::new(id_field(), gbuffer_end);

    // after the shaders' own memory check (E0601 from the code generator)
    if !scene.primitives.is_empty()
        && let Some(d) = raster_memory(&fields, preset, &scene.world_span)
    {
        return Err(vec![d]);
    }

    // the imager's one stream: it runs once per region, on every pixel
    let mut imager = None;
    if let Some((name, args)) = &imager_args
        && let Some(unit) = binder.units.get(name)
    {
        // the imager runs in a region of its own, on the standard context
        let layout = ContextLayout::standard();
        match unit.emit_with(args, &layout, preset, &mut EmitOptions::default()) {
            Ok(e) => {
                binder.stats.streams_emitted += 1;
                binder.stats.peak_bits = binder.stats.peak_bits.max(e.stats.peak_bits);
                imager = Some(e.stream);
            }
            Err(d) => {
                let ids = &binder.ids;
                let id_of = |f: SourceFile| ids.iter().find(|x| x.0 == f).map(|x| x.1);
                return Err(vec![d.to_diagnostic(&db, &id_of)]);
            }
        }
    }
    if options.bind_only {
        // `check_scene`: everything is bound, compiled and emitted, and every
        // stream is one the simulator accepts; nothing runs
        for (k, inst) in instances.iter().enumerate() {
            if let Some(inst) = inst
                && let Err(es) = pfman_sim::validate(&inst.emitted, preset)
            {
                return Err(rejected(&es, &format!("primitive {k}")));
            }
        }
        if let Some(stream) = &imager
            && let Err(es) = pfman_sim::validate(stream, preset)
        {
            return Err(rejected(&es, "the imager"));
        }
        stats.host_seconds = started.elapsed().as_secs_f64();
        return Ok(Frame {
            width: 0,
            height: 0,
            rgb8: Vec::new(),
            rgb16: Vec::new(),
            debug_trace: Vec::new(),
            stats,
        });
    }

    let specs: Vec<Vec<raster::ParamSpec>> = varying
        .iter()
        .map(|vp| vp.iter().map(|v| v.spec.clone()).collect())
        .collect();
    let prepared = raster::prepare(scene, &specs);
    let imager_layout = ContextLayout::standard();
    let cam = &scene.camera;
    let (w, h) = (cam.width, cam.height);
    let [sx, sy] = cam.pixel_samples;
    let (sx, sy) = (sx.max(1), sy.max(1));
    stats.samples = sx * sy;
    let mut sums = vec![[0.0f64; 3]; (w as usize) * (h as usize)];
    let (cols, rows) = (preset.cols.max(1), preset.rows.max(1));
    // the regions, row-major, with the primitives each may see
    let mut regions = Vec::new();
    let mut y0 = 0;
    while y0 < h {
        let mut x0 = 0;
        while x0 < w {
            let bounds = [x0, y0, (x0 + cols).min(w), (y0 + rows).min(h)];
            regions.push((bounds, raster::touching(&prepared, bounds)));
            x0 += cols;
        }
        y0 += rows;
    }
    // regions are independent: shade them in parallel, merge in region order
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = regions.len();
    let results: Vec<RegionResult> = regions
        .par_iter()
        .map(|(bounds, touching)| {
            let [x0, y0, x1, y1] = *bounds;
            let mut local = Stats::default();
            let mut trace = Vec::new();
            let mut part = vec![[0.0f64; 3]; ((x1 - x0) * (y1 - y0)) as usize];
            let mut cover = vec![0u32; part.len()];
            let debug = options
                .debug_pixel
                .filter(|&(x, y)| (x0..x1).contains(&x) && (y0..y1).contains(&y));
            if !touching.is_empty() {
                let ctx = ShadeCtx {
                    preset,
                    fields: &fields,
                    prepared: &prepared,
                    instances: &instances,
                    cam,
                    samples: (sx, sy),
                    bounds: *bounds,
                    debug,
                };
                shade_region(
                    &ctx, touching, &mut part, &mut cover, &mut local, &mut trace,
                )?;
            }
            // the box filter, then the imager on the filtered pixels
            let per = f64::from(sx * sy);
            for v in part.iter_mut().flatten() {
                *v /= per;
            }
            if let Some(stream) = &imager {
                let job = ImageJob {
                    preset,
                    layout: &imager_layout,
                    stream,
                    bounds: *bounds,
                    samples: sx * sy,
                    debug,
                };
                image_region(&job, &mut part, &cover, &mut local, &mut trace)?;
            }
            let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if let Some(p) = &options.progress {
                p(n, total);
            }
            Ok((part, local, trace))
        })
        .collect();
    let mut debug_trace = Vec::new();
    for ((bounds, touching), result) in regions.iter().zip(results) {
        let (part, local, trace) = result?;
        debug_trace.extend(trace);
        let [x0, y0, x1, _] = *bounds;
        stats.regions += 1;
        if !touching.is_empty() {
            stats.regions_shaded += 1;
        }
        stats.instructions += local.instructions;
        stats.raster_instructions += local.raster_instructions;
        stats.select_instructions += local.select_instructions;
        stats.shade_instructions += local.shade_instructions;
        stats.imager_instructions += local.imager_instructions;
        stats.shade_runs += local.shade_runs;
        stats.skipped_instructions += local.skipped_instructions;
        stats.skipped_cycles += local.skipped_cycles;
        stats.raster_cycles += local.raster_cycles;
        if local.raster_cycles > 0 {
            stats.peak_bits = stats.peak_bits.max(fields.end);
        }
        stats.select_cycles += local.select_cycles;
        stats.shade_cycles += local.shade_cycles;
        stats.light_instructions += local.light_instructions;
        stats.light_cycles += local.light_cycles;
        stats.imager_cycles += local.imager_cycles;
        stats.imager_runs += local.imager_runs;
        stats.region_cycles.push(
            local.raster_cycles + local.select_cycles + local.shade_cycles + local.imager_cycles,
        );
        let rw = (x1 - x0) as usize;
        for (k, v) in part.iter().enumerate() {
            let (col, row) = (k % rw.max(1), k / rw.max(1));
            let idx = (y0 as usize + row) * (w as usize) + x0 as usize + col;
            if let Some(sum) = sums.get_mut(idx) {
                *sum = *v;
            }
        }
    }
    let mut rgb8 = Vec::with_capacity(sums.len() * 3);
    let mut rgb16 = Vec::with_capacity(sums.len() * 3);
    for s in &sums {
        for c in s {
            rgb8.push(quantize(*c, cam.exposure, 255.0) as u8);
            rgb16.push(quantize(*c, cam.exposure, 65535.0) as u16);
        }
    }
    stats.simulated_seconds =
        (stats.raster_cycles + stats.select_cycles + stats.shade_cycles + stats.imager_cycles)
            as f64
            / preset.clock_hz.max(1) as f64;
    stats.host_seconds = started.elapsed().as_secs_f64();
    Ok(Frame {
        width: w,
        height: h,
        rgb8,
        rgb16,
        debug_trace,
        stats,
    })
}

/// A channel's stored value: `(gain·c)^(1/gamma)` clamped to [0, 1], times
/// `max` (255 or 65,535), rounded half away from zero; negative and NaN count
/// as 0.
fn quantize(c: f64, e: pfman_scene::Exposure, max: f64) -> f64 {
    let c = if c.is_nan() || c < 0.0 { 0.0 } else { c };
    let v = (e.gain * c).powf(1.0 / e.gamma).clamp(0.0, 1.0) * max;
    v.round().clamp(0.0, max)
}

/// One region's pixel sums (row-major within the region), figures, and the
/// debug pixel's trace.
type RegionResult = Result<(Vec<[f64; 3]>, Stats, Vec<String>), Vec<Diagnostic>>;

struct ShadeCtx<'a> {
    preset: &'a Preset,
    fields: &'a raster::Fields,
    prepared: &'a [raster::Prepared],
    instances: &'a [Option<Instance>],
    cam: &'a pfman_scene::Camera,
    samples: (u32, u32),
    bounds: [u32; 4],
    /// The debug pixel, when it is in this region.
    debug: Option<(u32, u32)>,
}

/// Out of pixel memory (E0601, the code generator's code for the same
/// condition) when the G-buffer and the rasterizer's scratch do not fit.
fn raster_memory(f: &raster::Fields, preset: &Preset, at: &pfman_diag::Span) -> Option<Diagnostic> {
    (f.end > preset.mem_bits).then(|| {
        Diagnostic::error(
            pfman_codegen::E_MEMORY,
            format!(
                "rasterizing needs {} bits of pixel memory (the G-buffer and the rasterizer's z-buffer and temporaries); the `{}` preset has {}",
                f.end, preset.name, preset.mem_bits
            ),
        )
        .at_with(at.clone(), "the primitives of this world")
        .with_help("render on a machine with more pixel memory (`--set mem_bits=N`)")
    })
}

/// The emitter of one region: its PEs' largest screen coordinates bound the
/// coefficients of its `lin`/`quad` instructions.
fn emitter<'a>(
    fields: &'a raster::Fields,
    preset: &Preset,
    cam: &pfman_scene::Camera,
    x0: u32,
    y0: u32,
) -> raster::Emitter<'a> {
    let far = |o: u32, n: u32| {
        f64::from(o)
            .abs()
            .max(f64::from(o) + f64::from(n.max(1) - 1))
    };
    raster::Emitter {
        f: fields,
        mx: far(x0, preset.cols),
        my: far(y0, preset.rows),
        persp: matches!(cam.projection, pfman_scene::Projection::Perspective { .. }),
    }
}

/// One sample pass of rasterization on the array: the z-buffer and surface ids
/// cleared, then each primitive of `touching` (indices into `prepared`) in scene
/// order, writing its instance's G-buffer fields (`target(primitive)`).
#[allow(clippy::too_many_arguments)]
fn raster_pass<'t>(
    em: &raster::Emitter<'_>,
    region: &mut Region,
    prepared: &[raster::Prepared],
    touching: &[usize],
    cam: &pfman_scene::Camera,
    off: (f64, f64),
    target: &dyn Fn(usize) -> Option<&'t raster::Target>,
    stats: &mut Stats,
) -> Result<(), Vec<Diagnostic>> {
    let none = raster::Target::default();
    let mut instrs = em.f.init();
    for p in touching.iter().filter_map(|&k| prepared.get(k)) {
        instrs.extend(em.primitive(p, cam, off, target(p.index).unwrap_or(&none)));
    }
    let report = pfman_sim::run(&Stream::new(instrs), region, &RunOptions::default())
        .map_err(|es| rejected(&es, "the rasterizer"))?;
    stats.instructions += report.instructions;
    stats.raster_instructions += report.instructions;
    stats.raster_cycles += report.cycles;
    Ok(())
}

/// The primitive each pixel's first sample sees, rasterized on the simulated
/// array of `preset` (row-major from the top-left pixel; `None` where no
/// primitive is): the coverage and depth test of [`render`] without shading.
pub fn coverage(scene: &Scene, preset: &Preset) -> Result<Vec<Option<usize>>, Vec<Diagnostic>> {
    let fields = raster::Fields::new(id_field(), GBUFFER_BASE);
    if !scene.primitives.is_empty()
        && let Some(d) = raster_memory(&fields, preset, &scene.world_span)
    {
        return Err(vec![d]);
    }
    let prepared = raster::prepare(scene, &[]);
    let cam = &scene.camera;
    let [sx, sy] = cam.pixel_samples;
    let off = (0.5 / f64::from(sx.max(1)), 0.5 / f64::from(sy.max(1)));
    let (w, h) = (cam.width, cam.height);
    let (cols, rows) = (preset.cols.max(1), preset.rows.max(1));
    let mut out = vec![None; (w as usize) * (h as usize)];
    let mut stats = Stats::default();
    for y0 in (0..h).step_by(rows as usize) {
        for x0 in (0..w).step_by(cols as usize) {
            let bounds = [x0, y0, (x0 + cols).min(w), (y0 + rows).min(h)];
            let touching = raster::touching(&prepared, bounds);
            if touching.is_empty() {
                continue;
            }
            let mut region = Region::new(preset, (i64::from(x0), i64::from(y0)));
            let em = emitter(&fields, preset, cam, x0, y0);
            let none = |_| None;
            raster_pass(
                &em,
                &mut region,
                &prepared,
                &touching,
                cam,
                off,
                &none,
                &mut stats,
            )?;
            for py in y0..bounds[3] {
                for px in x0..bounds[2] {
                    let Some(pe) = region.pe_index(px - x0, py - y0) else {
                        continue;
                    };
                    let id = region.read(pe, fields.id) as usize;
                    if let Some(slot) = out.get_mut(py as usize * w as usize + px as usize) {
                        *slot = id.checked_sub(1);
                    }
                }
            }
        }
    }
    Ok(out)
}

fn shade_region(
    c: &ShadeCtx<'_>,
    touching: &[usize],
    sums: &mut [[f64; 3]],
    cover: &mut [u32],
    stats: &mut Stats,
    trace: &mut Vec<String>,
) -> Result<(), Vec<Diagnostic>> {
    let [x0, y0, x1, y1] = c.bounds;
    let (sx, sy) = c.samples;
    // `sums` holds this region's pixels, row-major
    let width = (x1 - x0) as usize;
    let id_field = c.fields.id;
    // the selection's compare goes into the rasterizer's scratch (dead by now)
    let match_field = c.fields.match_flag();
    let mut region = Region::new(c.preset, (i64::from(x0), i64::from(y0)));
    let shade_opts = RunOptions {
        debug_pe: c.debug.and_then(|(x, y)| region.pe_index(x - x0, y - y0)),
    };
    let em = emitter(c.fields, c.preset, c.cam, x0, y0);
    let target = |prim: usize| {
        c.instances
            .get(prim)
            .and_then(Option::as_ref)
            .map(|i| &i.target)
    };
    for b in 0..sy {
        for a in 0..sx {
            // rasterize on the array: the G-buffer of this sample pass
            let off = (
                (f64::from(a) + 0.5) / f64::from(sx),
                (f64::from(b) + 0.5) / f64::from(sy),
            );
            raster_pass(
                &em,
                &mut region,
                c.prepared,
                touching,
                c.cam,
                off,
                &target,
                stats,
            )?;
            // the surface id of each PE of the image (None: no primitive), read back
            let mut ids: Vec<Option<usize>> = vec![None; region.pes()];
            for py in y0..y1 {
                for px in x0..x1 {
                    if let Some(pe) = region.pe_index(px - x0, py - y0)
                        && let Some(slot) = ids.get_mut(pe)
                    {
                        *slot = (region.read(pe, id_field) as usize).checked_sub(1);
                    }
                }
            }
            // each surface instance present, on its own pixels
            let mut present: Vec<usize> = ids.iter().flatten().copied().collect();
            present.sort_unstable();
            present.dedup();
            for prim in present {
                let Some(Some(inst)) = c.instances.get(prim) else {
                    continue;
                };
                // select the instance's pixels on the array: en.all; eq match,
                // id, #k; en.and match; then clear px_rc_ci where enabled
                let mut select = vec![
                    Instr::EnAll,
                    Instr::Cmp {
                        op: CmpOp::Eq,
                        d: match_field,
                        a: Operand::Field(id_field),
                        b: Operand::Imm(Imm::int(prim as i64 + 1)),
                    },
                    Instr::EnAnd { f: match_field },
                ];
                let ci = &inst.ci;
                for f in ci {
                    select.push(Instr::Mov {
                        d: *f,
                        a: Operand::Imm(Imm::real(0.0)),
                    });
                }
                let who = format!("primitive {prim}");
                let sel = pfman_sim::run(&Stream::new(select), &mut region, &RunOptions::default())
                    .map_err(|es| rejected(&es, &who))?;
                stats.instructions += sel.instructions;
                stats.select_instructions += sel.instructions;
                stats.select_cycles += sel.cycles;
                let report = pfman_sim::run(&inst.emitted, &mut region, &shade_opts)
                    .map_err(|es| rejected(&es, &who))?;
                if !report.trace.is_empty() {
                    let tag = if sx * sy > 1 {
                        format!("[sample {}] ", b * sx + a)
                    } else {
                        String::new()
                    };
                    trace.extend(report.trace.iter().map(|t| format!("{tag}{}", printed(t))));
                }
                stats.instructions += report.instructions;
                stats.shade_instructions += report.instructions;
                stats.shade_cycles += report.cycles;
                stats.shade_runs += 1;
                stats.skipped_instructions += report.skipped;
                stats.skipped_cycles += report.skipped_cycles;
                for &(first, n) in &inst.light_code {
                    for (i, instr) in inst.emitted.instrs.iter().enumerate().skip(first).take(n) {
                        if report.ran(i) {
                            stats.light_instructions += 1;
                            stats.light_cycles += pfman_sim::cost(instr, region.preset());
                        }
                    }
                }
                for (pe, id) in ids.iter().enumerate() {
                    if *id != Some(prim) {
                        continue;
                    }
                    let (col, row) = region.pe_col_row(pe);
                    let idx = row as usize * width + col as usize;
                    if let Some(n) = cover.get_mut(idx) {
                        *n += 1;
                    }
                    if let Some(sum) = sums.get_mut(idx) {
                        for (k, f) in ci.iter().enumerate().take(3) {
                            let v = pfman_sim::num::to_f64(region.read(pe, *f), f.fmt);
                            if let Some(s) = sum.get_mut(k) {
                                *s += v;
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

/// What a `print` printed, from its simulator trace line: without the
/// `[index] pe(x,y) ` prefix (the caller knows the pixel) or a final newline.
fn printed(trace: &str) -> &str {
    trace
        .split_once(") ")
        .map_or(trace, |(_, r)| r)
        .trim_end_matches('\n')
}

/// What the imager stage of one region needs.
struct ImageJob<'a> {
    preset: &'a Preset,
    layout: &'a ContextLayout,
    stream: &'a Stream,
    bounds: [u32; 4],
    /// Sample passes per pixel (coverage is `hits / samples`).
    samples: u32,
    debug: Option<(u32, u32)>,
}

/// The imager stage of one region (`docs/pipeline.md`): the box-filtered colors
/// (`colors`, row-major in the region) go into the array's `px_rc_ci`, the
/// coverage into `px_rc_oi`, each pixel's raster center into `px_rc_p`; the
/// imager's stream runs on every pixel, and `px_rc_ci` is read back as the
/// pixel's color.
fn image_region(
    job: &ImageJob<'_>,
    colors: &mut [[f64; 3]],
    cover: &[u32],
    stats: &mut Stats,
    trace: &mut Vec<String>,
) -> Result<(), Vec<Diagnostic>> {
    let [x0, y0, x1, y1] = job.bounds;
    let width = (x1 - x0) as usize;
    let field = |name: &str| job.layout.fields.get(name).cloned().unwrap_or_default();
    let (ci, oi, p) = (field("px_rc_ci"), field("px_rc_oi"), field("px_rc_p"));
    let mut region = Region::new(job.preset, (i64::from(x0), i64::from(y0)));
    let single = |v: f64| u64::from((v as f32).to_bits());
    for py in y0..y1 {
        for px in x0..x1 {
            let Some(pe) = region.pe_index(px - x0, py - y0) else {
                continue;
            };
            let idx = (py - y0) as usize * width + (px - x0) as usize;
            let color = colors.get(idx).copied().unwrap_or_default();
            let alpha = f64::from(cover.get(idx).copied().unwrap_or(0)) / f64::from(job.samples);
            for (f, v) in ci.iter().zip(color) {
                region.write(pe, *f, single(v));
            }
            for f in &oi {
                region.write(pe, *f, single(alpha));
            }
            let center = [f64::from(px) + 0.5, f64::from(py) + 0.5, 0.0];
            for (f, v) in p.iter().zip(center) {
                region.write(pe, *f, single(v));
            }
        }
    }
    let opts = RunOptions {
        debug_pe: job.debug.and_then(|(x, y)| region.pe_index(x - x0, y - y0)),
    };
    let mut stream = Stream::new(vec![Instr::EnAll]);
    stream.instrs.extend(job.stream.instrs.iter().cloned());
    let report = pfman_sim::run(&stream, &mut region, &opts)
        .map_err(|es| rejected(&es, "the imager (after its leading en.all)"))?;
    stats.instructions += report.instructions;
    stats.imager_instructions += report.instructions;
    stats.imager_cycles += report.cycles;
    stats.imager_runs += 1;
    trace.extend(
        report
            .trace
            .iter()
            .map(|t| format!("[imager] {}", printed(t))),
    );
    for py in y0..y1 {
        for px in x0..x1 {
            let Some(pe) = region.pe_index(px - x0, py - y0) else {
                continue;
            };
            let idx = (py - y0) as usize * width + (px - x0) as usize;
            if let Some(c) = colors.get_mut(idx) {
                for (k, f) in ci.iter().enumerate().take(3) {
                    c[k] = pfman_sim::num::to_f64(region.read(pe, *f), f.fmt);
                }
            }
        }
    }
    Ok(())
}

/// The diagnostics of a stream the simulator rejected (a pipeline or code
/// generator bug), with the simulator's own codes.
fn rejected(es: &[pfman_sim::StreamError], who: &str) -> Vec<Diagnostic> {
    es.iter()
        .map(|e| {
            Diagnostic::error(
                e.code,
                format!(
                    "the simulator rejected a stream for {who} at instruction {}: {}",
                    e.index, e.message
                ),
            )
            .with_help("this is a pipeline or code generator bug: please report it with the scene")
        })
        .collect()
}

/// Finds, compiles and binds shaders; keeps each unit compiled once.
struct Binder<'a> {
    db: &'a Database,
    program: Program,
    sources: &'a [SourceFile],
    shaders: &'a ShaderSources,
    files: &'a mut Files,
    ids: Vec<(SourceFile, FileId)>,
    units: BTreeMap<String, CompiledUnit>,
    /// Where each unit's shading function is: (file, item index).
    locs: BTreeMap<String, (SourceFile, u32)>,
    /// Each unit's parameter defaults by name (folded constants, flattened).
    defaults: BTreeMap<String, BTreeMap<String, Vec<f64>>>,
    stats: &'a mut Stats,
}

/// "a" or "an" before a shader kind's name.
fn article(kind: ShadingKind) -> &'static str {
    if kind.as_str().starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    }
}

/// A folded constant's numbers, row-major.
fn flatten(v: &pfman_hir::consteval::ConstVal, out: &mut Vec<f64>) -> Option<()> {
    match v {
        pfman_hir::consteval::ConstVal::Array(items) => {
            for i in items {
                flatten(i, out)?;
            }
        }
        leaf => out.push(f64::from(leaf.as_f32()?)),
    }
    Some(())
}

/// The defaults of function `index` of `file` that fold to constants.
fn defaults_of(db: &Database, file: SourceFile, index: u32) -> BTreeMap<String, Vec<f64>> {
    let env = pfman_hir::queries::file_env(db, file);
    let mut out = BTreeMap::new();
    if let Some(pfman_hir::item_tree::Item::Function(fi)) = pfman_hir::queries::item_tree(db, file)
        .items
        .get(index as usize)
    {
        for p in &fi.params {
            let Some(d) = &p.default else { continue };
            let Ok(v) = pfman_hir::consteval::eval(d, &|n| env.const_value(n)) else {
                continue;
            };
            let mut nums = Vec::new();
            if flatten(&v, &mut nums).is_some() {
                out.insert(p.name.clone(), nums);
            }
        }
    }
    out
}

impl Binder<'_> {
    /// A note naming the searched files with syntax errors: a shader whose header
    /// does not parse is not found by name, and the user should hear why.
    fn unparsable_note(&self) -> Option<String> {
        let broken: Vec<String> = self
            .sources
            .iter()
            .zip(&self.shaders.sources)
            .filter(|(f, _)| !pfman_hir::queries::parse(self.db, **f).errors().is_empty())
            .map(|(_, (p, _))| p.clone())
            .collect();
        (!broken.is_empty()).then(|| {
            format!(
                "{} searched {} syntax errors, so a shader in {} may not be recognized: {} (run `pfman check` on {})",
                if broken.len() == 1 { "a file" } else { "files" },
                if broken.len() == 1 { "has" } else { "have" },
                if broken.len() == 1 { "it" } else { "them" },
                broken.join(", "),
                if broken.len() == 1 { "it" } else { "them" },
            )
        })
    }

    fn unit(
        &mut self,
        sref: &ShaderRef,
        kind: ShadingKind,
    ) -> Result<&CompiledUnit, Vec<Diagnostic>> {
        if !self.units.contains_key(&sref.name) {
            let found = self.sources.iter().find_map(|&f| {
                pfman_codegen::find_function(self.db, f, &sref.name).map(|i| (f, i))
            });
            let Some((file, index)) = found else {
                let mut d = Diagnostic::error(
                        codes::UNKNOWN_SHADER,
                        format!(
                            "no {} shader named `{}`: looked in {}",
                            kind.as_str(),
                            sref.name,
                            if self.shaders.places.is_empty() {
                                "no files".to_string()
                            } else {
                                self.shaders.places.join(", ")
                            }
                        ),
                    )
                    .at_with(sref.name_span.clone(), "named here")
                    .with_help("put the shader's .pf file in a folder of the scene's shader search path (Option \"searchpath\" \"shader\")");
                if let Some(note) = self.unparsable_note() {
                    d = d.with_note(note);
                }
                return Err(vec![d]);
            };
            for (&sf, (p, t)) in self.sources.iter().zip(&self.shaders.sources) {
                if !self.ids.iter().any(|x| x.0 == sf) {
                    let id = self.files.add(p.clone(), t.clone());
                    self.ids.push((sf, id));
                }
            }
            let unit = pfman_codegen::compile_shader(self.db, self.program, file, index).map_err(
                |ds| {
                    let ids = &self.ids;
                    let id_of = |f: SourceFile| ids.iter().find(|x| x.0 == f).map(|x| x.1);
                    ds.iter()
                        .map(|d| d.to_diagnostic(self.db, &id_of))
                        .collect::<Vec<_>>()
                },
            )?;
            self.stats.shaders_compiled.push(sref.name.clone());
            self.stats.functions_compiled += unit.functions().len();
            for (name, _) in unit.functions() {
                if !self.stats.functions.contains(&name) {
                    self.stats.functions.push(name);
                }
            }
            self.units.insert(sref.name.clone(), unit);
            self.locs.insert(sref.name.clone(), (file, index));
            self.defaults
                .insert(sref.name.clone(), defaults_of(self.db, file, index));
        }
        let unit = self.units.get(&sref.name).ok_or_else(Vec::new)?;
        if unit.kind != Some(kind) {
            return Err(vec![
                Diagnostic::error(
                    codes::WRONG_KIND,
                    format!(
                        "`{}` is {}, not {} {} shader",
                        sref.name,
                        unit.kind
                            .map_or("a plain function".to_string(), |k| format!(
                                "{} {} shader",
                                article(k),
                                k.as_str()
                            )),
                        article(kind),
                        kind.as_str()
                    ),
                )
                .at_with(
                    sref.name_span.clone(),
                    format!("{} {} shader is wanted here", article(kind), kind.as_str()),
                )
                .with_help(format!(
                    "name {} {} shader here",
                    article(kind),
                    kind.as_str()
                )),
            ]);
        }
        Ok(unit)
    }

    /// A surface's uniform values (as [`Binder::bind`], then a `constant`
    /// primitive variable of a parameter's name overrides the list, and so does
    /// a `uniform` one on a primitive of one face) and its varying parameters:
    /// each other primitive variable naming a parameter, which must be
    /// `varying` in the shader (E0734 otherwise).
    fn bind_surface(
        &mut self,
        sref: &ShaderRef,
        to_eye: &Matrix,
        prim: &pfman_scene::Primitive,
    ) -> Result<(UniformArgs, Vec<VaryingParam>), Vec<Diagnostic>> {
        let mut args = self.bind(sref, ShadingKind::Surface, to_eye)?;
        let unit = self.unit(sref, ShadingKind::Surface)?;
        let params = unit
            .signature()
            .map(|s| s.params.clone())
            .unwrap_or_default();
        let one_face = !matches!(prim.geometry, pfman_scene::Geometry::PointsPolygons { .. });
        let mut varying = Vec::new();
        let mut errors = Vec::new();
        for (pi, p) in params.iter().enumerate().filter(|(_, p)| !p.is_rc) {
            let Some(v) = prim.var(&p.name) else { continue };
            let single = v.class == pfman_scene::Class::Constant
                || (v.class == pfman_scene::Class::Uniform && one_face);
            if single {
                let value = if v.class == pfman_scene::Class::Constant {
                    v.param.numbers()
                } else {
                    v.element(0)
                };
                if let Some(n) = value {
                    args.insert(p.name.clone(), transform(&p.attrs, n, to_eye));
                }
                continue;
            }
            let want = p.ty.element_count() as usize;
            if p.qual == pfman_hir::ty::Qual::Uniform {
                errors.push(self.must_be_uniform(sref, pi, v));
                continue;
            }
            if v.components != want {
                errors.push(
                    Diagnostic::error(
                        codes::BAD_VALUE,
                        format!(
                            "parameter `{}` of `{}` is a {} ({want} number{}), but each of this {} variable's values has {}",
                            p.name,
                            sref.name,
                            p.ty,
                            if want == 1 { "" } else { "s" },
                            v.class.as_str(),
                            v.components
                        ),
                    )
                    .at_with(v.param.name_span.clone(), "declared here")
                    .with_help(format!("declare it with the parameter's type (e.g. `\"{} {} {}\"`)", v.class.as_str(), p.ty, p.name)),
                );
                continue;
            }
            let Some(base) = pfman_codegen::value::base_of(p.ty.base) else {
                continue;
            };
            varying.push(VaryingParam {
                spec: raster::ParamSpec {
                    name: p.name.clone(),
                    count: want,
                    attrs: p
                        .attrs
                        .iter()
                        .filter(|a| !matches!(a, Attr::Unit))
                        .cloned()
                        .collect(),
                    unit: p.attrs.contains(&Attr::Unit),
                },
                base,
            });
        }
        if errors.is_empty() {
            Ok((args, varying))
        } else {
            Err(errors)
        }
    }

    /// E0734: a primitive variable that varies over the primitive names
    /// parameter `pi` of `sref`'s shader, which is uniform there. Says why: it
    /// is declared `uniform` or without a qualifier (shader parameters default
    /// to uniform), and what the semantic model reports when the parameter is
    /// taken as varying (a use that needs it uniform), if anything.
    fn must_be_uniform(&self, sref: &ShaderRef, pi: usize, v: &pfman_scene::PrimVar) -> Diagnostic {
        let name = &v.param.name;
        let mut written = None;
        let mut blocked = None;
        if let Some(&(file, index)) = self.locs.get(&sref.name) {
            let body = pfman_hir::queries::body(self.db, file, index);
            let env = pfman_hir::queries::file_env(self.db, file);
            if let (Some(&l), Some(sig)) = (
                body.params.get(pi),
                pfman_hir::queries::fn_sig(self.db, file, index),
            ) {
                written = body.locals.get(l.index()).map(|x| x.ty.qual);
                // the shader again, with the parameter varying
                let mut vbody = body.clone();
                let mut vsig = sig.clone();
                if let Some(x) = vbody.locals.get_mut(l.index()) {
                    x.ty.qual = Some(pfman_hir::ty::Qual::Varying);
                }
                if let Some(x) = vsig.params.get_mut(pi) {
                    x.qual = pfman_hir::ty::Qual::Varying;
                }
                let before = pfman_hir::infer::infer_body(body, env, sig);
                let after = pfman_hir::infer::infer_body(&vbody, env, &vsig);
                blocked = after
                    .diagnostics
                    .iter()
                    .filter(|d| d.severity == pfman_diag::Severity::Error)
                    .find(|d| !before.diagnostics.iter().any(|b| b.message == d.message))
                    .map(|d| d.message.clone());
            }
        }
        let declared = match written.flatten() {
            Some(_) => format!("it is declared `uniform` in `{}`", sref.name),
            None => format!(
                "it is declared without a qualifier in `{}`, and shader parameters are uniform unless declared `varying`",
                sref.name
            ),
        };
        let mut d = Diagnostic::error(
            codes::VARYING_PRIMVAR,
            format!(
                "parameter `{name}` must be uniform in the shader, but this {} primitive variable gives it per {}: {declared}",
                v.class.as_str(),
                match v.class {
                    pfman_scene::Class::Uniform => "face",
                    pfman_scene::Class::FaceVarying => "face corner",
                    _ => "vertex",
                }
            ),
        )
        .at_with(v.param.name_span.clone(), "varies over the primitive");
        d = match blocked {
            Some(why) => d
                .with_note(format!("declared `varying`, the shader would not check: {why}"))
                .with_help("give one value (in the Surface parameter list or as a `constant` variable), or change the shader so the parameter need not be uniform"),
            None => d.with_help(
                "declare it `varying` in the shader to take per-pixel values, or give one value (in the Surface parameter list or as a `constant` variable)",
            ),
        };
        d
    }

    /// The uniform values of a shader instance: the directive's list, each
    /// transformed by its parameter's attributes with `to_eye`.
    fn bind(
        &mut self,
        sref: &ShaderRef,
        kind: ShadingKind,
        to_eye: &Matrix,
    ) -> Result<UniformArgs, Vec<Diagnostic>> {
        let unit = self.unit(sref, kind)?;
        let params = unit
            .signature()
            .map(|s| s.params.clone())
            .unwrap_or_default();
        let mut args = UniformArgs::new();
        let mut errors = Vec::new();
        for given in &sref.params {
            let decl = params.iter().find(|p| p.name == given.name && !p.is_rc);
            let Some(decl) = decl else {
                let names: Vec<&str> = params
                    .iter()
                    .filter(|p| !p.is_rc && rc_param(&p.name).is_none())
                    .map(|p| p.name.as_str())
                    .collect();
                errors.push(
                    Diagnostic::error(
                        codes::UNDECLARED_PARAMETER,
                        format!(
                            "the {} shader `{}` has no parameter `{}` (it declares: {})",
                            kind.as_str(),
                            sref.name,
                            given.name,
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ),
                    )
                    .at_with(given.name_span.clone(), "not a parameter of the shader")
                    .with_help("use one of the declared names, or drop the value"),
                );
                continue;
            };
            let want = decl.ty.element_count() as usize;
            match given.numbers() {
                Some(n) if n.len() == want => {
                    args.insert(decl.name.clone(), transform(&decl.attrs, n, to_eye));
                }
                _ => errors.push(
                    Diagnostic::error(
                        codes::BAD_VALUE,
                        format!(
                            "parameter `{}` of `{}` is a {} ({want} number{}), but the scene gives {}",
                            decl.name,
                            sref.name,
                            decl.ty,
                            if want == 1 { "" } else { "s" },
                            match given.numbers() {
                                Some(n) => format!("{} number{}", n.len(), if n.len() == 1 { "" } else { "s" }),
                                None => "strings".to_string(),
                            }
                        ),
                    )
                    .at_with(given.value_span.clone(), "this value")
                    .with_help(format!("give exactly {want} number{}", if want == 1 { "" } else { "s" })),
                ),
            }
        }
        // defaults are carried to eye space like given values (docs/rendering.md)
        let defaults = self.defaults.get(&sref.name);
        for p in params.iter().filter(|p| !p.is_rc) {
            let moves = p
                .attrs
                .iter()
                .any(|a| !matches!(a, Attr::TransformAsTexture));
            if moves
                && !args.contains_key(&p.name)
                && let Some(d) = defaults.and_then(|d| d.get(&p.name))
            {
                args.insert(p.name.clone(), transform(&p.attrs, d, to_eye));
            }
        }
        if errors.is_empty() {
            Ok(args)
        } else {
            Err(errors)
        }
    }
}

/// Applies a parameter's `transform_as_*` and `unit` attributes to its elements
/// (each 3-vector, or each 4-vector for planes), as `docs/rendering.md` says.
pub(crate) fn transform(attrs: &[Attr], n: &[f64], m: &Matrix) -> Vec<f64> {
    let mut out = n.to_vec();
    let inv_t = m.inverse().map(|i| i.transpose());
    for a in attrs {
        match a {
            Attr::TransformAsPoint | Attr::TransformAsVector | Attr::TransformAsNormal => {
                for ch in out.chunks_exact_mut(3) {
                    let v = [ch[0], ch[1], ch[2]];
                    let r = match a {
                        Attr::TransformAsPoint => m.transform_point(v),
                        Attr::TransformAsVector => m.transform_vector(v),
                        _ => inv_t.map_or(v, |t| t.transform_vector(v)),
                    };
                    ch.copy_from_slice(&r);
                }
            }
            Attr::TransformAsPlane => {
                if let Some(t) = inv_t {
                    for ch in out.chunks_exact_mut(4) {
                        let v = [ch[0], ch[1], ch[2], ch[3]];
                        let mut r = [0.0; 4];
                        for (i, ri) in r.iter_mut().enumerate() {
                            *ri = (0..4).map(|k| t.m[i][k] * v[k]).sum();
                        }
                        ch.copy_from_slice(&r);
                    }
                }
            }
            Attr::TransformAsTexture => {}
            Attr::Unit => {
                for ch in out.chunks_exact_mut(3) {
                    let l = (ch[0] * ch[0] + ch[1] * ch[1] + ch[2] * ch[2]).sqrt();
                    if l > 0.0 {
                        for x in ch.iter_mut() {
                            *x /= l;
                        }
                    }
                }
            }
        }
    }
    out
}
