//! The second half of a render: a [`Plan`] run on the simulated array. The
//! image is cut into regions of the machine's size; per region and sample pass
//! the rasterizer's streams write the G-buffer, each surface instance present
//! runs on its own pixels, the box filter and the imager follow, and the
//! regions' sums are exposed into 8- and 16-bit pixels.

use std::time::Instant;

use rayon::prelude::*;

use pfman_codegen::ContextLayout;
use pfman_diag::Diagnostic;
use pfman_scene::{Camera, Exposure, Projection, Scene};
use pfman_sim::{CmpOp, Imm, Instr, Operand, Preset, Region, RunOptions, Stream};

use crate::gbuffer::{GBUFFER_BASE, id_field, raster_memory};
use crate::incremental::{Memo, RegionDone, RegionKey, UNCHANGED, why};
use crate::plan::{Instance, Plan};
use crate::{NonFinite, RenderOptions, RenderOutput, Stats, codes, raster};

/// Runs `plan` on its machine: every region shaded (in parallel, merged in
/// region order), then exposed. `host_seconds` counts planning and running.
pub fn execute(plan: &Plan<'_>, options: &RenderOptions) -> Result<RenderOutput, Vec<Diagnostic>> {
    execute_reusing(plan, options, None)
}

/// [`execute`], reusing the kept result of each region whose inputs are
/// unchanged when `memo` is given (and keeping the results of those that ran).
pub(crate) fn execute_reusing(
    plan: &Plan<'_>,
    options: &RenderOptions,
    mut memo: Option<&mut Memo>,
) -> Result<RenderOutput, Vec<Diagnostic>> {
    let started = Instant::now();
    let mut stats = plan.stats.clone();
    let prepared = raster::prepare(plan.scene, &plan.specs);
    let cam = &plan.scene.camera;
    let (w, h) = (cam.width, cam.height);
    let [sx, sy] = cam.pixel_samples;
    let samples = (sx.max(1), sy.max(1));
    stats.samples = samples.0 * samples.1;
    let regions = cut_regions(&prepared, w, h, plan.preset);
    // regions are independent: shade them in parallel, merge in region order
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = regions.len();
    let job = RegionJob {
        plan,
        prepared: &prepared,
        samples,
        imager_layout: ContextLayout::standard(),
        options,
    };
    // a region runs something when a primitive may cover it or an imager runs
    let runs = |touching: &[usize]| !touching.is_empty() || plan.imager.is_some();
    // with a memo: each region's key, and the kept result when it is the same
    let keys: Vec<Option<RegionKey>> = match memo.as_deref() {
        Some(m) => {
            let prints = m.instance_prints(plan);
            regions
                .par_iter()
                .enumerate()
                .map(|(r, (bounds, touching))| {
                    runs(touching).then(|| {
                        m.key(
                            plan,
                            &prints,
                            &prepared,
                            r,
                            *bounds,
                            touching,
                            samples,
                            region_debug(options, *bounds),
                        )
                    })
                })
                .collect()
        }
        None => vec![None; regions.len()],
    };
    let reasons: Vec<Option<String>> = keys
        .iter()
        .enumerate()
        .map(|(r, key)| {
            let (m, key) = (memo.as_deref()?, key.as_ref()?);
            why(m.kept.get(&r).map(|k| &k.0), key)
        })
        .collect();
    let reused = |r: usize| -> Option<RegionDone> {
        let (m, key) = (memo.as_deref()?, keys.get(r)?.as_ref()?);
        let (k, done) = m.kept.get(&r)?;
        (k == key).then(|| done.clone())
    };
    let results: Vec<(RegionResult, bool)> = regions
        .par_iter()
        .enumerate()
        .map(|(r, (bounds, touching))| {
            let (result, again) = match reused(r) {
                Some(done) => (Ok(done), false),
                None => (job.run(r, *bounds, touching), runs(touching)),
            };
            if result.is_ok() {
                let n = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if let Some(p) = &options.progress {
                    p(n, total);
                }
            }
            (result, again)
        })
        .collect();
    let mut sums = vec![[0.0f64; 3]; (w as usize) * (h as usize)];
    let mut debug_trace = Vec::new();
    for (r, ((bounds, touching), (result, again))) in regions.iter().zip(results).enumerate() {
        let (part, local, trace) = result?;
        if again {
            stats.regions_run += 1;
        } else if runs(touching) {
            stats.regions_reused += 1;
        }
        if let (Some(m), Some(key)) = (memo.as_deref_mut(), keys.get(r).and_then(Option::as_ref)) {
            let reason = reasons.get(r).cloned().flatten();
            stats.region_reuse.push(crate::RegionReuse {
                region: r,
                reused: reason.is_none(),
                reason: reason.unwrap_or_else(|| UNCHANGED.to_string()),
            });
            if again {
                m.kept.insert(
                    r,
                    (key.clone(), (part.clone(), local.clone(), trace.clone())),
                );
            }
        }
        debug_trace.extend(trace);
        stats.regions += 1;
        if !touching.is_empty() {
            stats.regions_shaded += 1;
        }
        if local.raster_cycles > 0 {
            stats.peak_bits = stats.peak_bits.max(plan.fields.end);
        }
        stats.region_cycles.push(
            local.raster_cycles + local.select_cycles + local.shade_cycles + local.imager_cycles,
        );
        stats += &local;
        paste(&mut sums, w, *bounds, &part);
    }
    let (rgb8, rgb16) = expose(&sums, cam.exposure);
    let mut warnings = plan.warnings.clone();
    warnings.extend(nonfinite_warning(&stats));
    stats.simulated_seconds =
        (stats.raster_cycles + stats.select_cycles + stats.shade_cycles + stats.imager_cycles)
            as f64
            / plan.preset.clock_hz.max(1) as f64;
    stats.host_seconds += started.elapsed().as_secs_f64();
    Ok(RenderOutput {
        width: w,
        height: h,
        rgb8,
        rgb16,
        debug_trace,
        stats,
        warnings,
    })
}

