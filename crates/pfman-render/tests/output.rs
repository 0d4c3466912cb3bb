//! What a render hands back besides the 8-bit image: the 16-bit image and the
//! debug pixel's `printf` trace, both checked against the reference renderer.

mod common;

use pfman_diag::Files;
use pfman_hir::sources::ShaderSources;
use pfman_render::{RenderOptions, render_with};
use pfman_scene::{Scene, parse_scene};
use pfman_sim::Preset;

/// A surface that prints its normal and its diffuse factor, then shades with it.
const PRINTING: &str = "\
surface printing(float Kd = 0.8,
                 float px_rc_n[3], float px_rc_cs[3], float px_rc_ci[3]) {
    float d;
    d = -Kd * px_rc_n[2];
    printf(\"N = %f, d = %f\\n\", px_rc_n, d);
    px_rc_ci = px_rc_cs * d;
}
";

fn scene(samples: &str) -> (Scene, Files) {
    let text = format!(
        "Format 48 40 1\n{samples}Projection \"perspective\" \"fov\" [40]\nTranslate 0 0 5\n\
         WorldBegin\nColor [0.9 0.5 0.2]\nSurface \"printing\"\nSphere 1 -1 1 360\nWorldEnd\n"
    );
    let mut files = Files::new();
    let id = files.add("test.rib", text.clone());
    let scene = parse_scene(id, &text).expect("test scene parses");
    (scene, files)
}

fn shaders() -> ShaderSources {
    common::shader_set(&[("printing.pf", PRINTING)])
}

fn preset() -> Preset {
    common::pixelflow()
}

/// The numbers of a trace line, in order.
fn numbers(line: &str) -> Vec<f64> {
    line.split([' ', ',', '='])
        .filter_map(|w| w.parse::<f64>().ok())
        .collect()
}

#[test]
fn the_debug_pixel_prints_what_the_reference_sees_there() {
    let (scene, mut files) = scene("");
    let s = shaders();
    let (x, y) = (30u32, 17u32);
    let opts = RenderOptions {
        debug_pixel: Some((x, y)),
        ..RenderOptions::default()
    };
    let frame = render_with(&scene, &s, &preset(), &mut files, &opts).expect("renders");
    assert_eq!(frame.debug_trace.len(), 1, "{:?}", frame.debug_trace);
    let line = &frame.debug_trace[0];
    assert!(line.starts_with("N = "), "{line}");
    let got = numbers(line);
    assert_eq!(got.len(), 4, "{line}");
    let hit = pfman_ref::sample_hit(&scene, &s, [f64::from(x) + 0.5, f64::from(y) + 0.5])
        .expect("the reference runs")
        .expect("the pixel sees the sphere");
    for (g, n) in got.iter().zip(hit.n) {
        assert!((g - n).abs() < 1e-5, "{line} vs {:?}", hit.n);
    }
    assert!((got[3] + 0.8 * hit.n[2]).abs() < 1e-5, "{line}");
    // a pixel off the sphere runs no surface code, so prints nothing
    let opts = RenderOptions {
        debug_pixel: Some((0, 0)),
        ..RenderOptions::default()
    };
    let frame = render_with(&scene, &s, &preset(), &mut files, &opts).expect("renders");
    assert!(frame.debug_trace.is_empty(), "{:?}", frame.debug_trace);
}

#[test]
fn every_sample_pass_prints_under_its_own_tag() {
    let (scene, mut files) = scene("PixelSamples 2 2\n");
    let s = shaders();
    let opts = RenderOptions {
        debug_pixel: Some((24, 20)),
        ..RenderOptions::default()
    };
    let frame = render_with(&scene, &s, &preset(), &mut files, &opts).expect("renders");
    let tags: Vec<&str> = frame
        .debug_trace
        .iter()
        .filter_map(|l| l.split_once(']').map(|(t, _)| t))
        .collect();
    assert_eq!(
        tags,
        ["[sample 0", "[sample 1", "[sample 2", "[sample 3"],
        "{:?}",
        frame.debug_trace
    );
    // the samples sit at different places on the sphere: different normals
    let first = numbers(&frame.debug_trace[0]);
    let last = numbers(&frame.debug_trace[3]);
    assert_ne!(first, last);
}

#[test]
fn the_16_bit_image_matches_the_reference_and_the_8_bit_one() {
    let (scene, mut files) = scene("");
    let s = shaders();
    let frame =
        render_with(&scene, &s, &preset(), &mut files, &RenderOptions::default()).expect("renders");
    let image = pfman_ref::render(&scene, &s).expect("the reference renders");
    let reference = image.to_rgb16();
    assert_eq!(frame.rgb16.len(), reference.len());
    let mut compared = 0;
    let mut worst = 0u32;
    for (k, (a, b)) in frame.rgb16.iter().zip(&reference).enumerate() {
        let px = (k / 3) as u32;
        let (x, y) = (px % frame.width, px / frame.width);
        // the 8-bit value is the 16-bit one at 255 levels
        let eight = (f64::from(*a) / 65535.0 * 255.0).round() as i32;
        assert!(
            (eight - i32::from(frame.rgb8[k])).abs() <= 1,
            "pixel {x},{y}"
        );
        if image.is_silhouette(x, y) {
            continue;
        }
        compared += 1;
        worst = worst.max(u32::from(a.abs_diff(*b)));
    }
    assert!(compared > 600, "only {compared} channels compared");
    // single-precision shading: far inside the 8-bit tolerance of 2/255 (514)
    assert!(worst <= 64, "largest 16-bit difference {worst}/65535");
    assert!(frame.rgb16.iter().any(|&v| v > 30_000), "the sphere is lit");
}

/// An imager that fills uncovered pixels with a background color and darkens
/// toward the left and right edges.
const VIGNETTE: &str = "\
image vignette(float strength = 0.5, float background[3] = {0.1, 0.2, 0.4},
               float width = 64,
               float px_rc_p[3], float px_rc_ci[3], float px_rc_oi[3]) {
    float dx, fall;
    dx = (px_rc_p[0] - width / 2) / (width / 2);
    fall = 1 - strength * dx * dx;
    px_rc_ci[$1] = (px_rc_ci[$1] + (1 - px_rc_oi[$1]) * background[$1]) * fall;
}
";

