//! `pfman tradeoff`: what it writes, that its figures are what an independent
//! measurement finds (the PNGs compared here, the cycles of `pfman simulate
//! --stats`), how the float formats order, and that docs/accuracy.md's committed
//! table is what the command prints today.

use std::path::{Path, PathBuf};

use pfman_tests::{run, scratch_dir, workspace_root};
use serde_json::Value;

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

fn dir(label: &str) -> PathBuf {
    scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label)
}

fn scene() -> String {
    workspace_root()
        .join("fixtures/scenes/accuracy.rib")
        .display()
        .to_string()
}

/// Width, height and RGB8 bytes of a PNG.
fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(f))
        .read_info()
        .expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("a buffer size")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn tradeoff(out: &Path, extra: &[&str]) -> Value {
    let o = out.display().to_string();
    let s = scene();
    let mut args = vec!["tradeoff", s.as_str(), "--no-progress", "-o", o.as_str()];
    args.extend_from_slice(extra);
    let r = run(pfman(), &args, out.parent().unwrap_or(out));
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let text = std::fs::read_to_string(out.join("tradeoff.json")).expect("tradeoff.json");
    serde_json::from_str(&text).expect("JSON")
}

fn variant<'a>(j: &'a Value, name: &str) -> &'a Value {
    j["variants"]
        .as_array()
        .and_then(|v| v.iter().find(|x| x["variant"] == name))
        .unwrap_or_else(|| panic!("no variant {name} in {j}"))
}

#[test]
fn the_figures_are_what_an_independent_measurement_finds() {
    let d = dir("honest");
    let out = d.join("out");
    let j = tradeoff(&out, &["--variants", "e8m23,e8m10,e8m7"]);
    for f in [
        "tradeoff.md",
        "tradeoff.csv",
        "error-vs-cycles.svg",
        "error-vs-cycles.png",
        "error-vs-bits.svg",
        "error-vs-bits.png",
        "reference.png",
        "e8m7.png",
        "e8m7-error.png",
    ] {
        assert!(out.join(f).is_file(), "{f} not written");
    }
    let v = variant(&j, "e8m7");
    // the error, from the two PNGs alone
    let (w, h, img) = read_png(&out.join("e8m7.png"));
    let (rw, rh, reference) = read_png(&out.join("reference.png"));
    assert_eq!((w, h), (rw, rh));
    let diffs: Vec<u32> = img
        .iter()
        .zip(&reference)
        .map(|(a, b)| u32::from(a.abs_diff(*b)))
        .collect();
    let max = diffs.iter().copied().max().unwrap_or(0);
    let mean = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
    let over = img
        .chunks(3)
        .zip(reference.chunks(3))
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 1))
        .count() as f64
        / f64::from(w * h);
    assert!(max > 0, "e8m7 should differ from the reference somewhere");
    assert_eq!(v["error"]["max_steps"].as_u64(), Some(u64::from(max)));
    let close = |key: &str, want: f64| {
        let got = v["error"][key].as_f64().unwrap_or(f64::NAN);
        assert!(
            (got - want).abs() < 1e-9,
            "{key}: report {got}, measured {want}"
        );
    };
    close("mean_steps", mean);
    close("share_over_one_step", over);
    // the cycles and the image, from `pfman simulate` of the same format
    let png = d.join("sim.png").display().to_string();
    let s = scene();
    let r = run(
        pfman(),
        &[
            "simulate",
            s.as_str(),
            "--float-format",
            "e8m7",
            "--stats-format",
            "json",
            "--compare-reference",
            "--no-progress",
            "-o",
            png.as_str(),
        ],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let stats: Value = serde_json::from_str(r.stdout.trim()).expect("stats JSON");
    for stage in ["shade", "raster", "select"] {
        assert_eq!(
            stats["cycles"][stage], v["cost"]["cycles"][stage],
            "{stage} cycles"
        );
    }
    assert_eq!(stats["peak_bits"], v["cost"]["peak_bits"]);
    // and `--compare-reference` finds the same error
    assert_eq!(
        stats["accuracy"], v["error"],
        "simulate --compare-reference"
    );
    assert_eq!(read_png(&d.join("sim.png")).2, img, "simulate's image");
    // the terminal table marks the Pareto-optimal variants the JSON names
    let pareto: Vec<&str> = j["variants"]
        .as_array()
        .into_iter()
        .flatten()
        .filter(|x| x["pareto"] == true)
        .filter_map(|x| x["variant"].as_str())
        .collect();
    assert!(!pareto.is_empty());
    let md = std::fs::read_to_string(out.join("tradeoff.md")).expect("tradeoff.md");
    for line in md.lines().filter(|l| l.starts_with("| e")) {
        let name = line.split('|').nth(1).unwrap_or("").trim();
        let marked = line.split('|').nth(10).unwrap_or("").trim() == "*";
        assert_eq!(marked, pareto.contains(&name), "{line}");
    }
}