/// W0740 when some pixels' colors were not finite: how many, the first, its
/// shader, and how to find the cause.
fn nonfinite_warning(stats: &Stats) -> Option<Diagnostic> {
    let first = stats.first_nonfinite.as_ref()?;
    let n = stats.nonfinite_pixels;
    Some(
        Diagnostic::warning(
            codes::NONFINITE_COLOR,
            format!(
                "{n} pixel{} got a NaN or infinite px_rc_ci or px_rc_oi, written as 0 \
                 (black); the first is pixel {},{}, shaded by `{}`",
                if n == 1 { "" } else { "s" },
                first.x,
                first.y,
                first.shader
            ),
        )
        .with_note("a division by zero, `sqrt` or `log` of a negative, or an overflow in the shader usually causes it")
        .with_help(format!(
            "run `pfman simulate --debug-pixel {},{}` with `printf` calls in `{}` to find the value that is not finite",
            first.x, first.y, first.shader
        )),
    )
}

/// The regions of a `w`×`h` image in the machine's size, row-major, each with
/// its bounds `[x0, y0, x1, y1]` and the primitives it may see.
pub(crate) fn cut_regions(
    prepared: &[raster::Prepared],
    w: u32,
    h: u32,
    preset: &Preset,
) -> Vec<([u32; 4], Vec<usize>)> {
    let (cols, rows) = (preset.cols.max(1), preset.rows.max(1));
    let mut regions = Vec::new();
    let mut y0 = 0;
    while y0 < h {
        let mut x0 = 0;
        while x0 < w {
            let bounds = [x0, y0, (x0 + cols).min(w), (y0 + rows).min(h)];
            regions.push((bounds, raster::touching(prepared, bounds)));
            x0 += cols;
        }
        y0 += rows;
    }
    regions
}