/// A 300x80 image (3 x 2 pixelflow regions) with a small lit sphere in the
/// left half, and an imager when `imager` is given.
fn imaged(imager: &str) -> (Scene, Files) {
    let text = format!(
        "Format 300 80 1\nPixelSamples 2 2\nProjection \"perspective\" \"fov\" [30]\n{imager}\
         Translate 0 0 8\nWorldBegin\nLightSource \"distantlight\" 1\nTranslate -1.5 0 0\n\
         Surface \"plastic\"\nSphere 1 -1 1 360\nWorldEnd\n"
    );
    let mut files = Files::new();
    let id = files.add("imaged.rib", text.clone());
    (parse_scene(id, &text).expect("test scene parses"), files)
}

fn imager_shaders() -> ShaderSources {
    common::shader_set(&[("vignette.pf", VIGNETTE)])
}

#[test]
fn an_imager_runs_on_every_region_and_matches_the_reference() {
    let (scene, mut files) = imaged("Imager \"vignette\" \"width\" [300] \"strength\" [0.6]\n");
    let s = imager_shaders();
    let frame =
        render_with(&scene, &s, &preset(), &mut files, &RenderOptions::default()).expect("renders");
    let image = pfman_ref::render(&scene, &s).expect("the reference renders");
    let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
    assert!(c.compared > 20_000, "only {} pixels compared", c.compared);
    assert!(c.max_diff <= 2, "largest difference {}/255", c.max_diff);
    // the reference itself, by hand: an uncovered pixel gets background * fall
    let (x, y) = (290u32, 3u32);
    let dx = (f64::from(x) + 0.5 - 150.0) / 150.0;
    let fall = 1.0 - 0.6 * dx * dx;
    let px = image.pixel(x, y).expect("in the image");
    for (got, bg) in px.iter().zip([0.1, 0.2, 0.4]) {
        assert!((got - bg * fall).abs() < 1e-6, "{px:?}");
    }
    let k = ((y * 300 + x) * 3) as usize;
    assert_eq!(
        &frame.rgb8[k..k + 3],
        &[0.1, 0.2, 0.4].map(|c: f64| (c * fall * 255.0).round() as u8)[..]
    );
    // the imager ran once on each of the 6 regions, untouched ones included
    let st = &frame.stats;
    assert_eq!(st.regions, 6);
    assert_eq!(st.imager_runs, 6);
    assert!(st.imager_cycles > 0);
    assert!(
        st.region_cycles.iter().all(|&c| c > 0),
        "{:?}",
        st.region_cycles
    );
    assert!(st.shaders_compiled.contains(&"vignette".to_string()));
}

#[test]
fn without_an_imager_no_imager_stage_runs() {
    let (scene, mut files) = imaged("");
    let s = imager_shaders();
    let frame =
        render_with(&scene, &s, &preset(), &mut files, &RenderOptions::default()).expect("renders");
    let st = &frame.stats;
    assert_eq!((st.imager_runs, st.imager_cycles), (0, 0));
    assert!(!st.shaders_compiled.contains(&"vignette".to_string()));
    // regions the sphere does not touch cost nothing
    assert!(st.region_cycles.contains(&0), "{:?}", st.region_cycles);
}

#[test]
fn an_imager_naming_a_surface_is_the_wrong_kind() {
    let (scene, mut files) = imaged("Imager \"matte\"\n");
    let s = imager_shaders();
    let ds = render_with(&scene, &s, &preset(), &mut files, &RenderOptions::default())
        .expect_err("must fail");
    assert_eq!(ds[0].code, "E0733");
    assert!(
        ds[0].message.contains("not an image shader"),
        "{}",
        ds[0].message
    );
    assert!(ds[0].primary.is_some());
}

#[test]
fn an_unknown_shader_names_the_searched_files_that_do_not_parse() {
    let (scene, mut files) = scene("");
    let mut s = ShaderSources::new();
    // `printing` with `;` between parameters: its header does not parse
    s.add("printing.pf", PRINTING.replacen(',', ";", 1));
    s.add_standard();
    let ds = render_with(&scene, &s, &preset(), &mut files, &RenderOptions::default())
        .expect_err("must fail");
    assert_eq!(ds[0].code, "E0730");
    assert!(
        ds[0]
            .notes
            .iter()
            .any(|n| n.contains("syntax errors") && n.contains("printing.pf")),
        "{:?}",
        ds[0].notes
    );
}

#[test]
fn progress_counts_every_region_once() {
    let (scene, mut files) = imaged("");
    let s = imager_shaders();
    let seen = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = seen.clone();
    let opts = RenderOptions {
        progress: Some(std::sync::Arc::new(move |done, total| {
            log.lock()
                .unwrap_or_else(|e| e.into_inner())
                .push((done, total));
        })),
        ..RenderOptions::default()
    };
    let frame = render_with(&scene, &s, &preset(), &mut files, &opts).expect("renders");
    let mut calls = seen.lock().unwrap_or_else(|e| e.into_inner()).clone();
    calls.sort_unstable();
    // 3 x 2 regions: each reported once, counting up to the total
    assert_eq!(frame.stats.regions, 6);
    assert_eq!(calls, (1..=6).map(|n| (n, 6)).collect::<Vec<_>>());
}
