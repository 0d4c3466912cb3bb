//! The sweep: each variant rendered on the simulator (in parallel), the
//! unmodified shaders once with the f64 reference renderer, and the figures.

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use pfman_diag::{Diagnostic, Files};
use pfman_hir::sources::ShaderSources;
use pfman_render::{RenderOptions, RenderOutput};
use pfman_scene::Scene;
use pfman_sim::Preset;
use rayon::prelude::*;

use crate::measure::{ErrorFigures, compare};
use crate::variant::Variant;

/// The code of "does not fit the preset's pixel memory".
const E_MEMORY: &str = "E0601";

/// Pixel memory the sweep gives a variant that does not fit, to measure it
/// anyway (the most a preset may have).
const ROOMY_MEM_BITS: u32 = 1 << 16;

/// What one variant costs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Cost {
    /// Cycles by stage (pfman-render's `Stats`): shading (the light code inlined
    /// into it included), of which the lights' own code; rasterization, pixel
    /// selection, the imager.
    pub shade_cycles: u64,
    pub light_cycles: u64,
    pub raster_cycles: u64,
    pub select_cycles: u64,
    pub imager_cycles: u64,
    /// Simulated frame time at the preset's clock, in seconds.
    pub frame_seconds: f64,
    /// Highest pixel-memory bit used, + 1 (for a variant that does not fit,
    /// the most any E0601 says is needed), and the preset's pixel memory.
    pub peak_bits: u32,
    pub mem_bits: u32,
    /// Whether the variant fits the preset; when it does not, the figures are
    /// those of the same render with room enough, and `memory_error` is the
    /// E0601 the preset gave.
    pub fits: bool,
    pub memory_error: Option<String>,
    /// Host wall-clock time of the variant's render, in seconds.
    pub host_seconds: f64,
}

/// A variant measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Measured {
    /// Against the reference (`None` when the reference could not render).
    pub error: Option<ErrorFigures>,
    pub cost: Cost,
    /// The variant's image, RGB8 row-major.
    pub image: Vec<u8>,
    /// On the Pareto front: it fits, and no other variant that fits has no
    /// more mean error and no more shading cycles, and less of one.
    pub pareto: bool,
}

/// What became of one variant.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    Measured(Box<Measured>),
    /// It could not render (beyond not fitting): the diagnostics, rendered.
    Failed(Vec<String>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct VariantResult {
    pub variant: Variant,
    pub outcome: Outcome,
}

impl VariantResult {
    pub fn measured(&self) -> Option<&Measured> {
        match &self.outcome {
            Outcome::Measured(m) => Some(m),
            Outcome::Failed(_) => None,
        }
    }
}

/// A whole sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    pub width: u32,
    pub height: u32,
    pub preset: String,
    pub clock_hz: u64,
    /// The reference image (pfman-ref, f64, of the unmodified shaders) in RGB8,
    /// or why it could not render.
    pub reference: Result<Vec<u8>, String>,
    pub reference_seconds: f64,
    pub results: Vec<VariantResult>,
    /// Host wall-clock time of the whole sweep, in seconds.
    pub host_seconds: f64,
}

/// Options of [`sweep`].
#[derive(Clone, Default)]
pub struct SweepOptions {
    /// Called as variants finish, with `(done, all)`, from the rendering
    /// threads; for a progress bar.
    pub progress: Option<Arc<dyn Fn(usize, usize) + Send + Sync>>,
    /// The surface shaders the variants apply to, by name (the lights they run
    /// follow them); empty: every shader. See [`surface_names`].
    pub shaders: Vec<String>,
}

/// The surface shaders `scene` binds, each once, in first-bound order.
pub fn surface_names(scene: &Scene) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for s in &scene.surfaces {
        if !v.contains(&s.name) {
            v.push(s.name.clone());
        }
    }
    v
}

/// The render options a variant's knobs set, for the shaders named (all when
/// none are): the one place knobs become options (automatic formats, #15, add
/// their line here).
pub fn render_options(v: &Variant, shaders: &[String]) -> RenderOptions {
    RenderOptions {
        float_format: v.float_format,
        fixed_shift: v.fixed_shift,
        float_shaders: shaders.to_vec(),
        ..RenderOptions::default()
    }
}

/// Renders `scene` once per variant on `preset` and once with the reference
/// renderer, and measures each variant against it. The scene's own problems
/// (binding, shader errors) stop the sweep before anything renders, as
/// diagnostics into `files`; a variant that does not fit the preset is measured
/// with room enough and marked; one that fails otherwise is reported, not
/// dropped.
pub fn sweep(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    files: &mut Files,
    variants: &[Variant],
    options: &SweepOptions,
) -> Result<Sweep, Vec<Diagnostic>> {
    let started = Instant::now();
    // what is wrong with the scene itself, with its spans in `files`; pixel
    // memory is the variants' business
    let errors: Vec<Diagnostic> = pfman_render::check_scene(scene, shaders, preset, files)
        .into_iter()
        .filter(|d| d.is_error() && d.code != E_MEMORY)
        .collect();
    if !errors.is_empty() {
        return Err(errors);
    }
    let done = AtomicUsize::new(0);
    let total = variants.len();
    let ((reference, reference_seconds), mut results) = rayon::join(
        || {
            let t = Instant::now();
            let r = pfman_ref::render(scene, shaders)
                .map(|im| im.to_rgb8())
                .map_err(|e| e.message);
            (r, t.elapsed().as_secs_f64())
        },
        || {
            variants
                .par_iter()
                .map(|v| {
                    let r = run_variant(scene, shaders, preset, v, &options.shaders);
                    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(p) = &options.progress {
                        p(n, total);
                    }
                    r
                })
                .collect::<Vec<_>>()
        },
    );
    if let Ok(reference) = &reference {
        for r in &mut results {
            if let Outcome::Measured(m) = &mut r.outcome {
                m.error = compare(&m.image, reference);
            }
        }
    }
    mark_pareto(&mut results);
    Ok(Sweep {
        width: scene.camera.width,
        height: scene.camera.height,
        preset: preset.name.clone(),
        clock_hz: preset.clock_hz,
        reference,
        reference_seconds,
        results,
        host_seconds: started.elapsed().as_secs_f64(),
    })
}

