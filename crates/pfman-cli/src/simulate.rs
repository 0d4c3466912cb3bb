//! `pfman simulate [SCENE.rib] [-o OUT.png] [--preset NAME] [--stats]
//! [--stats-format json] [--debug-pixel X,Y] [--bit-depth 8|16] [--float-format eEmM]
//! [--compare-reference] [--watch]`: renders a scene with the PixelFlow pipeline
//! (`pfman-render`) on the simulated array and writes the image as a PNG. With no
//! scene, renders the built-in demo (`fixtures/scenes/demo.rib`, embedded, with the
//! standard shaders) to `pfman.png`. On a terminal, a progress bar on stderr
//! counts the regions done. `--watch` renders again whenever the scene or a
//! `.pf` file of its shader folders changes (polled), through
//! `pfman_render::Incremental`: only the regions whose inputs changed run.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

use pfman_cli::codes::{ARG as E_ARG, OUTPUT as E_OUTPUT};
use pfman_cli::report::{
    ColorChoice, MaxDiagnostics, MessageFormat, Reporter, fail, to_stderr, to_stdout,
};
use pfman_diag::{Diagnostic, Files};
use pfman_hir::sources::ShaderSources;
use pfman_render::{Incremental, RenderOptions, RenderOutput, Stats};

/// The built-in demo scene.
const DEMO: &str = include_str!("../../../fixtures/scenes/demo.rib");

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum StatsFormat {
    Human,
    Json,
}

#[derive(clap::Args)]
pub struct SimulateArgs {
    /// The scene (.rib); without one, the built-in demo.
    pub scene: Option<PathBuf>,
    /// The PNG to write (default: the scene's name with .png, or pfman.png).
    #[arg(short = 'o', long = "output", value_name = "FILE.png")]
    pub output: Option<PathBuf>,
    /// Machine preset: pixelflow or pxpl5.
    #[arg(long, default_value = "pixelflow")]
    pub preset: String,
    /// Override a preset figure, e.g. `--set mem_bits=4096` (repeatable; keys:
    /// cols, rows, mem_bits, backing_bits, alu_width, clock_hz).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Print what the render cost (shaders compiled, instructions, cycles, time).
    #[arg(long)]
    pub stats: bool,
    /// How --stats prints: human or json (json implies --stats).
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub stats_format: Option<StatsFormat>,
    /// Print what the shaders' printf calls print at this pixel (x from the
    /// left, y from the top), for every sample pass that covers it.
    #[arg(long, value_name = "X,Y")]
    pub debug_pixel: Option<String>,
    /// Bits per channel of the PNG: 8 or 16.
    #[arg(long, default_value = "8", value_name = "BITS")]
    pub bit_depth: u8,
    /// The largest error automatic `fixed` formats may add to a surface's
    /// px_rc_ci and px_rc_oi (default: half a step of the PNG's bit depth).
    #[arg(long, value_name = "E", allow_hyphen_values = true)]
    pub max_error: Option<String>,
    /// No progress bar, even on a terminal.
    #[arg(long)]
    pub no_progress: bool,
    /// The format the shaders' `float` lowers to, eEmM (e8m23 = IEEE single,
    /// the default; e8m16, e8m10, e5m10, …): cheaper, less accurate shading.
    #[arg(long, value_name = "eEmM")]
    pub float_format: Option<String>,
    /// Also render the scene with the f64 reference renderer and report the
    /// image's error against it (in 1/255 steps; with the stats in JSON).
    #[arg(long)]
    pub compare_reference: bool,
    /// Render again whenever the scene or a shader file of its folders
    /// changes, re-running only the regions whose inputs changed (Ctrl-C
    /// stops).
    #[arg(long)]
    pub watch: bool,
    /// With --watch: stop after this many renders (for tests).
    #[arg(long, hide = true, value_name = "N")]
    pub watch_renders: Option<u32>,
    #[command(flatten)]
    pub limit: MaxDiagnostics,
}

pub fn main(args: SimulateArgs) -> ExitCode {
    if args.watch {
        return watch(&args);
    }
    let mut files = Files::new();
    match run(&args, &mut files, None) {
        Ok(()) => ExitCode::SUCCESS,
        Err(diags) => fail(&files, &diags, args.limit),
    }
}

