//! pfman-accuracy: what accuracy costs in time.
//!
//! Owns precision variants of a scene's shaders ([`Variant`]: the float format
//! `float` lowers to; automatic fixed formats have a hook, not yet an axis),
//! the sweep that renders each with pfman-render on the simulator and the
//! unmodified shaders once with pfman-ref in f64 ([`sweep()`]), the figures
//! (errors in 1/255 steps, PSNR, the share of pixels off by more than a step, per
//! channel; shading cycles by stage, simulated frame time, peak pixel memory and
//! whether it fits, host time), the Pareto front ([`sweep::mark_pareto`]), and
//! the outputs: tables ([`report`]: terminal, Markdown, CSV, JSON), plots of
//! error against cycles and memory ([`plot`]: SVG, PNG with a bundled font),
//! each variant's image and error heat map ([`measure::heat_map`]);
//! [`write_outputs`] writes them all into a folder.
//!
//! It knows the language only through the knobs the code generator exposes
//! (pfman-render's `RenderOptions`).

pub mod measure;
pub mod plot;
pub mod report;
pub mod sweep;
pub mod variant;

use std::path::{Path, PathBuf};

pub use sweep::{Cost, Measured, Outcome, Sweep, SweepOptions, VariantResult, sweep};
pub use variant::{Variant, default_variants, parse_float, parse_variants};

/// The error figures of a rendered RGB8 image against the f64 reference
/// renderer's image of the same scene and shaders (what `pfman simulate
/// --compare-reference` reports), or why the reference could not render.
pub fn against_reference(
    scene: &pfman_scene::Scene,
    shaders: &pfman_hir::sources::ShaderSources,
    rgb8: &[u8],
) -> Result<measure::ErrorFigures, String> {
    let reference = pfman_ref::render(scene, shaders).map_err(|e| e.message)?;
    measure::compare(rgb8, &reference.to_rgb8())
        .ok_or_else(|| "the reference image has another size".to_string())
}

/// The error figures in lines for people (`pfman simulate --compare-reference`).
pub fn error_text(e: &measure::ErrorFigures) -> String {
    let psnr = |p: f64| {
        if p.is_infinite() {
            "inf".to_string()
        } else {
            format!("{p:.2}")
        }
    };
    let mut t = format!(
        "against the f64 reference (pfman-ref): max {} steps of 1/255, mean {:.3}, PSNR {} dB, \
         {:.2}% of pixels off by more than one step\n",
        e.all.max,
        e.all.mean,
        psnr(e.all.psnr),
        100.0 * e.share_over_one
    );
    if e.channels_differ() {
        for (n, c) in ["red", "green", "blue"].iter().zip(&e.channels) {
            t.push_str(&format!(
                "  {n}: max {}, mean {:.3}, PSNR {} dB\n",
                c.max,
                c.mean,
                psnr(c.psnr)
            ));
        }
    }
    t
}

/// A file that could not be written, and why.
#[derive(Debug)]
pub struct WriteError {
    pub path: PathBuf,
    pub message: String,
}

/// A file name for a variant's name (letters, digits, `-`, `_`, `.` kept).
pub fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes the sweep into `dir` (which must exist): `tradeoff.md`,
/// `tradeoff.csv`, `tradeoff.json`, the plots `error-vs-cycles` and
/// `error-vs-bits` (`.svg`, `.png`), `reference.png`, and per variant
/// `NAME.png` (its image) and `NAME-error.png` (its heat map). Returns the
/// paths written, in that order.
pub fn write_outputs(s: &Sweep, dir: &Path) -> Result<Vec<PathBuf>, WriteError> {
    let mut written = Vec::new();
    let put = |name: String, bytes: Vec<u8>, written: &mut Vec<PathBuf>| {
        let path = dir.join(name);
        std::fs::write(&path, bytes).map_err(|e| WriteError {
            path: path.clone(),
            message: e.to_string(),
        })?;
        written.push(path);
        Ok::<(), WriteError>(())
    };
    let md = report::table_markdown(s).into_bytes();
    put("tradeoff.md".into(), md, &mut written)?;
    put(
        "tradeoff.csv".into(),
        report::table_csv(s).into_bytes(),
        &mut written,
    )?;
    let json = serde_json::to_string_pretty(&report::sweep_json(s)).unwrap_or_default();
    put(
        "tradeoff.json".into(),
        (json + "\n").into_bytes(),
        &mut written,
    )?;
    let err = |path: &Path, message: String| WriteError {
        path: path.to_path_buf(),
        message,
    };
    for axis in [plot::CostAxis::ShadeCycles, plot::CostAxis::PeakBits] {
        let svg_path = dir.join(format!("{}.svg", axis.stem()));
        let svg = plot::svg(s, axis).map_err(|m| err(&svg_path, m))?;
        put(
            format!("{}.svg", axis.stem()),
            svg.into_bytes(),
            &mut written,
        )?;
        let png_path = dir.join(format!("{}.png", axis.stem()));
        let (w, h, rgb) = plot::raster(s, axis).map_err(|m| err(&png_path, m))?;
        measure::write_png(&png_path, w, h, &rgb).map_err(|e| err(&png_path, e.to_string()))?;
        written.push(png_path);
    }
    let png = |path: PathBuf, rgb: &[u8], written: &mut Vec<PathBuf>| {
        measure::write_png(&path, s.width, s.height, rgb).map_err(|e| err(&path, e.to_string()))?;
        written.push(path);
        Ok::<(), WriteError>(())
    };
    if let Ok(r) = &s.reference {
        png(dir.join("reference.png"), r, &mut written)?;
    }
    for r in &s.results {
        let Some(m) = r.measured() else { continue };
        let stem = file_stem(&r.variant.name);
        png(dir.join(format!("{stem}.png")), &m.image, &mut written)?;
        if let Ok(reference) = &s.reference {
            let heat = measure::heat_map(&m.image, reference);
            png(dir.join(format!("{stem}-error.png")), &heat, &mut written)?;
        }
    }
    Ok(written)
}