/// Copies a region's pixels (`part`, row-major in the region) into the image's
/// (`sums`, `w` wide).
fn paste(sums: &mut [[f64; 3]], w: u32, bounds: [u32; 4], part: &[[f64; 3]]) {
    let [x0, y0, x1, _] = bounds;
    let rw = ((x1 - x0) as usize).max(1);
    for (k, v) in part.iter().enumerate() {
        let (col, row) = (k % rw, k / rw);
        let idx = (y0 as usize + row) * (w as usize) + x0 as usize + col;
        if let Some(sum) = sums.get_mut(idx) {
            *sum = *v;
        }
    }
}

/// The image's 8- and 16-bit channels under the camera's exposure.
fn expose(sums: &[[f64; 3]], exposure: Exposure) -> (Vec<u8>, Vec<u16>) {
    let mut rgb8 = Vec::with_capacity(sums.len() * 3);
    let mut rgb16 = Vec::with_capacity(sums.len() * 3);
    for s in sums {
        for c in s {
            rgb8.push(exposed_level(*c, exposure, 255.0) as u8);
            rgb16.push(exposed_level(*c, exposure, 65535.0) as u16);
        }
    }
    (rgb8, rgb16)
}

/// A channel's stored level under exposure `e`: `(gain·c)^(1/gamma)` clamped
/// to [0, 1], times `max` (255 or 65,535), rounded half away from zero;
/// negative and NaN count as 0.
fn exposed_level(c: f64, e: Exposure, max: f64) -> f64 {
    let c = if c.is_nan() || c < 0.0 { 0.0 } else { c };
    let v = (e.gain * c).powf(1.0 / e.gamma).clamp(0.0, 1.0) * max;
    v.round().clamp(0.0, max)
}

/// What every region of one execution shares.
struct RegionJob<'a> {
    plan: &'a Plan<'a>,
    prepared: &'a [raster::Prepared],
    samples: (u32, u32),
    imager_layout: ContextLayout,
    options: &'a RenderOptions,
}

impl RegionJob<'_> {
    /// One region: shaded when a primitive touches it, box-filtered, then the
    /// imager on the filtered pixels.
    fn run(&self, r: usize, bounds: [u32; 4], touching: &[usize]) -> RegionResult {
        let plan = self.plan;
        let [x0, y0, x1, y1] = bounds;
        let (sx, sy) = self.samples;
        let mut local = Stats::default();
        let mut trace = Vec::new();
        let mut part = vec![[0.0f64; 3]; ((x1 - x0) * (y1 - y0)) as usize];
        let mut cover = vec![0u32; part.len()];
        let debug = region_debug(self.options, bounds);
        if !touching.is_empty() {
            let ctx = ShadeCtx {
                preset: plan.preset,
                fields: &plan.fields,
                prepared: self.prepared,
                instances: &plan.instances,
                cam: &plan.scene.camera,
                samples: self.samples,
                bounds,
                region: r,
                debug,
            };
            shade_region(
                &ctx, touching, &mut part, &mut cover, &mut local, &mut trace,
            )?;
        }
        let per = f64::from(sx * sy);
        for v in part.iter_mut().flatten() {
            *v /= per;
        }
        if let Some(stream) = &plan.imager {
            let job = ImageJob {
                preset: plan.preset,
                layout: &self.imager_layout,
                stream,
                bounds,
                samples: sx * sy,
                debug,
            };
            image_region(&job, &mut part, &cover, &mut local, &mut trace)?;
        }
        Ok((part, local, trace))
    }
}

/// One region's pixel sums (row-major within the region), figures, and the
/// debug pixel's trace.
type RegionResult = Result<(Vec<[f64; 3]>, Stats, Vec<String>), Vec<Diagnostic>>;

