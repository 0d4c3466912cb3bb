//! `pfman emit SHADER.pf --shader NAME [--preset P]`: compiles one shading
//! function with its default parameter values and the standard G-buffer layout and
//! prints its instruction stream (`.pfs` text) with the host program and figures.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use pfman_codegen::{ContextLayout, UniformArgs, compile_shader, find_function};
use pfman_diag::{Diagnostic, Files, render_human};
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
}

fn fail(files: &Files, diags: &[Diagnostic]) -> ExitCode {
    for d in diags {
        eprint!("{}", render_human(files, d, false));
    }
    ExitCode::from(1)
}

pub fn main(args: EmitArgs) -> ExitCode {
    let mut files = Files::new();
    let name = args.file.display().to_string();
    let text = match std::fs::read_to_string(&args.file) {
        Ok(t) => t,
        Err(e) => {
            let d = Diagnostic::error(
                pfman_cli::codes::UNREADABLE,
                format!("cannot read `{name}`: {e}"),
            )
            .with_help("check the path");
            return fail(&files, &[d]);
        }
    };
    let preset = match pfman_cli::machine(&args.preset, &args.overrides) {
        Ok(p) => p,
        Err(d) => return fail(&files, &[*d]),
    };
    let id = files.add(name.clone(), text.clone());
    let db = Database::new();
    let file = SourceFile::new(&db, name.clone(), text);
    let program = Program::new(&db, vec![file]);
    let ids = |f: SourceFile| (f == file).then_some(id);
    let Some(index) = find_function(&db, file, &args.shader) else {
        let d = Diagnostic::error(
            pfman_codegen::E_BINDING,
            format!("`{name}` defines no function `{}`", args.shader),
        )
        .with_help("name a shading function defined in the file with --shader");
        return fail(&files, &[d]);
    };
    let unit = match compile_shader(&db, program, file, index) {
        Ok(u) => u,
        Err(ds) => {
            let ds: Vec<Diagnostic> = ds.iter().map(|d| d.to_diagnostic(&db, &ids)).collect();
            return fail(&files, &ds);
        }
    };
    match unit.emit(&UniformArgs::new(), &ContextLayout::standard(), &preset) {
        Ok(e) => {
            let mut out = String::new();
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
            // a closed pipe (`| head`) is not an error worth reporting
            let _ = std::io::stdout().lock().write_all(out.as_bytes());
            ExitCode::SUCCESS
        }
        Err(d) => fail(&files, &[d.to_diagnostic(&db, &ids)]),
    }
}
