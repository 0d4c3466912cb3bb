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
        r.stdout.contains("wrote pfman.png (512x512)"),
        "{}",
        r.stdout
    );
    let (w, h, data) = read_png(&d.join("pfman.png"));
    assert_eq!((w, h), (512, 512));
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
    // per region: the values the rasterizer left out, and why
    let skips = v["fields_not_rasterized"].as_array().expect("an array");
    let t = skips
        .iter()
        .find(|k| k["field"] == "px_rc_t")
        .expect("matte reads no px_rc_t");
    assert_eq!(t["reason"], "no reached shader reads `px_rc_t`");
    assert_eq!(t["shader"], "matte");
    assert_eq!(t["region"], 0);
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
        r.stdout
            .contains("compiled: 1 shader (matte); 1 function (matte); 1 stream\n"),
        "{}",
        r.stdout
    );
    let shade = r
        .stdout
        .lines()
        .find(|l| l.starts_with("shade "))
        .expect("a shade row");
    assert!(shade.contains(", 0 light bodies"), "{shade}");
    let imager = r
        .stdout
        .lines()
        .find(|l| l.starts_with("imager "))
        .expect("an imager row");
    assert!(imager.contains("not run"), "{imager}");
    assert!(imager.ends_with(" 0"), "{imager}");
    // matte reads no texture coordinate: the rasterizer does not write it
    assert!(
        r.stdout.contains(
            "not rasterized: no reached shader reads `px_rc_s` (`matte`) in 1 region (1 region × instance pair)\n"
        ),
        "{}",
        r.stdout
    );
}