fn rendered(files: &Files, ds: &[Diagnostic]) -> Vec<String> {
    ds.iter()
        .map(|d| pfman_diag::render_human(files, d, false))
        .collect()
}

/// Renders one variant (its own `Files`: variants run in parallel).
fn run_variant(
    scene: &Scene,
    shaders: &ShaderSources,
    preset: &Preset,
    v: &Variant,
    names: &[String],
) -> VariantResult {
    let opts = render_options(v, names);
    let mut files = Files::new();
    let t = Instant::now();
    let first = pfman_render::render_with(scene, shaders, preset, &mut files, &opts);
    let (out, memory_error) = match first {
        Ok(out) => (out, None),
        Err(ds) if ds.iter().any(|d| d.code == E_MEMORY) => {
            // measured anyway, with room enough; the preset's refusal kept,
            // and its figure of the bits needed
            let why = rendered(&files, &ds).join("\n");
            let needed = ds
                .iter()
                .filter(|d| d.code == E_MEMORY)
                .filter_map(|d| needed_bits(&d.message))
                .max();
            let mut roomy = preset.clone();
            roomy.mem_bits = ROOMY_MEM_BITS;
            match pfman_render::render_with(scene, shaders, &roomy, &mut files, &opts) {
                Ok(mut out) => {
                    if let Some(n) = needed {
                        out.stats.peak_bits = out.stats.peak_bits.max(n);
                    }
                    (out, Some(why))
                }
                Err(ds2) => {
                    return VariantResult {
                        variant: v.clone(),
                        outcome: Outcome::Failed(rendered(&files, &ds2)),
                    };
                }
            }
        }
        Err(ds) => {
            return VariantResult {
                variant: v.clone(),
                outcome: Outcome::Failed(rendered(&files, &ds)),
            };
        }
    };
    let host_seconds = t.elapsed().as_secs_f64();
    VariantResult {
        variant: v.clone(),
        outcome: Outcome::Measured(Box::new(measured(out, preset, memory_error, host_seconds))),
    }
}

/// The bits an E0601 message says are needed (`… needs N bits of pixel
/// memory; …`).
fn needed_bits(message: &str) -> Option<u32> {
    let rest = &message[message.find("needs ")? + "needs ".len()..];
    let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
    digits.parse().ok()
}

fn measured(
    out: RenderOutput,
    preset: &Preset,
    memory_error: Option<String>,
    host_seconds: f64,
) -> Measured {
    let s = &out.stats;
    Measured {
        error: None,
        cost: Cost {
            shade_cycles: s.shade_cycles,
            light_cycles: s.light_cycles,
            raster_cycles: s.raster_cycles,
            select_cycles: s.select_cycles,
            imager_cycles: s.imager_cycles,
            frame_seconds: s.simulated_seconds,
            peak_bits: s.peak_bits,
            mem_bits: preset.mem_bits,
            fits: memory_error.is_none(),
            memory_error,
            host_seconds,
        },
        image: out.rgb8,
        pareto: false,
    }
}

/// The error a variant is ranked by on the Pareto front: mean steps
/// (infinite without a reference, so nothing is ranked then).
pub fn rank_error(m: &Measured) -> f64 {
    m.error.as_ref().map_or(f64::INFINITY, |e| e.all.mean)
}

/// Marks the Pareto-optimal variants among those that fit and were measured
/// against a reference: none other has no more mean error and no more shading
/// cycles, and less of one.
pub fn mark_pareto(results: &mut [VariantResult]) {
    let pts: Vec<Option<(f64, u64)>> = results
        .iter()
        .map(|r| {
            r.measured()
                .filter(|m| m.cost.fits && m.error.is_some())
                .map(|m| (rank_error(m), m.cost.shade_cycles))
        })
        .collect();
    for (i, r) in results.iter_mut().enumerate() {
        let Outcome::Measured(m) = &mut r.outcome else {
            continue;
        };
        m.pareto = pts[i].is_some_and(|(e, c)| {
            !pts.iter().enumerate().any(|(j, q)| {
                j != i && q.is_some_and(|(e2, c2)| e2 <= e && c2 <= c && (e2 < e || c2 < c))
            })
        });
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_bits_e0601_names() {
        let m = "`plastic` needs 2187 bits of pixel memory; the `pixelflow` preset has 2048";
        assert_eq!(super::needed_bits(m), Some(2187));
        assert_eq!(super::needed_bits("no figure"), None);
    }
}
