//! Automatic `fixed` from the command line: `pfman emit --explain-formats`, and a
//! scene rendered by `pfman simulate` with an automatic-format shader, whose
//! image stays within the bound of the float shader's (real PNG files).

use std::path::{Path, PathBuf};

use pfman_tests::{run, scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

fn dir(label: &str) -> PathBuf {
    scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label)
}

fn read_png16(path: &Path) -> Vec<u16> {
    let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(f))
        .read_info()
        .expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("a buffer size")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    buf.truncate(info.buffer_size());
    buf.chunks(2)
        .map(|c| u16::from_be_bytes([c[0], c[1]]))
        .collect()
}

#[test]
fn explain_formats_prints_every_automatic_value() {
    let root = workspace_root();
    let r = run(
        pfman(),
        &[
            "emit",
            "fixtures/autofix/automatte.pf",
            "--shader",
            "automatte",
            "--explain-formats",
        ],
        &root,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(
        r.stdout
            .contains("; automatic formats of `automatte`: bound 1.961e-3"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("; assumed: no scene"), "{}", r.stdout);
    for name in ["px_rc_cs", "px_rc_os", "lit"] {
        let line = r
            .stdout
            .lines()
            .find(|l| l.starts_with(&format!("; {name} ")))
            .unwrap_or_else(|| panic!("no row for {name}: {}", r.stdout));
        assert!(line.contains("unsigned fixed<"), "{line}");
        assert!(line.contains('%'), "{line}");
    }
    // a bad bound is a coded argument error
    let bad = run(
        pfman(),
        &[
            "emit",
            "fixtures/autofix/automatte.pf",
            "--shader",
            "automatte",
            "--max-error",
            "-1",
        ],
        &root,
    );
    assert_ne!(bad.status, Some(0));
    assert!(
        bad.stderr
            .contains("error[E0822]: --max-error `-1` is not a positive number"),
        "{}",
        bad.stderr
    );
}

#[test]
fn simulate_renders_an_automatic_shader_within_the_bound() {
    let root = workspace_root();
    let d = dir("autofix-sim");
    std::fs::copy(
        root.join("fixtures/autofix/automatte.pf"),
        d.join("automatte.pf"),
    )
    .unwrap();
    let scene = std::fs::read_to_string(root.join("fixtures/scenes/matte-sphere.rib")).unwrap();
    std::fs::write(
        d.join("auto.rib"),
        scene.replace("\"matte\"", "\"automatte\""),
    )
    .unwrap();
    // the baseline: the same shader with its bare `fixed` read as float
    let text = std::fs::read_to_string(d.join("automatte.pf")).unwrap();
    std::fs::create_dir_all(d.join("base")).unwrap();
    std::fs::write(
        d.join("base/automatte.pf"),
        text.replace("unsigned fixed", "float"),
    )
    .unwrap();
    std::fs::write(
        d.join("base/auto.rib"),
        scene.replace("\"matte\"", "\"automatte\""),
    )
    .unwrap();
    let bound: f64 = 0.5 / 65535.0 * 64.0; // 32 steps of a 16-bit image
    let e = format!("{bound}");
    for (at, out) in [(d.clone(), "auto.png"), (d.join("base"), "base.png")] {
        let r = run(
            pfman(),
            &[
                "simulate",
                "auto.rib",
                "-o",
                out,
                "--bit-depth",
                "16",
                "--max-error",
                &e,
            ],
            &at,
        );
        assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    }
    let a = read_png16(&d.join("auto.png"));
    let b = read_png16(&d.join("base/base.png"));
    assert_eq!(a.len(), b.len());
    // the image is the outputs quantized to 16 bits: within the bound plus one
    // step of the quantization (the bound is before it)
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (i32::from(*x) - i32::from(*y)).abs())
        .max()
        .unwrap_or(0);
    let allowed = (bound * 65535.0).ceil() as i32 + 1;
    assert!(
        worst <= allowed,
        "largest difference {worst} steps > {allowed}"
    );
    assert!(a.iter().any(|&x| x > 1000), "the sphere is lit");
}
