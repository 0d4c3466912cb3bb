//! Every kind of bad input: its code, its place, and (snapshots) how it reads.

use pfman_diag::{Diagnostic, Files};
use pfman_scene::*;

/// Parses `text` as `scene.rib`; the diagnostics and their rendering.
fn diags(text: &str) -> (Vec<Diagnostic>, String) {
    let mut files = Files::new();
    let id = files.add("scene.rib", text);
    let diags = match parse_scene(id, text) {
        Ok(_) => Vec::new(),
        Err(d) => d,
    };
    let shown = diags
        .iter()
        .map(|d| pfman_diag::render_human(&files, d, false))
        .collect();
    (diags, shown)
}

fn codes_of(text: &str) -> Vec<String> {
    diags(text).0.into_iter().map(|d| d.code).collect()
}

/// Line and column of each diagnostic.
fn places(text: &str) -> Vec<(String, usize, usize)> {
    let mut files = Files::new();
    let id = files.add("scene.rib", text);
    let Err(d) = parse_scene(id, text) else {
        return Vec::new();
    };
    d.iter()
        .map(|d| {
            let p = files.position(id, d.primary.as_ref().map_or(0, |s| s.range.start));
            (d.code.clone(), p.line, p.column)
        })
        .collect()
}

macro_rules! snap {
    ($name:literal, $text:expr) => {{
        let (d, shown) = diags($text);
        assert!(!d.is_empty(), "no diagnostics for {:?}", $text);
        insta::assert_snapshot!($name, shown);
    }};
}

fn w(body: &str) -> String {
    format!("WorldBegin\n{body}\nWorldEnd\n")
}

#[test]
fn unknown_directive_suggests_the_nearest() {
    snap!("unknown_directive", &w("Spher 1 -1 1 360"));
    assert_eq!(places(&w("  Translat 0 0 1")), [("E0706".into(), 2, 3)]);
    let (d, _) = diags(&w("attributebegin"));
    assert_eq!(d[0].help.as_deref(), Some("did you mean `AttributeBegin`?"));
    let (d, _) = diags(&w("Frobnicate"));
    assert_eq!(
        d[0].help.as_deref(),
        Some("docs/scene-format.md lists the directives this subset reads")
    );
}

#[test]
fn wrong_argument_counts_and_types() {
    snap!("translate_two_numbers", &w("Translate 1 2"));
    snap!("rotate_string", "Rotate \"x\" 0 1 0\nWorldBegin WorldEnd");
    assert_eq!(codes_of(&w("Translate 1 2 3 4")), ["E0707"]);
    assert_eq!(codes_of(&w("Translate [1 2 3 4]")), ["E0707"]);
    assert_eq!(codes_of(&w("Color 1 0")), ["E0707"]);
    assert_eq!(codes_of(&w("AttributeBegin 1 AttributeEnd")), ["E0707"]);
    assert_eq!(codes_of(&w("Identity 3")), ["E0707"]);
    assert_eq!(codes_of(&w("Sphere 1 -1 1")), ["E0707"]);
    assert_eq!(codes_of(&w("Surface 1")), ["E0707"]);
    assert_eq!(codes_of(&w("Surface \"\"")), ["E0707"]);
    assert_eq!(codes_of(&w("Surface")), ["E0707"]);
    assert_eq!(codes_of(&w("ConcatTransform [1 0 0 0]")), ["E0707"]);
    assert_eq!(
        codes_of(&w("PointsPolygons [3.5] [0 1 2] \"P\" [0 0 0 1 0 0 0 1 0]")),
        ["E0707"]
    );
    assert_eq!(codes_of(&w("PointsPolygons \"x\"")), ["E0707"]);
}

#[test]
fn malformed_parameter_lists() {
    snap!("parameter_without_value", &w("Surface \"matte\" \"Kd\""));
    snap!(
        "bad_declaration",
        &w("Surface \"matte\" \"uniform colour Kd\" [1 0 0]")
    );
    snap!(
        "value_does_not_fit_declaration",
        &w("Surface \"plastic\" \"color specularcolor\" [1 0]")
    );
    assert_eq!(codes_of(&w("Surface \"matte\" 0.5 [1]")), ["E0708"]);
    assert_eq!(
        codes_of(&w("Surface \"matte\" \"string Kd\" [1]")),
        ["E0708"]
    );
    assert_eq!(
        codes_of(&w("Surface \"matte\" \"float[0] Kd\" [1]")),
        ["E0708"]
    );
    assert_eq!(
        codes_of(&w("Surface \"matte\" \"uniform float Kd extra\" [1]")),
        ["E0708"]
    );
    assert_eq!(codes_of(&w("Surface \"matte\" \"\" [1]")), ["E0708"]);
    assert_eq!(codes_of(&w("Sphere 1 -1 1 360 \"P\" [0 0 0]")), ["E0708"]);
    assert_eq!(
        codes_of(&w("Sphere 1 -1 1 360 \"Cs\" [\"red\"]")),
        ["E0708"]
    );
    snap!(
        "duplicate_parameter",
        &w("Surface \"matte\" \"Kd\" [0.5] \"Kd\" [0.6]")
    );
}