/// How often `--watch` looks at the files.
const POLL: std::time::Duration = std::time::Duration::from_millis(200);

/// `--watch`: renders, then waits for the scene or a `.pf` file of its shader
/// folders to change (a poll of their sizes and times), and renders again with
/// the same [`Incremental`] renderer. A render that fails is reported and the
/// watch goes on.
fn watch(args: &SimulateArgs) -> ExitCode {
    let Some(path) = args.scene.clone() else {
        let d = Diagnostic::error(E_ARG, "--watch needs a scene file to watch")
            .with_help("give the scene: `pfman simulate SCENE.rib --watch`");
        return fail(&Files::new(), &[d], args.limit);
    };
    let mut inc = Incremental::new();
    let mut dirs: Vec<PathBuf> = Vec::new();
    let mut renders = 0u32;
    loop {
        // what the render reads, looked at before it reads it: an edit made
        // while it runs is seen by the next poll
        if let Ok(scene) = pfman_scene::parse_scene_file(&path, &mut Files::new()) {
            dirs = scene.shader_dirs();
        }
        let seen = snapshot(&path, &dirs);
        let mut files = Files::new();
        if let Err(diags) = run(args, &mut files, Some(&mut inc)) {
            let _ = fail(&files, &diags, args.limit);
        }
        renders += 1;
        if args.watch_renders.is_some_and(|n| renders >= n) {
            return ExitCode::SUCCESS;
        }
        to_stderr(&format!(
            "watching {} and its shader folders for changes (Ctrl-C stops)\n",
            path.display()
        ));
        while snapshot(&path, &dirs) == seen {
            std::thread::sleep(POLL);
        }
    }
}

/// The size and modification time of the scene and of every `.pf` file in
/// `dirs` (a file that cannot be read: `None`).
fn snapshot(
    scene: &Path,
    dirs: &[PathBuf],
) -> Vec<(PathBuf, Option<(u64, std::time::SystemTime)>)> {
    let stamp = |p: &Path| {
        std::fs::metadata(p)
            .ok()
            .and_then(|m| Some((m.len(), m.modified().ok()?)))
    };
    let mut out = vec![(scene.to_path_buf(), stamp(scene))];
    for dir in dirs {
        let Ok(rd) = std::fs::read_dir(dir) else {
            continue;
        };
        let mut paths: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "pf"))
            .collect();
        paths.sort();
        out.extend(paths.into_iter().map(|p| {
            let s = stamp(&p);
            (p, s)
        }));
    }
    out
}

