//! `pfman simulate`: the built-in demo, a fixture scene, --stats and its JSON form.

use std::path::{Path, PathBuf};

use pfman_tests::{run, scratch_dir, workspace_root};

fn pfman() -> &'static Path {
    Path::new(env!("CARGO_BIN_EXE_pfman"))
}

fn dir(label: &str) -> PathBuf {
    scratch_dir(Path::new(env!("CARGO_TARGET_TMPDIR")), label)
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

#[test]
fn the_demo_is_written_to_pfman_png() {
    let d = dir("demo");
    let r = run(pfman(), &["simulate"], &d);
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(
        r.stdout.contains("wrote pfman.png (256x256)"),
        "{}",
        r.stdout
    );
    let (w, h, data) = read_png(&d.join("pfman.png"));
    assert_eq!((w, h), (256, 256));
    // lit spheres on a lit ground: far from a black image
    let bright = data.chunks(3).filter(|p| p.iter().any(|&c| c > 60)).count();
    assert!(bright > 10_000, "only {bright} bright pixels");
}

#[test]
fn json_stats_name_exactly_the_shaders_the_scene_uses() {
    let d = dir("json");
    let scene = workspace_root().join("fixtures/scenes/matte-sphere.rib");
    let out = d.join("m.png");
    let r = run(
        pfman(),
        &[
            "simulate",
            scene.to_str().expect("a UTF-8 path"),
            "-o",
            out.to_str().expect("a UTF-8 path"),
            "--stats-format",
            "json",
        ],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON stats");
    assert_eq!(
        v["shaders_compiled"],
        serde_json::json!(["distantlight", "matte"])
    );
    assert_eq!(v["streams_emitted"], 1);
    assert!(v["cycles"]["shade"].as_u64().is_some_and(|c| c > 0));
    assert!(v["cycles"]["select"].as_u64().is_some_and(|c| c > 0));
    assert!(v["simulated_seconds"].as_f64().is_some_and(|s| s > 0.0));
    assert_eq!(read_png(&out).0, 64);
}

#[test]
fn human_stats_show_no_light_work_without_lights() {
    let d = dir("nolights");
    std::fs::write(
        d.join("s.rib"),
        "Format 16 16 1\nTranslate 0 0 5\nWorldBegin\nSurface \"matte\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .expect("write the scene");
    let r = run(pfman(), &["simulate", "s.rib", "--stats"], &d);
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(r.stdout.contains("wrote s.png (16x16)"), "{}", r.stdout);
    assert!(
        r.stdout.contains("shaders compiled:   1 (matte)\n"),
        "{}",
        r.stdout
    );
    assert!(r.stdout.contains("light runs:         0\n"), "{}", r.stdout);
}

#[test]
fn an_unknown_preset_is_a_coded_error() {
    let d = dir("preset");
    let r = run(pfman(), &["simulate", "--preset", "nosuch"], &d);
    assert_ne!(r.status, Some(0));
    assert!(r.stderr.contains("error[E"), "{}", r.stderr);
    assert!(!d.join("pfman.png").exists());
}
