//! `pfman run FILE.pfs`: assembles an instruction stream, runs it on one simulated
//! region of the chosen machine preset, prints the cost report (cycles by class,
//! memory, simulated time) and optionally writes the region's `color` channel as a
//! PNG.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use pfman_cli::codes::{OUTPUT as E_OUTPUT, READ as E_READ};
use pfman_cli::report::{MaxDiagnostics, fail, to_stderr, to_stdout};
use pfman_diag::{Diagnostic, Files};
use pfman_sim::asm::{assemble, stream_error_diagnostic};
use pfman_sim::{ColorImage, RunOptions, run_fresh};

#[derive(clap::Args)]
pub struct RunArgs {
    /// The instruction stream to run (.pfs).
    pub file: PathBuf,
    /// Machine preset: pixelflow or pxpl5.
    #[arg(long, default_value = "pixelflow")]
    pub preset: String,
    /// Override a preset figure, e.g. `--set mem_bits=4096` (repeatable; keys:
    /// cols, rows, mem_bits, backing_bits, alu_width, clock_hz).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub overrides: Vec<String>,
    /// Which region of the screen to run, as region column,row (region 1,0 of
    /// pixelflow starts at pixel 128,0).
    #[arg(long, default_value = "0,0", value_name = "X,Y")]
    pub region: String,
    /// Screen pixel whose fields `print` instructions trace.
    #[arg(long, value_name = "X,Y")]
    pub debug_pixel: Option<String>,
    /// Write the region's color channel to this PNG file.
    #[arg(short = 'o', long = "output", value_name = "FILE.png")]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub limit: MaxDiagnostics,
}

#[allow(clippy::result_large_err)] // one diagnostic per run, on the error path only
fn pair(s: &str, what: &str) -> Result<(i64, i64), Diagnostic> {
    pfman_cli::xy_pair(s, what).map_err(|d| *d)
}

pub fn main(args: RunArgs) -> ExitCode {
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err((files, diags)) => fail(&files.unwrap_or_else(Files::new), &diags, args.limit),
    }
}

type Failure = (Option<Files>, Vec<Diagnostic>);

fn run(args: &RunArgs) -> Result<(), Failure> {
    let one = |d: Diagnostic| (None, vec![d]);
    let preset = pfman_cli::machine(&args.preset, &args.overrides).map_err(|d| one(*d))?;
    let region = pair(&args.region, "--region").map_err(one)?;
    let origin = (region.0 * preset.cols as i64, region.1 * preset.rows as i64);
    let text = std::fs::read_to_string(&args.file).map_err(|e| {
        one(
            Diagnostic::error(E_READ, format!("cannot read {}: {e}", args.file.display()))
                .with_help("give the path of a .pfs instruction stream"),
        )
    })?;
    let mut files = Files::new();
    let file = files.add(args.file.display().to_string(), text.clone());
    let asm = match assemble(&text, file, &preset) {
        Ok(a) => a,
        Err(d) => return Err((Some(files), d)),
    };
    let mut opts = RunOptions::default();
    if let Some(p) = &args.debug_pixel {
        let (x, y) = pair(p, "--debug-pixel").map_err(one)?;
        let (c, r) = (x - origin.0, y - origin.1);
        let pe = (c >= 0 && r >= 0 && c < preset.cols as i64 && r < preset.rows as i64)
            .then(|| r as usize * preset.cols as usize + c as usize);
        if pe.is_none() {
            to_stderr(&format!(
                "warning: --debug-pixel {x},{y} is outside region {},{} (pixels {}..{}, {}..{}); print traces nothing\n",
                region.0,
                region.1,
                origin.0,
                origin.0 + preset.cols as i64,
                origin.1,
                origin.1 + preset.rows as i64
            ));
        }
        opts.debug_pe = pe;
    }
    let (state, report) = match run_fresh(&asm.stream, &preset, origin, &opts) {
        Ok(r) => r,
        Err(errs) => {
            let d = errs
                .iter()
                .map(|e| stream_error_diagnostic(e, &asm, file, text.len()))
                .collect();
            return Err((Some(files), d));
        }
    };
    to_stdout(&report.to_string());
    if let Some(out) = &args.output {
        let img = state.color_image().map_err(|m| {
            one(
                Diagnostic::error(E_OUTPUT, format!("cannot write {}: {m}", out.display()))
                    .with_help("mark the color fields with `out color, r, g, b` or drop -o"),
            )
        })?;
        write_png(out, &img).map_err(|m| {
            one(Diagnostic::error(
                E_OUTPUT,
                format!("cannot write {}: {m}", out.display()),
            ))
        })?;
        to_stdout(&format!(
            "wrote {} ({}x{})\n",
            out.display(),
            img.width,
            img.height
        ));
    }
    Ok(())
}

fn write_png(path: &Path, img: &ColorImage) -> Result<(), String> {
    let f = std::fs::File::create(path).map_err(|e| e.to_string())?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(f), img.width, img.height);
    enc.set_color(match img.channels {
        1 => png::ColorType::Grayscale,
        3 => png::ColorType::Rgb,
        _ => png::ColorType::Rgba,
    });
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| e.to_string())?;
    w.write_image_data(&img.data).map_err(|e| e.to_string())?;
    w.finish().map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use pfman_cli::codes::{ARG as E_ARG, PRESET as E_PRESET};

    fn args(file: &str, out: Option<PathBuf>) -> RunArgs {
        RunArgs {
            file: PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../..")
                .join(file),
            preset: "pixelflow".into(),
            overrides: vec![],
            region: "0,0".into(),
            debug_pixel: Some("64,32".into()),
            output: out,
            limit: MaxDiagnostics::default(),
        }
    }

    #[test]
    fn sphere_png_has_the_lambert_centre() {
        let dir = std::env::temp_dir().join(format!("pfman-run-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("sphere.png");
        run(&args("fixtures/sim/sphere.pfs", Some(out.clone())))
            .map_err(|e| e.1)
            .unwrap();
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&out).unwrap()));
        let mut reader = dec.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (128, 64));
        let px = |x: usize, y: usize| &buf[(y * 128 + x) * 3..(y * 128 + x) * 3 + 3];
        // centre: 0.8 · (1.0, 0.7, 0.4) · 256, floored, within one step
        let c = px(64, 32);
        assert!(
            (c[0] as i32 - 205).abs() <= 1 && (c[1] as i32 - 143).abs() <= 1,
            "{c:?}"
        );
        assert_eq!(px(0, 0), [0, 0, 0]);
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_inputs_are_coded() {
        let mut a = args("fixtures/sim/sphere.pfs", None);
        a.preset = "cray".into();
        assert_eq!(run(&a).unwrap_err().1[0].code, E_PRESET);
        let mut a = args("fixtures/sim/sphere.pfs", None);
        a.overrides = vec!["mem_bits=lots".into()];
        assert_eq!(run(&a).unwrap_err().1[0].code, E_PRESET);
        let mut a = args("fixtures/sim/sphere.pfs", None);
        a.region = "1".into();
        assert_eq!(run(&a).unwrap_err().1[0].code, E_ARG);
        let a = args("fixtures/sim/no-such-file.pfs", None);
        assert_eq!(run(&a).unwrap_err().1[0].code, E_READ);
        // a preset with too little memory rejects the sphere's fields
        let mut a = args("fixtures/sim/sphere.pfs", None);
        a.preset = "pxpl5".into();
        assert_eq!(run(&a).unwrap_err().1[0].code, "E0809");
    }
}