/// One render of the scene `args` names (with `inc`, an incremental one):
/// the PNG written, the warnings, `printf` output and figures printed.
fn run(
    args: &SimulateArgs,
    files: &mut Files,
    inc: Option<&mut Incremental>,
) -> Result<(), Vec<Diagnostic>> {
    let preset = pfman_cli::machine(&args.preset, &args.overrides).map_err(|d| vec![*d])?;
    let (scene, default_out) = match &args.scene {
        Some(path) => (
            pfman_scene::parse_scene_file(path, files)?,
            path.with_extension("png"),
        ),
        None => {
            let id = files.add("<builtin>/demo.rib", DEMO);
            (
                pfman_scene::parse_scene(id, DEMO)?,
                PathBuf::from("pfman.png"),
            )
        }
    };
    let shaders = match &args.scene {
        Some(_) => ShaderSources::for_dirs(&scene.shader_dirs()),
        None => ShaderSources::standard(),
    };
    if args.bit_depth != 8 && args.bit_depth != 16 {
        return Err(vec![
            Diagnostic::error(
                E_ARG,
                format!(
                    "--bit-depth {} is not a PNG depth this writes",
                    args.bit_depth
                ),
            )
            .with_help("use --bit-depth 8 (the default) or --bit-depth 16"),
        ]);
    }
    let mut options = RenderOptions::default();
    if let Some(f) = &args.float_format {
        options.float_format = Some(pfman_cli::float_format(f).map_err(|d| vec![*d])?);
    }
    let max_error = pfman_cli::max_error(args.max_error.as_deref()).map_err(|d| vec![*d])?;
    options.max_error =
        Some(max_error.unwrap_or(0.5 / (2f64.powi(i32::from(args.bit_depth)) - 1.0)));
    if let Some(p) = &args.debug_pixel {
        let (x, y) = pfman_cli::xy_pair(p, "--debug-pixel").map_err(|d| vec![*d])?;
        let (w, h) = (scene.camera.width, scene.camera.height);
        if x < 0 || y < 0 || x >= i64::from(w) || y >= i64::from(h) {
            return Err(vec![
                Diagnostic::error(
                    E_ARG,
                    format!("--debug-pixel {x},{y} is outside the {w}x{h} image"),
                )
                .with_help(format!(
                    "give a pixel with 0 <= x < {w} and 0 <= y < {h}, counted from the top-left"
                )),
            ]);
        }
        options.debug_pixel = Some((x as u32, y as u32));
    }
    let progress = !args.no_progress && std::io::stderr().is_terminal();
    if progress {
        options.progress = Some(Arc::new(|done, total| {
            let width = 30;
            let filled = done * width / total.max(1);
            to_stderr(&format!(
                "\rrendering [{}{}] {done}/{total} regions",
                "#".repeat(filled),
                ".".repeat(width - filled)
            ));
        }));
    }
    // a folder that does not exist is known before the render, not after it
    let out = args.output.clone().unwrap_or(default_out);
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty())
        && !dir.is_dir()
    {
        return Err(vec![
            Diagnostic::error(
                E_OUTPUT,
                format!(
                    "cannot write {}: the folder {} does not exist",
                    out.display(),
                    dir.display()
                ),
            )
            .with_help("create the folder, or choose another path with -o"),
        ]);
    }
    let incremental = inc.is_some();
    // the simulator's own count of the regions it ran for this render
    let started = pfman_sim::regions_started();
    let frame = match inc {
        Some(inc) => inc.render(&scene, &shaders, &preset, files, &options),
        None => pfman_render::render_with(&scene, &shaders, &preset, files, &options),
    };
    let started = pfman_sim::regions_started() - started;
    if progress {
        // clear the bar's line
        to_stderr(&format!("\r{:60}\r", ""));
    }
    let frame = frame?;
    let mut reporter = warnings(args);
    for d in &frame.warnings {
        reporter.emit(files, d);
    }
    reporter.finish();
    write_png(&out, &frame, args.bit_depth).map_err(|m| {
        vec![
            Diagnostic::error(E_OUTPUT, format!("cannot write {}: {m}", out.display())).with_help(
                "check that the folder exists and is writable, or choose another path with -o",
            ),
        ]
    })?;
    let format = args
        .stats_format
        .or(args.stats.then_some(StatsFormat::Human));
    if let Some((x, y)) = options.debug_pixel {
        let mut t = format!("printf at pixel {x},{y}:");
        if frame.debug_trace.is_empty() {
            t.push_str(" nothing (no printf ran on this pixel)\n");
        } else {
            t.push('\n');
            for line in &frame.debug_trace {
                t.push_str("  ");
                t.push_str(line);
                t.push('\n');
            }
        }
        to_stdout(&t);
    }
    let accuracy = args
        .compare_reference
        .then(|| pfman_accuracy::against_reference(&scene, &shaders, &frame.rgb8));
    let accuracy_text = match &accuracy {
        None => String::new(),
        Some(Ok(e)) => pfman_accuracy::error_text(e),
        Some(Err(m)) => format!("the reference renderer could not render the scene: {m}\n"),
    };
    let text = match format {
        Some(StatsFormat::Json) => {
            let j = stats_json(&frame);
            match &accuracy {
                None => j,
                Some(a) => {
                    let a = match a {
                        Ok(e) => pfman_accuracy::report::error_json(e),
                        Err(m) => serde_json::json!({ "failed": m }),
                    };
                    let body = j.trim_end();
                    let body = body.strip_suffix('}').unwrap_or(body);
                    format!("{body},\"accuracy\":{a}}}\n")
                }
            }
        }
        Some(StatsFormat::Human) => {
            format!(
                "wrote {} ({}x{})\n{}",
                out.display(),
                frame.width,
                frame.height,
                stats_human(&frame.stats, preset.mem_bits, started)
            ) + &accuracy_text
        }
        None if incremental => format!(
            "wrote {} ({}x{}): {} ran, {} reused (unchanged since the last render)\n",
            out.display(),
            frame.width,
            frame.height,
            plural(frame.stats.regions_run, "region", "regions"),
            frame.stats.regions_reused
        ),
        None => format!(
            "wrote {} ({}x{})\n{accuracy_text}",
            out.display(),
            frame.width,
            frame.height
        ),
    };
    to_stdout(&text);
    Ok(())
}

