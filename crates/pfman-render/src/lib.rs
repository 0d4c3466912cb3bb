//! `pfman-render`: the PixelFlow rendering pipeline. It owns turning a scene
//! (`pfman-scene`) into an image on the simulated array (`pfman-sim`), with the
//! shaders compiled by `pfman-codegen`, following the rules of
//! `docs/rendering.md` (the same ones the reference renderer `pfman-ref` follows).
//!
//! # Entry points
//! - `pfman_hir::sources::ShaderSources`: the shader sources a scene may name,
//!   searched in order (`ShaderSources::for_dirs(&scene.shader_dirs())`,
//!   `standard()`, `add`, `add_dir`), shared with the reference renderer.
//! - [`render`]`(scene, shaders, preset, files) -> Result<RenderOutput, Vec<Diagnostic>>`:
//!   binds the scene's surfaces and lights to compiled units (only the shaders the
//!   scene names are compiled), cuts the image into regions of the preset's array
//!   size, and per region and sample rasterizes on the array (the G-buffer and
//!   z-buffer written by `lin`/`quad` streams, `raster/`), runs each shader
//!   instance present with the enable flags of its own pixels (selected on the
//!   array by a compare on the G-buffer's surface-id field and an `en.and`), and
//!   reads `px_rc_ci` back. It is [`plan`] then [`execute`]:
//! - [`plan`]`(scene, shaders, preset, files) -> Result<Plan, Vec<Diagnostic>>`:
//!   reads (parses and checks) only the shader files that define what the scene
//!   names, found through the name index (`pfman_hir::index`), warns (W0737)
//!   about errors there outside what the scene reaches, leaves out of a
//!   region's stream the lights whose uniform cones cannot reach it (`cull.rs`:
//!   one stream per distinct set left out), binds (`bind.rs`), compiles and emits one stream per surface instance and
//!   the imager's, lays out the G-buffer (`gbuffer.rs`) and checks that every
//!   stream fits the machine; its diagnostics are [`check_scene`]'s.
//! - [`execute`]`(&plan, options)`: shades the regions (`execute.rs`).
//! - [`Incremental`]: renders a scene again after an edit, re-running only the
//!   regions whose inputs (raster instructions, instance streams, machine)
//!   changed, and reusing the others' last results (`incremental.rs`,
//!   `pfman simulate --watch`).
//! - [`coverage`]`(scene, preset)`: the primitive each pixel's first sample sees,
//!   from the same rasterization streams without shading.
//! - [`RenderOutput`]: what a render gives: the RGB8 and RGB16 image, the debug
//!   pixel's trace and [`Stats`].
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
//! into fixed fields; a value no stream run in a region reads is not
//! rasterized there ([`Stats::fields_not_rasterized`]). A varying variable for
//! a parameter the shader has uniform is E0734.
//!
//! # Invariants
//! Nothing panics on a scene or a shader: every problem is a coded diagnostic.
//! Output is deterministic: two renders of one scene give identical bytes.

mod bind;
pub use bind::unused_with_errors;
pub mod codes;
mod conflicts;
mod cull;
mod execute;
mod gbuffer;
mod incremental;
mod plan;
mod raster;

use pfman_diag::{Diagnostic, Files};
use pfman_hir::sources::ShaderSources;
use pfman_scene::Scene;
use pfman_sim::Preset;