struct ShadeCtx<'a> {
    preset: &'a Preset,
    fields: &'a raster::Fields,
    prepared: &'a [raster::Prepared],
    instances: &'a [Option<Instance>],
    cam: &'a Camera,
    samples: (u32, u32),
    bounds: [u32; 4],
    /// The region's index (row-major), which picks each instance's stream.
    region: usize,
    /// The debug pixel, when it is in this region.
    debug: Option<(u32, u32)>,
}

/// The debug pixel when it lies in `bounds`.
fn region_debug(options: &RenderOptions, bounds: [u32; 4]) -> Option<(u32, u32)> {
    let [x0, y0, x1, y1] = bounds;
    options
        .debug_pixel
        .filter(|&(x, y)| (x0..x1).contains(&x) && (y0..y1).contains(&y))
}

/// The offset of sample pass `(a, b)` within each pixel.
pub(crate) fn sample_offset(a: u32, b: u32, (sx, sy): (u32, u32)) -> (f64, f64) {
    (
        (f64::from(a) + 0.5) / f64::from(sx),
        (f64::from(b) + 0.5) / f64::from(sy),
    )
}

/// The emitter of one region: its PEs' largest screen coordinates bound the
/// coefficients of its `lin`/`quad` instructions.
pub(crate) fn emitter<'a>(
    fields: &'a raster::Fields,
    preset: &Preset,
    cam: &Camera,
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
        persp: matches!(cam.projection, Projection::Perspective { .. }),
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
    cam: &Camera,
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
    stats.fused_instructions += report.fused;
    stats.staged_instructions += report.staged;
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

/// Shades one region: per sample pass, the rasterizer's streams write the
/// G-buffer, then each surface instance present runs on its own pixels and its
/// colors are added to `sums` (and its pixels counted in `cover`).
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
    let mut region = Region::new(c.preset, (i64::from(x0), i64::from(y0)));
    let em = emitter(c.fields, c.preset, c.cam, x0, y0);
    let target = |prim: usize| {
        c.instances
            .get(prim)
            .and_then(Option::as_ref)
            .map(|i| i.target_for(c.region))
    };
    let mut bad = vec![false; sums.len()];
    let mut out = Shaded {
        sums,
        cover,
        bad: &mut bad,
        stats,
        trace,
    };
    for b in 0..sy {
        for a in 0..sx {
            // rasterize on the array: the G-buffer of this sample pass
            let off = sample_offset(a, b, (sx, sy));
            raster_pass(
                &em,
                &mut region,
                c.prepared,
                touching,
                c.cam,
                off,
                &target,
                out.stats,
            )?;
            // the surface id of each PE of the image (None: no primitive), read back
            let mut ids: Vec<Option<usize>> = vec![None; region.pes()];
            for py in y0..y1 {
                for px in x0..x1 {
                    if let Some(pe) = region.pe_index(px - x0, py - y0)
                        && let Some(slot) = ids.get_mut(pe)
                    {
                        *slot = (region.read(pe, c.fields.id) as usize).checked_sub(1);
                    }
                }
            }
            // each surface instance present, on its own pixels
            let mut present: Vec<usize> = ids.iter().flatten().copied().collect();
            present.sort_unstable();
            present.dedup();
            let tag = if sx * sy > 1 {
                format!("[sample {}] ", b * sx + a)
            } else {
                String::new()
            };
            for prim in present {
                if let Some(Some(inst)) = c.instances.get(prim) {
                    shade_instance(c, &mut region, prim, inst, &ids, &tag, &mut out)?;
                }
            }
        }
    }
    let n = out.bad.iter().filter(|&&b| b).count() as u64;
    out.stats.nonfinite_pixels += n;
    Ok(())
}

/// Where a region's shading goes: its pixels' color sums and covering samples
/// (row-major in the region), its figures, the debug pixel's trace.
struct Shaded<'o> {
    sums: &'o mut [[f64; 3]],
    cover: &'o mut [u32],
    /// The pixels with a non-finite `px_rc_ci` or `px_rc_oi` in some sample.
    bad: &'o mut [bool],
    stats: &'o mut Stats,
    trace: &'o mut Vec<String>,
}