/// Where the warnings of a render that finished go: stderr, for people, at most
/// `--max-diagnostics` per file.
fn warnings(args: &SimulateArgs) -> Reporter {
    Reporter::new(MessageFormat::Human, ColorChoice::Never).with_max(args.limit.max_diagnostics)
}

fn write_png(path: &Path, frame: &RenderOutput, bits: u8) -> Result<(), String> {
    let f = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), frame.width, frame.height);
    enc.set_color(png::ColorType::Rgb);
    let mut w;
    if bits == 16 {
        enc.set_depth(png::BitDepth::Sixteen);
        w = enc.write_header().map_err(|e| e.to_string())?;
        // PNG stores 16-bit samples big-endian
        let data: Vec<u8> = frame.rgb16.iter().flat_map(|v| v.to_be_bytes()).collect();
        w.write_image_data(&data).map_err(|e| e.to_string())?;
    } else {
        enc.set_depth(png::BitDepth::Eight);
        w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(&frame.rgb8).map_err(|e| e.to_string())?;
    }
    w.finish().map_err(|e| e.to_string())
}

fn plural(n: impl Into<u64>, one: &str, many: &str) -> String {
    let n = n.into();
    format!("{n} {}", if n == 1 { one } else { many })
}

/// `--stats`: what was compiled, then per stage what ran and what it cost.
fn stats_human(s: &Stats, mem_bits: u32, started: u64) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "compiled: {} ({}); {} ({}); {}\n",
        plural(s.shaders_compiled.len() as u64, "shader", "shaders"),
        s.shaders_compiled.join(", "),
        plural(s.functions_compiled as u64, "function", "functions"),
        s.functions.join(", "),
        plural(s.streams_emitted as u64, "stream", "streams"),
    ));
    out.push_str(&format!(
        "read: {} of {} searched (the rest only scanned for names): {}; checked {}: {}\n",
        plural(s.files_read.len() as u64, "shader file", "shader files"),
        s.files_indexed,
        s.files_read.join(", "),
        plural(s.functions_checked.len() as u64, "function", "functions"),
        s.functions_checked.join(", "),
    ));
    out.push_str(&format!(
        "{:<8} {:<44} {:>13} {:>13}\n",
        "stage", "what ran", "instructions", "cycles"
    ));
    let passes = s.regions_shaded as u64 * u64::from(s.samples.max(1));
    let rows = [
        (
            "raster",
            format!(
                "{} of {}, {} each",
                plural(s.regions_shaded as u64, "region", "regions"),
                s.regions,
                plural(s.samples.max(1), "sample pass", "sample passes")
            ),
            s.raster_instructions,
            s.raster_cycles,
        ),
        (
            "select",
            format!("{} pixel selections", s.shade_runs),
            s.select_instructions,
            s.select_cycles,
        ),
        (
            "shade",
            format!(
                "{} in {}, {}",
                plural(s.shade_runs, "surface run", "surface runs"),
                plural(passes, "pass", "passes"),
                plural(s.light_runs, "light body", "light bodies")
            ),
            s.shade_instructions,
            s.shade_cycles,
        ),
        (
            "imager",
            if s.imager_runs == 0 {
                "none in the scene: not run".to_string()
            } else {
                plural(s.imager_runs, "region", "regions")
            },
            s.imager_instructions,
            s.imager_cycles,
        ),
    ];
    let (mut ti, mut tc) = (0u64, 0u64);
    for (stage, what, instrs, cycles) in rows {
        ti += instrs;
        tc += cycles;
        out.push_str(&format!(
            "{stage:<8} {what:<44} {instrs:>13} {cycles:>13}\n"
        ));
    }
    out.push_str(&format!("{:<8} {:<44} {ti:>13} {tc:>13}\n", "total", ""));
    out.push_str(&format!(
        "light stage (within shade): {} instructions, {} cycles\n",
        s.light_instructions, s.light_cycles
    ));
    out.push_str(&format!(
        "skipped (no pixel enabled): {} instructions, {} cycles not spent\n",
        s.skipped_instructions, s.skipped_cycles
    ));
    out.push_str(&format!(
        "executor kernels (host): {} fused, {} staged (slow path), {} other\n",
        s.fused_instructions,
        s.staged_instructions,
        s.instructions
            .saturating_sub(s.fused_instructions + s.staged_instructions)
    ));
    // lights the host left out, by light and reason
    // (light, shader, reason, the (region, primitive) pairs)
    type Skips<'a> = Vec<(usize, &'a str, &'a str, Vec<(usize, usize)>)>;
    let mut skips: Skips<'_> = Vec::new();
    for k in &s.lights_not_emitted {
        match skips.iter_mut().find(|x| x.0 == k.light && x.2 == k.reason) {
            Some(x) => x.3.push((k.region, k.primitive)),
            None => skips.push((k.light, &k.shader, &k.reason, vec![(k.region, k.primitive)])),
        }
    }
    for (light, shader, reason, at) in skips {
        let mut regions: Vec<usize> = at.iter().map(|a| a.0).collect();
        regions.dedup();
        out.push_str(&format!(
            "not emitted: light {light} (`{shader}`) in {} ({}): {reason}\n",
            plural(regions.len() as u64, "region", "regions"),
            plural(
                at.len() as u64,
                "region × instance pair",
                "region × instance pairs"
            ),
        ));
    }
    out.push_str(&fields_not_rasterized(s));
    out.push_str(&reuse(s, started));
    out.push_str(&format!(
        "non-finite colors:    {} (NaN or infinite px_rc_ci/px_rc_oi, written as 0)\n",
        plural(s.nonfinite_pixels, "pixel", "pixels")
    ));
    out.push_str(&format!(
        "simulated frame time: {:.6} s at {} MHz ({})\n\
         peak pixel memory:    {} of {mem_bits} bits\n\
         host time:            {:.3} s\n",
        s.simulated_seconds,
        s.clock_hz as f64 / 1e6,
        s.preset,
        s.peak_bits,
        s.host_seconds,
    ));
    out
}