pub use codes::DIAGNOSTIC_CODES;
pub use conflicts::shader_conflicts;
pub use execute::{coverage, execute};
pub use gbuffer::GBUFFER_BASE;
pub use incremental::Incremental;
pub use plan::{Plan, plan};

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
    /// Shader files searched by name through the name index (scanned, not
    /// parsed).
    pub files_indexed: usize,
    /// The shader files parsed and checked (those defining what the scene
    /// binds, and the definitions of the prototypes they declare), in search
    /// order.
    pub files_read: Vec<String>,
    /// The functions of those files checked, by name, in file order.
    pub functions_checked: Vec<String>,
    /// Instructions issued to the array (every run of every stream), and by
    /// stage.
    pub instructions: u64,
    pub raster_instructions: u64,
    pub select_instructions: u64,
    pub shade_instructions: u64,
    pub imager_instructions: u64,
    /// Of the instructions issued: those the simulator's executor ran on its
    /// fused `u32` lane kernels, and those it ran on its staged exact lanes (the
    /// slow path); the rest have kernels of their own (`pfman_sim::RunReport`).
    /// Host-side figures: they do not change what is simulated.
    pub fused_instructions: u64,
    pub staged_instructions: u64,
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
    /// Lights the host left out of an instance's stream for a region, each
    /// with why (its cone cannot reach what the region sees of the primitive):
    /// one entry per region, primitive and light, in region order. The
    /// streams with lights left out (one per distinct set, shared by the
    /// regions with that set) are counted in `streams_emitted`.
    pub lights_not_emitted: Vec<LightSkip>,
    /// Values the rasterizer could write into an instance's G-buffer (the
    /// context groups `px_rc_p`, `_n`, `_i`, `_s`, `_t`, `_cs`, `_os` and the
    /// primitive's varying parameters) that it did not, because no stream run
    /// in that region reads them: one entry per region, primitive and value,
    /// in region order.
    pub fields_not_rasterized: Vec<FieldSkip>,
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
    /// Regions simulated by this render (shaded, or run by the imager), and
    /// those whose result an [`Incremental`] render reused because nothing
    /// they read changed (0 for a fresh render).
    pub regions_run: u64,
    pub regions_reused: u64,
    /// An [`Incremental`] render's decision for each region that has work
    /// (empty for a fresh render), in region order: reused, or run again and
    /// why.
    pub region_reuse: Vec<RegionReuse>,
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
    /// Pixels with a sample whose `px_rc_ci` or `px_rc_oi` was not finite (NaN
    /// or infinite) after shading: written as 0 and warned about (W0740).
    pub nonfinite_pixels: u64,
    /// The first such pixel found (regions in order; within one, sample passes,
    /// then surfaces, then pixels row-major) and its surface shader.
    pub first_nonfinite: Option<NonFinite>,
}

/// A light not emitted for one region of one surface instance, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LightSkip {
    /// The region (row-major index), the primitive, and the light (index into
    /// the scene's lights) with its shader's name.
    pub region: usize,
    pub primitive: usize,
    pub light: usize,
    pub shader: String,
    /// Why: "cone misses the region".
    pub reason: String,
}

/// A G-buffer value not rasterized (nor interpolated) for one region of one
/// primitive, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldSkip {
    /// The region (row-major index) and the primitive.
    pub region: usize,
    pub primitive: usize,
    /// The context group (`px_rc_t`) or varying parameter's name.
    pub field: String,
    /// The primitive's surface shader.
    pub shader: String,
    /// Why: "no reached shader reads `px_rc_t`".
    pub reason: String,
}

/// Whether an [`Incremental`] render reused a region's last result, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RegionReuse {
    /// The region (row-major index).
    pub region: usize,
    /// Reused (nothing it reads changed) or run again.
    pub reused: bool,
    /// "unchanged since the last render", or what changed ("primitive 2
    /// (`matte`): its stream changed", "not rendered before", …).
    pub reason: String,
}

/// A pixel whose shader left a non-finite `px_rc_ci` or `px_rc_oi`.
#[derive(Clone, Debug, PartialEq)]
pub struct NonFinite {
    /// The pixel, from the top-left.
    pub x: u32,
    pub y: u32,
    /// The surface shader that shaded it.
    pub shader: String,
}