#[test]
fn stats_show_only_what_a_scene_from_a_library_calls_for() {
    let d = dir("library");
    let lib = d.join("lib");
    std::fs::create_dir_all(&lib).expect("make the library folder");
    // two surfaces; the one the scene names calls a helper, the other is broken
    std::fs::write(
        lib.join("shaders.pf"),
        "float half(float x) { return x / 2; }\n\
         surface halfgrey(float px_rc_ci[3]) { px_rc_ci = {half(1), half(1), half(1)}; }\n\
         surface other(float px_rc_ci[3]) { px_rc_ci = {1, 1, 1}; }\n",
    )
    .expect("write the library");
    std::fs::write(
        lib.join("broken.pf"),
        "surface broken(float px_rc_ci[3]) { px_rc_ci = ; }\n",
    )
    .expect("write the broken shader");
    std::fs::write(
        d.join("s.rib"),
        "Format 300 80 1\nOption \"searchpath\" \"shader\" [\"lib\"]\nTranslate 0 0 5\n\
         WorldBegin\nTranslate -2 0 0\nSurface \"halfgrey\"\nSphere 0.5 -0.5 0.5 360\nWorldEnd\n",
    )
    .expect("write the scene");
    let r = run(
        pfman(),
        &["simulate", "s.rib", "--stats-format", "json"],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON stats");
    assert_eq!(v["shaders_compiled"], serde_json::json!(["halfgrey"]));
    assert_eq!(v["functions"], serde_json::json!(["halfgrey", "half"]));
    assert_eq!(v["light_runs"], 0);
    assert_eq!(v["light"]["cycles"], 0);
    assert_eq!(v["light"]["instructions"], 0);
    assert_eq!(v["imager_runs"], 0);
    assert_eq!(v["cycles"]["imager"], 0);
    // 3 x 2 regions; the sphere touches one: the others cost nothing
    let regions: Vec<u64> = v["region_cycles"]
        .as_array()
        .expect("region cycles")
        .iter()
        .filter_map(serde_json::Value::as_u64)
        .collect();
    assert_eq!(regions.len(), 6);
    assert_eq!(regions.iter().filter(|&&c| c > 0).count(), 1, "{regions:?}");
    // check still reports the broken shader the render did not need
    let r = run(pfman(), &["check", "lib"], &d);
    assert_eq!(r.status, Some(1), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("broken.pf"), "{}", r.stderr);
}

#[test]
fn an_unknown_preset_is_a_coded_error() {
    let d = dir("preset");
    let r = run(pfman(), &["simulate", "--preset", "nosuch"], &d);
    assert_ne!(r.status, Some(0));
    assert!(r.stderr.contains("error[E"), "{}", r.stderr);
    assert!(!d.join("pfman.png").exists());
}

/// A one-sphere scene with a surface that prints its normal, in a fresh folder.
fn printing_scene(label: &str) -> PathBuf {
    let d = dir(label);
    std::fs::write(
        d.join("printing.pf"),
        "surface printing(float px_rc_n[3], float px_rc_ci[3]) {\n\
         \x20   printf(\"N = %f\\n\", px_rc_n);\n\
         \x20   px_rc_ci = {-px_rc_n[2], 0.5, 0.5 - 0.5 * px_rc_n[1]};\n}\n",
    )
    .expect("write the shader");
    std::fs::write(
        d.join("s.rib"),
        "Format 32 32 1\nTranslate 0 0 5\nWorldBegin\nSurface \"printing\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .expect("write the scene");
    d
}

#[test]
fn debug_pixel_prints_the_shaders_printf_at_that_pixel() {
    let d = printing_scene("debug");
    let r = run(
        pfman(),
        &["simulate", "s.rib", "--debug-pixel", "16,16"],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(
        r.stdout.starts_with("printf at pixel 16,16:\n  N = "),
        "{}",
        r.stdout
    );
    // the normal at the image center faces the camera (eye space looks down +z)
    let line = r.stdout.lines().nth(1).expect("a trace line");
    let n: Vec<f64> = line
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    assert_eq!(n.len(), 3, "{line}");
    assert!(n[2] < -0.99, "{line}");
    let r = run(pfman(), &["simulate", "s.rib", "--debug-pixel", "0,0"], &d);
    assert!(r.stdout.contains("nothing (no printf ran"), "{}", r.stdout);
}

#[test]
fn bad_debug_pixels_and_depths_are_coded_errors() {
    let d = printing_scene("badargs");
    for args in [
        &["simulate", "s.rib", "--debug-pixel", "32,0"][..],
        &["simulate", "s.rib", "--debug-pixel", "x"][..],
        &["simulate", "s.rib", "--bit-depth", "12"][..],
    ] {
        let r = run(pfman(), args, &d);
        // a bad option value: the command could not run
        assert_eq!(r.status, Some(2), "{args:?}: {}{}", r.stdout, r.stderr);
        assert!(r.stderr.contains("error[E0822]"), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains("help:"), "{args:?}: {}", r.stderr);
        assert!(!d.join("s.png").exists(), "{args:?} wrote an image");
    }
}

#[test]
fn bit_depth_16_writes_a_16_bit_png_of_the_same_image() {
    let d = printing_scene("depth16");
    let r = run(pfman(), &["simulate", "s.rib", "-o", "8.png"], &d);
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let r = run(
        pfman(),
        &["simulate", "s.rib", "-o", "16.png", "--bit-depth", "16"],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let (_, _, eight) = read_png(&d.join("8.png"));
    let f = std::fs::File::open(d.join("16.png")).expect("the 16-bit PNG");
    let mut reader = png::Decoder::new(std::io::BufReader::new(f))
        .read_info()
        .expect("a PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("a buffer size")];
    let info = reader.next_frame(&mut buf).expect("a frame");
    assert_eq!(info.bit_depth, png::BitDepth::Sixteen);
    assert_eq!((info.width, info.height), (32, 32));
    buf.truncate(info.buffer_size());
    assert_eq!(buf.len(), eight.len() * 2);
    for (k, pair) in buf.chunks(2).enumerate() {
        let v = u16::from_be_bytes([pair[0], pair[1]]);
        let as8 = (f64::from(v) / 65535.0 * 255.0).round() as i32;
        assert!((as8 - i32::from(eight[k])).abs() <= 1, "channel {k}");
    }
}

#[test]
fn set_overrides_the_preset_for_simulate_and_check() {
    let d = printing_scene("set");
    // pxpl5's 208 bits hold no G-buffer; with more memory the scene renders
    let r = run(pfman(), &["simulate", "s.rib", "--preset", "pxpl5"], &d);
    assert_eq!(r.status, Some(1), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("error[E0601]"), "{}", r.stderr);
    let r = run(
        pfman(),
        &[
            "simulate",
            "s.rib",
            "--preset",
            "pxpl5",
            "--set",
            "mem_bits=4096",
            "--stats-format",
            "json",
        ],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON stats");
    assert_eq!(v["preset"], "pxpl5+mem_bits=4096");
    // check honours the same overrides
    let r = run(
        pfman(),
        &["check", "printing.pf", "--set", "mem_bits=200"],
        &d,
    );
    assert_eq!(r.status, Some(1), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("error[E0601]"), "{}", r.stderr);
    // an unknown key is a coded usage error
    let r = run(pfman(), &["simulate", "s.rib", "--set", "bogus=1"], &d);
    assert_ne!(r.status, Some(0));
    assert!(r.stderr.contains("error[E0821]"), "{}", r.stderr);
}

#[test]
fn non_finite_colors_are_a_warning_and_a_stat() {
    let d = dir("nonfinite");
    // 1/0 on the sphere's left half
    std::fs::write(
        d.join("divides.pf"),
        "surface divides(float px_rc_n[3], float px_rc_ci[3]) {\n\
         \x20   varying float z = 1;\n\
         \x20   if (px_rc_n[0] < 0) z = 0;\n\
         \x20   px_rc_ci = {1 / z, 0.5, 0.5};\n}\n",
    )
    .expect("write the shader");
    std::fs::write(
        d.join("s.rib"),
        "Format 32 32 1\nTranslate 0 0 5\nWorldBegin\nSurface \"divides\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .expect("write the scene");
    let r = run(pfman(), &["simulate", "s.rib", "--stats"], &d);
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("warning[W0740]"), "{}", r.stderr);
    assert!(r.stderr.contains("shaded by `divides`"), "{}", r.stderr);
    let line = r
        .stdout
        .lines()
        .find(|l| l.starts_with("non-finite colors:"))
        .unwrap_or_else(|| panic!("no non-finite line in {}", r.stdout));
    let n: u64 = line
        .split_whitespace()
        .find_map(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no count in {line}"));
    assert!(n > 20, "{line}");
    assert!(
        r.stderr.contains(&format!("{n} pixels got")),
        "{}",
        r.stderr
    );
    // the same count in the JSON form; the written pixels are black
    let r = run(
        pfman(),
        &["simulate", "s.rib", "--stats-format", "json"],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON stats");
    assert_eq!(v["nonfinite_pixels"], n);
    let (_, _, data) = read_png(&d.join("s.png"));
    let red = data.chunks(3).filter(|p| p[0] > 0).count() as u64;
    let grey = data.chunks(3).filter(|p| p[1] > 0).count() as u64;
    assert_eq!(red, grey, "a counted pixel has no red either");
    // a scene without the division has no warning and a count of 0
    std::fs::write(
        d.join("ok.rib"),
        "Format 32 32 1\nTranslate 0 0 5\nWorldBegin\nSurface \"matte\"\nSphere 1 -1 1 360\nWorldEnd\n",
    )
    .expect("write the scene");
    let r = run(
        pfman(),
        &["simulate", "ok.rib", "--stats-format", "json"],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(!r.stderr.contains("W0740"), "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON stats");
    assert_eq!(v["nonfinite_pixels"], 0);
}

#[test]
fn an_unused_broken_surface_in_the_scenes_file_is_a_warning_not_a_failure() {
    let d = dir("one-file");
    std::fs::write(
        d.join("shaders.pf"),
        "surface stripes(float px_rc_s, float px_rc_ci[3]) {\n    \
             float v = 0;\n    \
             if (px_rc_s * 4 - floor(px_rc_s * 4) > 0.5) { v = 1; }\n    \
             px_rc_ci = {v, v, v};\n\
         }\n\
         surface broken(float px_rc_ci[3]) {\n    px_rc_ci = {undefined_name, 0, 0};\n}\n",
    )
    .expect("write the shaders");
    // a large file in the folder that the scene does not use
    let mut big = String::new();
    for k in 0..2_000 {
        big.push_str(&format!(
            "float unused_{k}(float x) {{\n    return x * {k};\n}}\n"
        ));
    }
    std::fs::write(d.join("unrelated.pf"), big).expect("write the unrelated file");
    std::fs::write(
        d.join("scene.rib"),
        "Format 32 32 1\nTranslate 0 0 5\nWorldBegin\nSurface \"stripes\"\n\
         Polygon \"P\" [-1 -1 0  1 -1 0  1 1 0  -1 1 0] \"st\" [0 0  1 0  1 1  0 1]\nWorldEnd\n",
    )
    .expect("write the scene");
    let warning = "warning[W0737]: `broken` has errors and is not used by this scene";
    let r = run(pfman(), &["simulate", "scene.rib", "--stats"], &d);
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains(warning), "{}", r.stderr);
    let read = r
        .stdout
        .lines()
        .find(|l| l.starts_with("read: "))
        .expect("a read line");
    assert!(
        read.starts_with("read: 1 shader file of ")
            && read.contains("shaders.pf")
            && !read.contains("unrelated.pf")
            && read.ends_with("checked 2 functions: stripes, broken"),
        "{read}"
    );
    let r = run(
        pfman(),
        &["simulate", "scene.rib", "--stats-format", "json"],
        &d,
    );
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).expect("JSON stats");
    assert_eq!(v["files_read"], serde_json::json!(["./shaders.pf"]));
    assert_eq!(
        v["functions_checked"],
        serde_json::json!(["stripes", "broken"])
    );
    assert!(v["files_indexed"].as_u64().is_some_and(|n| n > 2), "{v}");
    // `pfman check scene.rib` warns the same; the shader file itself fails
    let r = run(pfman(), &["check", "scene.rib"], &d);
    assert_eq!(r.status, Some(0), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains(warning), "{}", r.stderr);
    let r = run(pfman(), &["check", "shaders.pf"], &d);
    assert_eq!(r.status, Some(1), "{}{}", r.stdout, r.stderr);
    assert!(r.stderr.contains("error[E0101]"), "{}", r.stderr);
}

#[test]
fn watch_renders_again_after_an_edit_running_only_the_edited_surfaces_regions() {
    use std::io::BufRead;
    let d = dir("watch");
    // 256 × 64 in 128 × 64 regions: a sphere in each
    let scene = |kd: f64| {
        format!(
            "Format 256 64 1\nProjection \"orthographic\"\nScreenWindow -4 4 -1 1\nTranslate 0 0 5\n\
             WorldBegin\nLightSource \"ambientlight\" 1 \"intensity\" [0.5]\n\
             AttributeBegin\nTranslate -2 0 0\nSurface \"matte\" \"Kd\" [{kd}]\nSphere 0.8 -0.8 0.8 360\nAttributeEnd\n\
             AttributeBegin\nTranslate 2 0 0\nSurface \"matte\"\nSphere 0.8 -0.8 0.8 360\nAttributeEnd\n\
             WorldEnd\n"
        )
    };
    std::fs::write(d.join("s.rib"), scene(1.0)).expect("write the scene");
    let mut child = std::process::Command::new(pfman())
        .args([
            "simulate",
            "s.rib",
            "--watch",
            "--watch-renders",
            "2",
            "--stats",
        ])
        .args(["--no-progress"])
        .current_dir(&d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start pfman");
    let stdout = child.stdout.take().expect("its stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in std::io::BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(300);
    let mut text = String::new();
    let mut edited = false;
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match rx.recv_timeout(left) {
            Ok(line) => {
                text.push_str(&line);
                text.push('\n');
                // the first render's figures are out: edit the first sphere's Kd
                if !edited && line.starts_with("host time:") {
                    std::fs::write(d.join("s.rib"), scene(0.4)).expect("edit the scene");
                    edited = true;
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                let _ = child.kill();
                panic!("no second render within the time allowed:\n{text}");
            }
        }
    }
    let status = child.wait().expect("pfman exits");
    assert!(status.success(), "{text}");
    let renders: Vec<&str> = text.split("wrote s.png").skip(1).collect();
    assert_eq!(renders.len(), 2, "{text}");
    assert!(
        renders[0].contains("regions run: 2 ran, 0 reused")
            && renders[0].contains("ran again: not rendered before (2 regions: 0, 1)"),
        "{}",
        renders[0]
    );
    assert!(
        renders[1].contains("regions run: 1 ran, 1 reused (the simulator started 1 region)"),
        "{}",
        renders[1]
    );
    assert!(
        renders[1].contains("ran again: primitive 0 (`matte`): its stream changed (1 region: 0)"),
        "{}",
        renders[1]
    );
    assert!(
        renders[1].contains("reused: unchanged since the last render (1 region: 1)"),
        "{}",
        renders[1]
    );
}