#[test]
fn narrower_fractions_cost_fewer_cycles_and_err_no_less() {
    // every standard surface shader at once, every float variant below binary32
    // with binary32's exponent; binary32 itself errs least (its extra cost over
    // e8m16 is the conversions of docs/numerics.md, "Narrower floats")
    let d = dir("monotone");
    let j = tradeoff(
        &d.join("out"),
        &["--variants", "e8m23,e8m16,e8m12,e8m10,e8m7"],
    );
    let fig = |n: &str| {
        let v = variant(&j, n);
        (
            v["cost"]["cycles"]["shade"].as_u64().unwrap_or(0),
            v["error"]["mean_steps"].as_f64().unwrap_or(f64::NAN),
        )
    };
    let names = ["e8m16", "e8m12", "e8m10", "e8m7"];
    for w in names.windows(2) {
        let (wide, narrow) = (fig(w[0]), fig(w[1]));
        assert!(
            narrow.0 < wide.0,
            "{} {:?} vs {} {:?}",
            w[1],
            narrow,
            w[0],
            wide
        );
        assert!(
            narrow.1 >= wide.1,
            "{} {:?} vs {} {:?}",
            w[1],
            narrow,
            w[0],
            wide
        );
    }
    let single = fig("e8m23");
    for n in names {
        assert!(single.1 <= fig(n).1, "{n} errs less than binary32");
    }
}

#[test]
fn the_committed_accuracy_table_is_what_the_command_prints() {
    let d = dir("docs");
    let out = d.join("out");
    tradeoff(&out, &["--shader", "matte", "--variants", "floats"]);
    let fresh = std::fs::read_to_string(out.join("tradeoff.md")).expect("tradeoff.md");
    let page = std::fs::read_to_string(workspace_root().join("docs/accuracy.md"))
        .expect("docs/accuracy.md");
    let start = page
        .find("### `matte`")
        .expect("a matte section in docs/accuracy.md");
    let section = &page[start..];
    let section = &section[..section.find("![").unwrap_or(section.len())];
    assert!(
        section.contains(fresh.trim_end()),
        "docs/accuracy.md is out of date: run `cargo xtask accuracy`\n--- committed\n{section}\n--- fresh\n{fresh}"
    );
}

#[test]
fn bad_variants_and_shaders_are_e0822() {
    let d = dir("bad");
    let s = scene();
    for args in [
        vec!["tradeoff", s.as_str(), "--variants", "e9m30"],
        vec!["tradeoff", s.as_str(), "--variants", "auto:1"],
        vec!["tradeoff", s.as_str(), "--shader", "shiny"],
    ] {
        let r = run(pfman(), &args, &d);
        assert_eq!(r.status, Some(2), "{args:?}: {}{}", r.stdout, r.stderr);
        assert!(r.stderr.contains("E0822"), "{args:?}: {}", r.stderr);
    }
    let r = run(pfman(), &["simulate", "--float-format", "e8m99"], &d);
    assert_eq!(r.status, Some(2));
    assert!(
        r.stderr.contains("E0822") && r.stderr.contains("e8m99"),
        "{}",
        r.stderr
    );
}

#[test]
fn scaled_fixed_formats_trade_fraction_bits_for_cycles() {
    // fixedmatte computes its lighting in fixed<16,15> and fixed<16,14>
    let d = dir("fixed");
    let out = d.join("out");
    let s = workspace_root()
        .join("fixtures/scenes/fixed-matte.rib")
        .display()
        .to_string();
    let o = out.display().to_string();
    let r = run(
        pfman(),
        &[
            "tradeoff",
            s.as_str(),
            "--variants",
            "e8m23,fixed+4,fixed-4,fixed-8",
            "--no-progress",
            "-o",
            o.as_str(),
        ],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let j: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("tradeoff.json")).expect("tradeoff.json"),
    )
    .expect("JSON");
    let fig = |n: &str| {
        let v = variant(&j, n);
        assert!(v["fixed_shift"].as_i64().is_some());
        (
            v["cost"]["cycles"]["shade"].as_u64().unwrap_or(0),
            v["error"]["mean_steps"].as_f64().unwrap_or(f64::NAN),
        )
    };
    let (plus4, none, minus4, minus8) =
        (fig("fixed+4"), fig("e8m23"), fig("fixed-4"), fig("fixed-8"));
    assert!(plus4.0 > none.0 && none.0 > minus4.0 && minus4.0 > minus8.0);
    assert!(
        minus8.1 > minus4.1 && minus4.1 > none.1,
        "{minus8:?} {minus4:?} {none:?}"
    );
}