/// `--stats`' lines for the values the rasterizer left out: one per value
/// and reason, with the shaders and the regions.
fn fields_not_rasterized(s: &Stats) -> String {
    // (reason, shaders, regions, region × primitive pairs)
    type Skips<'a> = Vec<(&'a str, Vec<&'a str>, Vec<usize>, u64)>;
    let mut skips: Skips<'_> = Vec::new();
    for k in &s.fields_not_rasterized {
        let at = match skips.iter_mut().position(|x| x.0 == k.reason) {
            Some(i) => i,
            None => {
                skips.push((&k.reason, Vec::new(), Vec::new(), 0));
                skips.len() - 1
            }
        };
        let x = &mut skips[at];
        if !x.1.contains(&k.shader.as_str()) {
            x.1.push(&k.shader);
        }
        if !x.2.contains(&k.region) {
            x.2.push(k.region);
        }
        x.3 += 1;
    }
    let mut out = String::new();
    for (reason, shaders, regions, pairs) in skips {
        out.push_str(&format!(
            "not rasterized: {reason} ({}) in {} ({})\n",
            shaders
                .iter()
                .map(|n| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", "),
            plural(regions.len() as u64, "region", "regions"),
            plural(pairs, "region × instance pair", "region × instance pairs"),
        ));
    }
    out
}

/// `--stats`' lines for an incremental render: which regions ran again and
/// why, which were reused; `started`: the regions the simulator started.
fn reuse(s: &Stats, started: u64) -> String {
    if s.region_reuse.is_empty() {
        return String::new();
    }
    let mut out = format!(
        "regions run: {} ran, {} reused (the simulator started {})\n",
        s.regions_run,
        s.regions_reused,
        plural(started, "region", "regions")
    );
    // (reused, reason, regions), in the order first seen
    let mut groups: Vec<(bool, &str, Vec<String>)> = Vec::new();
    for k in &s.region_reuse {
        match groups
            .iter_mut()
            .find(|g| g.0 == k.reused && g.1 == k.reason)
        {
            Some(g) => g.2.push(k.region.to_string()),
            None => groups.push((k.reused, &k.reason, vec![k.region.to_string()])),
        }
    }
    for (reused, reason, regions) in groups {
        out.push_str(&format!(
            "{}: {reason} ({}: {})\n",
            if reused { "reused" } else { "ran again" },
            plural(regions.len() as u64, "region", "regions"),
            regions.join(", ")
        ));
    }
    out
}

fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn stats_json(frame: &RenderOutput) -> String {
    let s = &frame.stats;
    let names: Vec<String> = s.shaders_compiled.iter().map(|n| json_string(n)).collect();
    format!(
        "{{\"width\":{},\"height\":{},\"preset\":{},\"clock_hz\":{},\"shaders_compiled\":[{}],\
         \"functions_compiled\":{},\"functions\":[{}],\"files_indexed\":{},\"files_read\":[{}],\"functions_checked\":[{}],\"streams_emitted\":{},\"regions\":{},\"regions_shaded\":{},\
         \"instructions\":{},\"cycles\":{{\"raster\":{},\"select\":{},\"shade\":{},\"imager\":{}}},\
         \"instructions_by_stage\":{{\"raster\":{},\"select\":{},\"shade\":{},\"imager\":{}}},\
         \"samples\":{},\"shade_runs\":{},\"light_runs\":{},\"lights_not_emitted\":[{}],\"fields_not_rasterized\":[{}],\"light\":{{\"instructions\":{},\"cycles\":{}}},\"skipped\":{{\"instructions\":{},\"cycles\":{}}},\"executor\":{{\"fused\":{},\"staged\":{},\"other\":{}}},\"imager_runs\":{},\"regions_run\":{},\"regions_reused\":{},\"region_reuse\":[{}],\"region_cycles\":[{}],\"peak_bits\":{},\
         \"nonfinite_pixels\":{},\"simulated_seconds\":{},\"host_seconds\":{}}}\n",
        frame.width,
        frame.height,
        json_string(&s.preset),
        s.clock_hz,
        names.join(","),
        s.functions_compiled,
        s.functions
            .iter()
            .map(|n| json_string(n))
            .collect::<Vec<_>>()
            .join(","),
        s.files_indexed,
        s.files_read
            .iter()
            .map(|n| json_string(n))
            .collect::<Vec<_>>()
            .join(","),
        s.functions_checked
            .iter()
            .map(|n| json_string(n))
            .collect::<Vec<_>>()
            .join(","),
        s.streams_emitted,
        s.regions,
        s.regions_shaded,
        s.instructions,
        s.raster_cycles,
        s.select_cycles,
        s.shade_cycles,
        s.imager_cycles,
        s.raster_instructions,
        s.select_instructions,
        s.shade_instructions,
        s.imager_instructions,
        s.samples,
        s.shade_runs,
        s.light_runs,
        s.lights_not_emitted
            .iter()
            .map(|k| format!(
                "{{\"region\":{},\"primitive\":{},\"light\":{},\"shader\":{},\"reason\":{}}}",
                k.region,
                k.primitive,
                k.light,
                json_string(&k.shader),
                json_string(&k.reason)
            ))
            .collect::<Vec<_>>()
            .join(","),
        s.fields_not_rasterized
            .iter()
            .map(|k| format!(
                "{{\"region\":{},\"primitive\":{},\"field\":{},\"shader\":{},\"reason\":{}}}",
                k.region,
                k.primitive,
                json_string(&k.field),
                json_string(&k.shader),
                json_string(&k.reason)
            ))
            .collect::<Vec<_>>()
            .join(","),
        s.light_instructions,
        s.light_cycles,
        s.skipped_instructions,
        s.skipped_cycles,
        s.fused_instructions,
        s.staged_instructions,
        s.instructions
            .saturating_sub(s.fused_instructions + s.staged_instructions),
        s.imager_runs,
        s.regions_run,
        s.regions_reused,
        s.region_reuse
            .iter()
            .map(|k| format!(
                "{{\"region\":{},\"reused\":{},\"reason\":{}}}",
                k.region,
                k.reused,
                json_string(&k.reason)
            ))
            .collect::<Vec<_>>()
            .join(","),
        s.region_cycles
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(","),
        s.peak_bits,
        s.nonfinite_pixels,
        s.simulated_seconds,
        s.host_seconds,
    )
}