#[test]
fn unbalanced_blocks() {
    snap!("world_end_without_begin", "WorldEnd\n");
    snap!(
        "attribute_end_at_top",
        "WorldBegin\nWorldEnd\nAttributeEnd\n"
    );
    snap!(
        "missing_end_at_eof",
        "WorldBegin\n  AttributeBegin\n    Sphere 1 -1 1 360\n"
    );
    snap!(
        "wrong_end",
        "WorldBegin\nAttributeBegin\nTransformBegin\nAttributeEnd\nWorldEnd\n"
    );
    assert_eq!(
        places("WorldBegin\nAttributeBegin\nTransformBegin\nAttributeEnd\nWorldEnd\n"),
        [("E0709".into(), 4, 1)]
    );
    assert_eq!(
        codes_of("AttributeBegin\nWorldBegin\nWorldEnd\nAttributeEnd\n"),
        ["E0709"]
    );
    assert_eq!(codes_of(&w("TransformEnd")), ["E0709"]);
    // The block still works after the error: the primitive after it is inside.
    let text = "WorldBegin AttributeBegin TransformBegin AttributeEnd Sphere 1 -1 1 360 WorldEnd";
    assert_eq!(codes_of(text), ["E0709"]);
}

#[test]
fn world_structure() {
    snap!(
        "primitive_outside_world",
        "Sphere 1 -1 1 360\nWorldBegin\nWorldEnd\n"
    );
    snap!("no_world", "Format 64 64 1\n");
    assert_eq!(codes_of("WorldBegin WorldEnd Sphere 1 -1 1 360"), ["E0710"]);
    assert_eq!(
        codes_of("LightSource \"pointlight\" 1 WorldBegin WorldEnd"),
        ["E0710"]
    );
    assert_eq!(
        codes_of("WorldBegin WorldEnd WorldBegin WorldEnd"),
        ["E0710"]
    );
    assert_eq!(codes_of(""), ["E0710"]);
    snap!("option_inside_world", &w("Format 64 64 1"));
    for d in [
        "PixelSamples 2 2",
        "Projection \"orthographic\"",
        "ScreenWindow -1 1 -1 1",
        "Exposure 1 1",
        "Imager \"x\"",
        "Option \"searchpath\" \"shader\" \"a\"",
    ] {
        assert_eq!(codes_of(&w(d)), ["E0711"], "{d}");
    }
}

#[test]
fn camera_errors() {
    snap!(
        "unknown_projection",
        "Projection \"perspectiv\"\nWorldBegin WorldEnd"
    );
    assert_eq!(
        codes_of("Projection \"fisheye\" WorldBegin WorldEnd"),
        ["E0712"]
    );
    assert_eq!(
        codes_of("Projection \"perspective\" \"fov\" [180] WorldBegin WorldEnd"),
        ["E0712"]
    );
    assert_eq!(
        codes_of("Projection \"perspective\" \"fov\" [0] WorldBegin WorldEnd"),
        ["E0712"]
    );
    assert_eq!(
        codes_of("Projection \"perspective\" \"fov\" [30 40] WorldBegin WorldEnd"),
        ["E0712"]
    );
    assert_eq!(
        codes_of("Projection \"perspective\" \"near\" [1] WorldBegin WorldEnd"),
        ["E0712"]
    );
    assert_eq!(
        codes_of("Projection \"orthographic\" \"fov\" [1] WorldBegin WorldEnd"),
        ["E0712"]
    );
    snap!("non_positive_format", "Format 0 480 1\nWorldBegin WorldEnd");
    assert_eq!(
        codes_of("Format 640.5 480 1 WorldBegin WorldEnd"),
        ["E0713"]
    );
    assert_eq!(
        codes_of("Format 100000 480 1 WorldBegin WorldEnd"),
        ["E0713"]
    );
    assert_eq!(codes_of("Format 640 480 0 WorldBegin WorldEnd"), ["E0713"]);
    snap!(
        "pixel_samples_zero",
        "PixelSamples 0 1\nWorldBegin WorldEnd"
    );
    assert_eq!(
        codes_of("PixelSamples 1.5 1 WorldBegin WorldEnd"),
        ["E0714"]
    );
    assert_eq!(
        codes_of("PixelSamples 1000 1 WorldBegin WorldEnd"),
        ["E0714"]
    );
    assert_eq!(
        codes_of("ScreenWindow 1 1 -1 1 WorldBegin WorldEnd"),
        ["E0717"]
    );
    assert_eq!(codes_of("Exposure 1 0 WorldBegin WorldEnd"), ["E0717"]);
    assert_eq!(codes_of("Exposure -1 1 WorldBegin WorldEnd"), ["E0717"]);
    snap!(
        "transform_before_projection",
        "Translate 0 0 5\nProjection \"perspective\"\nWorldBegin WorldEnd"
    );
}

