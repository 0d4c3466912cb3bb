//! `pfman tradeoff [SCENE.rib] [--shader NAME…] [--variants SPEC] [-o DIR]`:
//! what accuracy costs in time. Renders the scene once per precision variant on
//! the simulator and once with the f64 reference renderer (pfman-accuracy),
//! prints the table with the Pareto-optimal variants marked, and writes the
//! table (Markdown, CSV, JSON), the plots (SVG, PNG) and each variant's image
//! and error heat map into DIR. With no scene, the built-in demo.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use pfman_accuracy::{SweepOptions, report, sweep::surface_names};
use pfman_cli::codes::{ARG as E_ARG, OUTPUT as E_OUTPUT};
use pfman_cli::report::{MaxDiagnostics, fail, to_stderr, to_stdout};
use pfman_diag::{Diagnostic, Files};
use pfman_hir::sources::ShaderSources;

/// The built-in demo scene.
const DEMO: &str = include_str!("../../../fixtures/scenes/demo.rib");

#[derive(clap::Args)]
pub struct TradeoffArgs {
    /// The scene (`.rib`); the built-in demo when omitted.
    pub scene: Option<PathBuf>,
    /// The surface shaders the variants change, by name (repeatable); every
    /// shader the scene binds when omitted.
    #[arg(long = "shader", value_name = "NAME")]
    pub shaders: Vec<String>,
    /// The variants, comma-separated: float formats eEmM (e8m23 = IEEE single,
    /// e8m16, e8m10, e5m10, …), `fixed+K`/`fixed-K` (K more or fewer fraction
    /// bits in every fractional fixed format), knobs joined by `/`
    /// (`e8m16/fixed+2`), or `floats` (e8m23, e8m16, e8m12, e8m10, e8m7, e5m10).
    #[arg(long, default_value = "floats", value_name = "SPEC")]
    pub variants: String,
    /// The folder for the tables, plots and images (created if missing).
    #[arg(
        short = 'o',
        long = "output",
        default_value = "tradeoff",
        value_name = "DIR"
    )]
    pub output: PathBuf,
    /// The machine preset.
    #[arg(long, default_value = "pixelflow")]
    pub preset: String,
    /// Override a preset parameter (repeatable), e.g. `--set mem_bits=4096`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// No progress bar, even on a terminal.
    #[arg(long)]
    pub no_progress: bool,
    #[command(flatten)]
    pub limit: MaxDiagnostics,
}

pub fn main(args: TradeoffArgs) -> ExitCode {
    let mut files = Files::new();
    match run(&args, &mut files) {
        Ok(code) => code,
        Err(diags) => fail(&files, &diags, args.limit),
    }
}

fn run(args: &TradeoffArgs, files: &mut Files) -> Result<ExitCode, Vec<Diagnostic>> {
    let preset = pfman_cli::machine(&args.preset, &args.overrides).map_err(|d| vec![*d])?;
    let variants = pfman_accuracy::parse_variants(&args.variants).map_err(|m| {
        vec![
            Diagnostic::error(E_ARG, format!("--variants: {m}")).with_help(
                "list variants separated by commas, e.g. --variants e8m23,e8m16,e5m10,fixed+2",
            ),
        ]
    })?;
    let scene = match &args.scene {
        Some(path) => pfman_scene::parse_scene_file(path, files)?,
        None => {
            let id = files.add("<builtin>/demo.rib", DEMO);
            pfman_scene::parse_scene(id, DEMO)?
        }
    };
    let shaders = match &args.scene {
        Some(_) => ShaderSources::for_dirs(&scene.shader_dirs()),
        None => ShaderSources::standard(),
    };
    let bound = surface_names(&scene);
    for n in &args.shaders {
        if !bound.contains(n) {
            return Err(vec![
                Diagnostic::error(
                    E_ARG,
                    format!("--shader {n}: the scene binds no surface shader named `{n}`"),
                )
                .with_help(if bound.is_empty() {
                    "the scene binds no surface shader".to_string()
                } else {
                    format!("it binds: {}", bound.join(", "))
                }),
            ]);
        }
    }
    let dir = &args.output;
    std::fs::create_dir_all(dir).map_err(|e| {
        vec![
            Diagnostic::error(
                E_OUTPUT,
                format!("cannot create the folder {}: {e}", dir.display()),
            )
            .with_help("choose another folder with -o"),
        ]
    })?;
    let progress = !args.no_progress && std::io::stderr().is_terminal();
    let mut options = SweepOptions {
        shaders: args.shaders.clone(),
        ..SweepOptions::default()
    };
    if progress {
        to_stderr(&format!("rendering 0/{} variants", variants.len()));
        options.progress = Some(Arc::new(|done, total| {
            to_stderr(&format!("\rrendering {done}/{total} variants"));
        }));
    }
    let s = pfman_accuracy::sweep(&scene, &shaders, &preset, files, &variants, &options);
    if progress {
        to_stderr(&format!("\r{:40}\r", ""));
    }
    let s = s?;
    let written = pfman_accuracy::write_outputs(&s, dir).map_err(|e| {
        vec![
            Diagnostic::error(
                E_OUTPUT,
                format!("cannot write {}: {}", e.path.display(), e.message),
            )
            .with_help("check that the folder is writable, or choose another with -o"),
        ]
    })?;
    for r in &s.results {
        if let pfman_accuracy::Outcome::Failed(why) = &r.outcome {
            to_stderr(&format!("variant {} was not rendered:\n", r.variant.name));
            for w in why {
                to_stderr(w);
            }
        }
    }
    to_stdout(&report::table_text(&s));
    to_stdout(&format!(
        "wrote {} files to {} (tradeoff.md, tradeoff.csv, tradeoff.json, plots, images, heat maps)\n",
        written.len(),
        dir.display()
    ));
    let any = s.results.iter().any(|r| r.measured().is_some());
    Ok(if any {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