impl std::ops::AddAssign<&Stats> for Stats {
    /// Adds another part's figures (a region's, a frame's): every count, cycle
    /// figure and time summed, `peak_bits` the larger, `region_cycles`
    /// appended, the shaders and functions compiled merged (each once, in the
    /// order first seen), the first non-finite pixel `self`'s if it has one. The machine (`preset`, `clock_hz`) and `samples` stay
    /// `self`'s.
    fn add_assign(&mut self, o: &Stats) {
        // destructured, so a new figure must say how it merges
        let Stats {
            shaders_compiled,
            functions_compiled,
            functions,
            streams_emitted,
            files_indexed,
            files_read,
            functions_checked,
            instructions,
            raster_instructions,
            select_instructions,
            shade_instructions,
            imager_instructions,
            fused_instructions,
            staged_instructions,
            shade_runs,
            skipped_instructions,
            skipped_cycles,
            samples: _,
            shade_cycles,
            raster_cycles,
            select_cycles,
            light_runs,
            lights_not_emitted,
            fields_not_rasterized,
            light_instructions,
            light_cycles,
            imager_cycles,
            imager_runs,
            region_cycles,
            regions,
            regions_shaded,
            regions_run,
            regions_reused,
            region_reuse,
            simulated_seconds,
            peak_bits,
            host_seconds,
            preset: _,
            clock_hz: _,
            nonfinite_pixels,
            first_nonfinite,
        } = o;
        for name in shaders_compiled {
            if !self.shaders_compiled.contains(name) {
                self.shaders_compiled.push(name.clone());
            }
        }
        for name in functions {
            if !self.functions.contains(name) {
                self.functions.push(name.clone());
            }
        }
        for name in files_read {
            if !self.files_read.contains(name) {
                self.files_read.push(name.clone());
            }
        }
        self.functions_checked
            .extend(functions_checked.iter().cloned());
        self.files_indexed += files_indexed;
        self.functions_compiled += functions_compiled;
        self.streams_emitted += streams_emitted;
        self.instructions += instructions;
        self.raster_instructions += raster_instructions;
        self.select_instructions += select_instructions;
        self.shade_instructions += shade_instructions;
        self.imager_instructions += imager_instructions;
        self.fused_instructions += fused_instructions;
        self.staged_instructions += staged_instructions;
        self.shade_runs += shade_runs;
        self.skipped_instructions += skipped_instructions;
        self.skipped_cycles += skipped_cycles;
        self.shade_cycles += shade_cycles;
        self.raster_cycles += raster_cycles;
        self.select_cycles += select_cycles;
        self.light_runs += light_runs;
        self.lights_not_emitted
            .extend(lights_not_emitted.iter().cloned());
        self.fields_not_rasterized
            .extend(fields_not_rasterized.iter().cloned());
        self.light_instructions += light_instructions;
        self.light_cycles += light_cycles;
        self.imager_cycles += imager_cycles;
        self.imager_runs += imager_runs;
        self.region_cycles.extend_from_slice(region_cycles);
        self.regions += regions;
        self.regions_shaded += regions_shaded;
        self.regions_run += regions_run;
        self.regions_reused += regions_reused;
        self.region_reuse.extend(region_reuse.iter().cloned());
        self.simulated_seconds += simulated_seconds;
        self.peak_bits = self.peak_bits.max(*peak_bits);
        self.host_seconds += host_seconds;
        self.nonfinite_pixels += nonfinite_pixels;
        if self.first_nonfinite.is_none() {
            self.first_nonfinite.clone_from(first_nonfinite);
        }
    }
}

/// What a render gives: the image (8 and 16 bits per channel), the debug
/// pixel's `printf` trace, and what it cost.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderOutput {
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
    /// What the render warns about: W0737 for each function of a file read
    /// that has errors but is not used by the scene, and W0740 when some
    /// pixels' colors were not finite (written as 0).
    pub warnings: Vec<Diagnostic>,
}

/// How a render is run, beyond the scene and the machine.
#[derive(Clone, Default)]
pub struct RenderOptions {
    /// The pixel `(x, y)` (from the top-left) whose `printf` output is kept in
    /// [`RenderOutput::debug_trace`]; `None`: `printf` is silent.
    pub debug_pixel: Option<(u32, u32)>,
    /// Called as regions finish, with `(regions done, regions in all)`, from the
    /// rendering threads; for a progress bar.
    pub progress: Option<std::sync::Arc<dyn Fn(usize, usize) + Send + Sync>>,
    /// Emit every light into every region's stream, even where the host can
    /// tell its cone misses the region (for comparing with the culled render).
    pub no_light_culling: bool,
    /// The format the shaders' `float` lowers to (`None`: IEEE single); the
    /// G-buffer stays binary32 (pfman-codegen's `EmitOptions::float_format`).
    pub float_format: Option<pfman_sim::FloatFmt>,
    /// Fraction bits added to every fractional fixed format the shaders compute
    /// in (negative: taken away; pfman-codegen's `EmitOptions::fixed_shift`).
    pub fixed_shift: i32,
    /// The surface shaders `float_format` and `fixed_shift` apply to, by name
    /// (the lights they run follow them); empty: every shader.
    pub float_shaders: Vec<String>,
    /// The bound automatic `fixed` formats must meet at each surface's outputs
    /// (`pfman simulate --max-error`); `None`: half a step of an 8-bit image.
    pub max_error: Option<f64>,
    /// Rasterize every context group of each instance's layout and give every
    /// varying parameter a G-buffer field, even those no stream reads (for
    /// comparing with the render that leaves them out).
    pub rasterize_every_field: bool,
}