/// Runs surface instance `inst` (of primitive `prim`) on its own pixels of
/// `region` (those whose surface id in `ids` is `prim`): selects them on the
/// array (`en.all; eq match, id, #k; en.and match`, then `px_rc_ci` cleared
/// where enabled), runs its stream, and adds its colors to the pixels' sums.
/// `tag` prefixes its trace lines (the sample pass).
fn shade_instance(
    c: &ShadeCtx<'_>,
    region: &mut Region,
    prim: usize,
    inst: &Instance,
    ids: &[Option<usize>],
    tag: &str,
    out: &mut Shaded<'_>,
) -> Result<(), Vec<Diagnostic>> {
    let id_field = c.fields.id;
    // the selection's compare goes into the rasterizer's scratch (dead by now)
    let match_field = c.fields.match_flag();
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
    let sel = pfman_sim::run(&Stream::new(select), region, &RunOptions::default())
        .map_err(|es| rejected(&es, &who))?;
    let stats = &mut *out.stats;
    stats.instructions += sel.instructions;
    stats.select_instructions += sel.instructions;
    stats.fused_instructions += sel.fused;
    stats.staged_instructions += sel.staged;
    stats.select_cycles += sel.cycles;
    let [x0, y0, x1, _] = c.bounds;
    let shade_opts = RunOptions {
        debug_pe: c.debug.and_then(|(x, y)| region.pe_index(x - x0, y - y0)),
    };
    let (stream, light_code) = inst.stream_for(c.region);
    let report = pfman_sim::run(stream, region, &shade_opts).map_err(|es| rejected(&es, &who))?;
    out.trace
        .extend(report.trace.iter().map(|t| format!("{tag}{}", printed(t))));
    stats.instructions += report.instructions;
    stats.shade_instructions += report.instructions;
    stats.fused_instructions += report.fused;
    stats.staged_instructions += report.staged;
    stats.shade_cycles += report.cycles;
    stats.shade_runs += 1;
    stats.skipped_instructions += report.skipped;
    stats.skipped_cycles += report.skipped_cycles;
    for &(first, n) in light_code {
        for (i, instr) in stream.instrs.iter().enumerate().skip(first).take(n) {
            if report.ran(i) {
                stats.light_instructions += 1;
                stats.light_cycles += pfman_sim::cost(instr, region.preset());
            }
        }
    }
    // `sums` holds this region's pixels, row-major
    let width = (x1 - x0) as usize;
    for (pe, id) in ids.iter().enumerate() {
        if *id != Some(prim) {
            continue;
        }
        let (col, row) = region.pe_col_row(pe);
        let idx = row as usize * width + col as usize;
        if let Some(n) = out.cover.get_mut(idx) {
            *n += 1;
        }
        // a NaN or infinite color or opacity counts as 0 (W0740)
        let read = |f: &pfman_sim::Field| pfman_sim::num::to_f64(region.read(pe, *f), f.fmt);
        let finite = ci
            .iter()
            .take(3)
            .chain(&inst.oi)
            .all(|f| read(f).is_finite());
        if !finite {
            if let Some(b) = out.bad.get_mut(idx) {
                *b = true;
            }
            if out.stats.first_nonfinite.is_none() {
                out.stats.first_nonfinite = Some(NonFinite {
                    x: x0 + col,
                    y: y0 + row,
                    shader: inst.shader.clone(),
                });
            }
            continue;
        }
        if let Some(sum) = out.sums.get_mut(idx) {
            for (k, f) in ci.iter().enumerate().take(3) {
                if let Some(s) = sum.get_mut(k) {
                    *s += read(f);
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
    stats.fused_instructions += report.fused;
    stats.staged_instructions += report.staged;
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
pub(crate) fn rejected(es: &[pfman_sim::StreamError], who: &str) -> Vec<Diagnostic> {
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
