//! `pfman emit SHADER.pf --shader NAME [--preset P] [--max-error E]
//! [--explain-formats]`: compiles one shading function with its default parameter
//! values and the standard G-buffer layout and prints its instruction stream
//! (`.pfs` text) with the host program and figures; `--explain-formats` first
//! prints the automatic `fixed` formats chosen and why.

use std::path::PathBuf;
use std::process::ExitCode;

use pfman_cli::report::{ColorChoice, MaxDiagnostics, MessageFormat, Reporter, fail, to_stdout};
use pfman_codegen::{ContextLayout, UniformArgs, compile_shader, find_function};
use pfman_diag::{Diagnostic, Files};
use pfman_hir::{Database, Program, SourceFile};

#[derive(clap::Args)]
pub struct EmitArgs {
    /// The shader source (.pf).
    pub file: PathBuf,
    /// The shading function to compile.
    #[arg(long)]
    pub shader: String,
    /// Machine preset: pixelflow or pxpl5.
    #[arg(long, default_value = "pixelflow")]
    pub preset: String,
    /// Override a preset figure, e.g. `--set mem_bits=4096` (repeatable; keys:
    /// cols, rows, mem_bits, backing_bits, alu_width, clock_hz).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Also print the host program.
    #[arg(long)]
    pub ir: bool,
    /// The format `float` lowers to, eEmM (e8m23 = IEEE single, the default).
    #[arg(long, value_name = "eEmM")]
    pub float_format: Option<String>,
    /// The largest error automatic `fixed` formats may add to px_rc_ci and
    /// px_rc_oi (default: half a step of an 8-bit image, 0.5/255).
    #[arg(long, value_name = "E", allow_hyphen_values = true)]
    pub max_error: Option<String>,
    /// Print a table of the automatic `fixed` values: range, chosen format, bits
    /// and share of the output error.
    #[arg(long)]
    pub explain_formats: bool,
    #[command(flatten)]
    pub limit: MaxDiagnostics,
}

pub fn main(args: EmitArgs) -> ExitCode {
    let mut files = Files::new();
    let preset = match pfman_cli::machine(&args.preset, &args.overrides) {
        Ok(p) => p,
        Err(d) => return fail(&files, &[*d], args.limit),
    };
    let float_format = match args.float_format.as_deref().map(pfman_cli::float_format) {
        None => pfman_sim::FloatFmt::SINGLE,
        Some(Ok(f)) => f,
        Some(Err(d)) => return fail(&files, &[*d], args.limit),
    };
    let max_error = match pfman_cli::max_error(args.max_error.as_deref()) {
        Ok(m) => m,
        Err(d) => return fail(&files, &[*d], args.limit),
    };
    let id = match pfman_cli::files::read_source(&mut files, &args.file) {
        Ok(id) => id,
        Err(d) => return fail(&files, &[*d], args.limit),
    };
    let name = files.name(id).unwrap_or_default().to_string();
    let text = files.text(id).unwrap_or_default().to_string();
    let db = Database::new();
    let file = SourceFile::new(&db, name.clone(), text);
    let program = Program::new(&db, vec![file]);
    let ids = |f: SourceFile| (f == file).then_some(id);
    let Some(index) = find_function(&db, file, &args.shader) else {
        return fail(
            &files,
            &[no_such_function(&db, file, &name, &args.shader)],
            args.limit,
        );
    };
    let unit = match compile_shader(&db, program, file, index) {
        Ok(u) => u,
        Err(ds) => {
            let ds: Vec<Diagnostic> = ds.iter().map(|d| d.to_diagnostic(&db, &ids)).collect();
            return fail(&files, &ds, args.limit);
        }
    };
    // errors elsewhere in the file did not stop this shader: say so
    let reached = pfman_codegen::reach(&db, program, file, index).items();
    let unused = pfman_render::unused_with_errors(
        &db,
        program,
        &reached,
        &ids,
        &format!("`{}`", args.shader),
    );
    if !unused.is_empty() {
        let mut r = Reporter::new(MessageFormat::Human, ColorChoice::Never)
            .with_max(args.limit.max_diagnostics);
        for d in &unused {
            r.emit(&files, d);
        }
        r.finish();
    }
    let layout = ContextLayout::standard();
    let mut opts = pfman_codegen::EmitOptions {
        float_format,
        max_error,
        ..pfman_codegen::EmitOptions::default()
    };
    let bound = max_error.unwrap_or(pfman_codegen::autofix::DEFAULT_MAX_ERROR);
    let explained = if args.explain_formats {
        match unit.explain_formats(&UniformArgs::new(), &layout, &preset, bound) {
            Ok(c) => Some(c),
            Err(d) => return fail(&files, &[d.to_diagnostic(&db, &ids)], args.limit),
        }
    } else {
        None
    };
    match unit.emit_with(&UniformArgs::new(), &layout, &preset, &mut opts) {
        Ok(e) => {
            let mut out = String::new();
            if let Some(c) = &explained {
                out.push_str(&pfman_codegen::autofix::explain_table(&unit.name, c));
            }
            if args.ir {
                out.push_str("; host program\n");
                for l in unit.ir_text().lines() {
                    out.push_str(&format!("; {l}\n"));
                }
            }
            out.push_str(&format!(
                "; {} `{}`: {} instructions, peak pixel memory {} of {} bits ({})\n",
                unit.kind.map_or("function", |k| k.as_str()),
                unit.name,
                e.stats.instructions,
                e.stats.peak_bits,
                preset.mem_bits,
                preset.name
            ));
            out.push_str(&pfman_sim::asm::print_stream(&e.stream));
            to_stdout(&out);
            ExitCode::SUCCESS
        }
        Err(d) => fail(&files, &[d.to_diagnostic(&db, &ids)], args.limit),
    }
}

/// E0907 for `--shader NAME` naming no function of `file`: the nearest name for a
/// typo, else the functions the file defines.
fn no_such_function(db: &Database, file: SourceFile, name: &str, wanted: &str) -> Diagnostic {
    let defined: Vec<String> = pfman_hir::queries::defined_functions(db, file)
        .into_iter()
        .filter_map(|i| pfman_hir::queries::fn_sig(db, file, i).map(|s| s.name.clone()))
        .collect();
    let names: Vec<&str> = defined.iter().map(String::as_str).collect();
    let help = if names.is_empty() {
        format!("`{name}` defines no function; give --shader the name of a shading function in it")
    } else {
        pfman_cli::did_you_mean(wanted, &names, &format!("the functions of `{name}`"))
    };
    Diagnostic::error(
        pfman_cli::codes::NO_SUCH_FUNCTION,
        format!("`{name}` defines no function `{wanted}`"),
    )
    .with_help(help)
}