impl std::fmt::Debug for RenderOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RenderOptions")
            .field("debug_pixel", &self.debug_pixel)
            .field("progress", &self.progress.is_some())
            .field("no_light_culling", &self.no_light_culling)
            .field("float_format", &self.float_format)
            .field("fixed_shift", &self.fixed_shift)
            .field("float_shaders", &self.float_shaders)
            .field("max_error", &self.max_error)
            .field("rasterize_every_field", &self.rasterize_every_field)
            .finish()
    }
}

/// Renders `scene` on the simulated array of `preset` with the shaders of
/// `shaders`. Shader files are added to `files` so diagnostics in them render.
pub fn render(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
) -> Result<RenderOutput, Vec<Diagnostic>> {
    render_with(scene, shaders, preset, files, &RenderOptions::default())
}

/// What `pfman check scene.rib` reports beyond the scene's syntax: every
/// binding error (unknown shaders, undeclared parameters, values of the wrong
/// count, shaders of the wrong kind), the shaders' own errors, and whether each
/// instance's stream and the G-buffer fit `preset`'s pixel memory, without
/// rendering: the diagnostics of [`plan`].
pub fn check_scene(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
) -> Vec<Diagnostic> {
    // the conflicts (E0735, N0736) come first, from `plan` itself
    match plan(scene, shaders, preset, files) {
        Ok(p) => p.warnings,
        Err(ds) => ds,
    }
}

/// [`render`] with options: a debug pixel whose `printf` output is kept, a
/// progress callback. [`plan`], then [`execute`].
pub fn render_with(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
    options: &RenderOptions,
) -> Result<RenderOutput, Vec<Diagnostic>> {
    execute(
        &plan::plan_culling(scene, shaders, preset, files, plan_options(options))?,
        options,
    )
}

/// What planning leaves out under `options`.
pub(crate) fn plan_options(options: &RenderOptions) -> plan::PlanOptions<'_> {
    plan::PlanOptions {
        cull_lights: !options.no_light_culling,
        cull_fields: !options.rasterize_every_field,
        float_format: options.float_format.unwrap_or(pfman_sim::FloatFmt::SINGLE),
        fixed_shift: options.fixed_shift,
        float_shaders: &options.float_shaders,
        max_error: options.max_error,
    }
}

#[cfg(test)]
mod tests {
    use super::Stats;

    #[test]
    fn stats_add_up_keep_the_peak_and_merge_the_names() {
        let mut a = Stats {
            shaders_compiled: vec!["matte".into()],
            shade_cycles: 10,
            peak_bits: 200,
            region_cycles: vec![10],
            regions: 1,
            preset: "pixelflow".into(),
            ..Stats::default()
        };
        let b = Stats {
            shaders_compiled: vec!["matte".into(), "plastic".into()],
            shade_cycles: 5,
            raster_cycles: 7,
            peak_bits: 100,
            region_cycles: vec![12],
            regions: 1,
            preset: "other".into(),
            ..Stats::default()
        };
        a += &b;
        assert_eq!(a.shaders_compiled, ["matte", "plastic"]);
        assert_eq!((a.shade_cycles, a.raster_cycles), (15, 7));
        assert_eq!(a.peak_bits, 200);
        assert_eq!(a.region_cycles, [10, 12]);
        assert_eq!(a.regions, 2);
        assert_eq!(a.preset, "pixelflow");
    }
}