#[test]
fn per_vertex_arrays_must_match_the_vertex_count() {
    snap!(
        "cs_wrong_length",
        &w("Polygon \"P\" [0 0 0  1 0 0  1 1 0  0 1 0]\n        \"Cs\" [1 0 0  0 1 0]")
    );
    assert_eq!(
        codes_of(&w("Polygon \"P\" [0 0 0  1 0 0  1 1 0] \"st\" [0 0 1 0]")),
        ["E0715"]
    );
    assert_eq!(codes_of(&w("Polygon \"P\" [0 0 0  1 0 0  1 1]")), ["E0715"]);
    assert_eq!(codes_of(&w("Polygon \"P\" [\"a\"]")), ["E0715"]);
    assert_eq!(
        codes_of(&w(
            "PointsPolygons [3] [0 1 2] \"P\" [0 0 0 1 0 0 0 1 0] \"uniform float q\" [1 2]"
        )),
        ["E0715"]
    );
    assert_eq!(
        codes_of(&w("Sphere 1 -1 1 360 \"varying float q\" [1 2 3]")),
        ["E0715"]
    );
    // The help says what the class needs.
    let (d, _) = diags(&w(
        "PointsPolygons [3 3] [0 1 2 0 2 1] \"P\" [0 0 0 1 0 0 0 1 0] \"uniform float q\" [1]",
    ));
    assert_eq!(d[0].help.as_deref(), Some("give one value per face"));
    let (d, _) = diags(&w(
        "Polygon \"P\" [0 0 0 1 0 0 0 1 0] \"varying float q\" [1]",
    ));
    assert_eq!(
        d[0].help.as_deref(),
        Some("give one value per vertex, or declare it uniform or constant")
    );
    // A sphere's varying variables have 4 values: its parametric corners.
    assert_eq!(
        codes_of(&w("Sphere 1 -1 1 360 \"varying float q\" [1 2 3 4]")),
        Vec::<String>::new()
    );
}

#[test]
fn bad_geometry() {
    snap!("polygon_without_p", &w("Polygon \"Cs\" [1 0 0]"));
    snap!(
        "index_out_of_range",
        &w("PointsPolygons [3] [0 1 7] \"P\" [0 0 0  1 0 0  0 1 0]")
    );
    assert_eq!(codes_of(&w("Polygon \"P\" [0 0 0  1 0 0]")), ["E0716"]);
    assert_eq!(codes_of(&w("Sphere 0 -1 1 360")), ["E0716"]);
    assert_eq!(
        codes_of(&w("PointsPolygons [2] [0 1] \"P\" [0 0 0 1 0 0]")),
        ["E0707"]
    );
    assert_eq!(
        codes_of(&w("PointsPolygons [3 3] [0 1 2] \"P\" [0 0 0 1 0 0 0 1 0]")),
        ["E0716"]
    );
    assert_eq!(
        codes_of(&w("PointsPolygons [] [] \"P\" [0 0 0 1 0 0 0 1 0]")),
        ["E0716"]
    );
    assert_eq!(codes_of(&w("Rotate 30 0 0 0")), ["E0717"]);
    assert_eq!(
        codes_of(&w("Scale 1e300 1e300 1e300 Scale 1e300 1e300 1e300")),
        ["E0717"]
    );
}

#[test]
fn unknown_options() {
    snap!(
        "unknown_option",
        "Option \"limits\" \"bucketsize\" [16 16]\nWorldBegin WorldEnd"
    );
    assert_eq!(
        codes_of("Option \"searchpath\" \"texture\" \"a\" WorldBegin WorldEnd"),
        ["E0718"]
    );
    assert_eq!(
        codes_of("Option \"searchpath\" \"shader\" [1] WorldBegin WorldEnd"),
        ["E0708"]
    );
}

#[test]
fn lexical_errors() {
    snap!("unterminated_string", &w("Surface \"matte\n"));
    snap!("malformed_number", &w("Translate 1.2.3 0 0"));
    snap!("unknown_character", &w("Sphere 1 -1 1 360 @"));
    snap!(
        "unclosed_array",
        &w("Surface \"matte\" \"Kd\" [0.5\nSphere 1 -1 1 360")
    );
    assert_eq!(codes_of(&w("Translate 1 2 3 ]")), ["E0704"]);
    assert_eq!(codes_of(&w("Translate [1 [2] 3]")), ["E0704"]);
    assert_eq!(
        codes_of(&w("Surface \"matte\" \"Kd\" [0.5 \"x\"]")),
        ["E0704"]
    );
    assert_eq!(codes_of("1 2 3 WorldBegin WorldEnd"), ["E0705"]);
    assert_eq!(
        places("\n  [1] \"x\" 2\nWorldBegin WorldEnd"),
        [("E0705".into(), 2, 3)]
    );
}

#[test]
fn several_errors_are_all_reported_in_order() {
    let text = "Format 0 0 1\nWorldBegin\nSpher 1\nTranslate 1\nPolygon \"P\" [0 0 0]\n";
    let got: Vec<(String, usize)> = places(text).into_iter().map(|(c, l, _)| (c, l)).collect();
    assert_eq!(
        got,
        [
            ("E0713".into(), 1),
            ("E0709".into(), 2),
            ("E0706".into(), 3),
            ("E0707".into(), 4),
            ("E0716".into(), 5),
        ]
    );
}
