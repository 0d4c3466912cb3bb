//! The interpreter on the language's features: each shader writes a color whose
//! expected value is worked out by hand here.

use pfman_diag::FileId;
use pfman_hir::sources::ShaderSources;
use pfman_ref::render;
use pfman_scene::parse_scene;

/// Renders a 2×2 orthographic image of one polygon covering the frame with the
/// surface `name` from `source`, and returns the color of pixel (0, 0).
fn shade(source: &str, name: &str, extra: &str) -> [f64; 3] {
    let text = format!(
        "Format 2 2 1\nScreenWindow -1 1 -1 1\nWorldBegin\n{extra}\nColor [0.25 0.5 0.75]\n\
         Surface \"{name}\"\nPolygon \"P\" [-2 -2 1  2 -2 1  2 2 1  -2 2 1]\nWorldEnd\n"
    );
    let scene = parse_scene(FileId(0), &text).unwrap_or_else(|d| panic!("{d:?}"));
    let mut shaders = ShaderSources::standard();
    shaders.add("test.pf", source);
    let img = render(&scene, &shaders).unwrap_or_else(|e| panic!("{name}: {e}"));
    img.pixel(0, 0).unwrap()
}

#[test]
fn fixed_point_stores_round_to_the_format() {
    let src = "surface fx(float px_rc_ci[3]) {\n\
               fixed<8,8> k = 0.3;\n\
               fixed<4,0> n = 17;\n\
               px_rc_ci = {k, (float) n / 100, (fixed<2,2>) 0.6};\n}\n";
    let c = shade(src, "fx", "");
    // 0.3 → round(76.8) / 256; 17 saturates a signed fixed<4,0> at 15; 0.6 → 2/4
    assert_eq!(c, [77.0 / 256.0, 0.15, 0.5]);
}

#[test]
fn user_functions_loops_break_and_nested_ifs() {
    let src = "float tri(float n) {\n  float s = 0;\n  float i;\n  for (i = 1; i <= n; i += 1) { s += i; }\n  return s;\n}\n\
               surface loops(float px_rc_s, float px_rc_ci[3]) {\n\
                 float x = 0;\n  float k = 0;\n\
                 while (k < 100) {\n    k += 1;\n    if (k > 2) {\n      if (k == 5) break;\n      x += k;\n    } else { x += 100; }\n  }\n\
                 float d = 0;\n  do d += 2; until (d >= 7);\n\
                 px_rc_ci = {tri(4), x, d};\n}\n";
    // tri(4) = 10; x = 100 + 100 + 3 + 4 = 207; d = 8
    assert_eq!(shade(src, "loops", ""), [10.0, 207.0, 8.0]);
}

#[test]
fn contraction_einstein_and_a_varying_index() {
    let src = "surface arr(float px_rc_s, float px_rc_cs[3], float px_rc_ci[3]) {\n\
                 float m[3][3] = {{1, 2, 0}, {0, 1, 0}, {0, 0, 3}};\n\
                 float v[3] = {1, 1, 2};\n\
                 float w[3] = m * v;\n\
                 float tr = m[$1][$1];\n\
                 float d = v[$1] * w[$1];\n\
                 float i = px_rc_s * 0 + 2.7;\n\
                 px_rc_ci = {w[0] + w[1], tr + d, px_rc_cs[i]};\n}\n";
    // w = (3, 1, 6); trace 5; v·w = 3 + 1 + 12 = 16; index 2.7 floors to 2: Cs[2]
    assert_eq!(shade(src, "arr", ""), [4.0, 21.0, 0.75]);
}

#[test]
fn cross_product_and_componentwise_products() {
    let src = "surface cr(float px_rc_cs[3], float px_rc_ci[3]) {\n\
                 float a[3] = {1, 0, 0};\n  float b[3] = {0, 1, 0};\n\
                 float c[3] = a ^ b;\n\
                 px_rc_ci[$1] = px_rc_cs[$1] * (c[$1] + 1);\n}\n";
    assert_eq!(shade(src, "cr", ""), [0.25, 0.5, 1.5]);
}

#[test]
fn illuminance_loops_over_the_lights_and_phong_follows_its_formula() {
    let src = "surface il(float px_rc_p[3], float px_rc_n[3], float px_rc_i[3],\n\
                 float px_rc_l[3], float px_rc_cl[3], float px_rc_ci[3]) {\n\
                 float sum[3] = {0, 0, 0};\n\
                 float count = 0;\n\
                 illuminance (px_rc_p) {\n    sum = sum + px_rc_cl;\n    count += 1;\n  }\n\
                 float nf[3] = faceforward(normalize(px_rc_n), px_rc_i);\n\
                 float ph[3] = phong(nf, -normalize(px_rc_i), 1);\n\
                 px_rc_ci = {sum[0], count, ph[0]};\n}\n";
    let lights = "LightSource \"distantlight\" 1 \"intensity\" [0.5] \"from\" [0 0 0] \"to\" [0 0 1]\n\
                  LightSource \"distantlight\" 2 \"intensity\" [0.25] \"from\" [0 0 0] \"to\" [1 0 1]\n\
                  LightSource \"ambientlight\" 3 \"intensity\" [7]";
    let c = shade(src, "il", lights);
    // two non-ambient lights; the ambient one is not in the loop
    assert_eq!(c[0], 0.75);
    assert_eq!(c[1], 2.0);
    // phong: N = (0,0,-1) (faces the eye), V = (0,0,-1) so R = (0,0,-1):
    // light 1 L̂ = (0,0,-1): R·L̂ = 1 → 0.5; light 2 L̂ = -(1,0,1)/√2: R·L̂ = 1/√2 → 0.25/√2
    let want = 0.5 + 0.25 / 2f64.sqrt();
    assert!((c[2] - want).abs() < 1e-12, "{} vs {want}", c[2]);
}

#[test]
fn a_surface_calling_a_surface_writes_the_same_pixel() {
    let src = "surface inner(float px_rc_cs[3], float px_rc_ci[3], float gain = 2) {\n\
                 px_rc_ci = gain * px_rc_cs;\n}\n\
               surface outer(float px_rc_ci[3]) {\n  inner();\n  px_rc_ci[$1] = px_rc_ci[$1] + 1;\n}\n";
    assert_eq!(shade(src, "outer", ""), [1.5, 2.0, 2.5]);
}

#[test]
fn scene_values_override_defaults_and_per_vertex_values_interpolate() {
    let src = "surface k(float px_rc_ci[3], float Kd = 0.5, float q = 0) {\n  px_rc_ci = {Kd, q, 0};\n}\n";
    let text = "Format 2 1 1\nScreenWindow -1 1 -0.5 0.5\nWorldBegin\nSurface \"k\" \"Kd\" [0.125]\n\
                Polygon \"P\" [-1 -1 1  1 -1 1  1 1 1  -1 1 1] \"varying float q\" [0 1 1 0]\nWorldEnd\n";
    let scene = parse_scene(FileId(0), text).unwrap_or_else(|d| panic!("{d:?}"));
    let mut shaders = ShaderSources::standard();
    shaders.add("k.pf", src);
    let img = render(&scene, &shaders).unwrap_or_else(|e| panic!("{e}"));
    // pixel centres at x = -0.5 and 0.5: q varies linearly with x from 0 to 1
    assert_eq!(img.pixel(0, 0).unwrap(), [0.125, 0.25, 0.0]);
    assert_eq!(img.pixel(1, 0).unwrap(), [0.125, 0.75, 0.0]);
}

#[test]
fn a_runaway_loop_is_an_error_not_a_hang() {
    let src = "surface spin(float px_rc_ci[3]) {\n  float x = 0;\n  while (1) { x += 1; }\n  px_rc_ci = {x, x, x};\n}\n";
    let scene = parse_scene(
        FileId(0),
        "Format 1 1 1\nWorldBegin\nSurface \"spin\"\nPolygon \"P\" [-2 -2 1  2 -2 1  0 2 1]\nWorldEnd\n",
    )
    .unwrap_or_else(|d| panic!("{d:?}"));
    let mut shaders = ShaderSources::standard();
    shaders.add("spin.pf", src);
    let e = render(&scene, &shaders).expect_err("stopped");
    assert!(e.message.contains("runaway"), "{}", e.message);
}

#[test]
fn a_broken_shader_the_scene_does_not_use_does_not_matter() {
    let src = "surface fine(float px_rc_ci[3]) {\n  px_rc_ci = {1, 1, 1};\n}\n\
               surface broken(float px_rc_ci[3]) {\n  px_rc_ci = undefined_name;\n}\n";
    assert_eq!(shade(src, "fine", ""), [1.0, 1.0, 1.0]);
    let scene = parse_scene(
        FileId(0),
        "Format 1 1 1\nWorldBegin\nSurface \"broken\"\nPolygon \"P\" [-2 -2 1  2 -2 1  0 2 1]\nWorldEnd\n",
    )
    .unwrap_or_else(|d| panic!("{d:?}"));
    let mut shaders = ShaderSources::standard();
    shaders.add("lib.pf", src);
    let e = render(&scene, &shaders).expect_err("a broken shader is an error");
    assert!(e.message.contains("does not check"), "{}", e.message);
}

#[test]
fn a_fixed_rendering_context_field_reads_its_format() {
    let src =
        "surface fc(fixed<8,7> px_rc_cs[3], float px_rc_ci[3]) {\n  px_rc_ci = px_rc_cs;\n}\n";
    // Color [0.25 0.5 0.75] is exact in fixed<8,7>
    assert_eq!(shade(src, "fc", ""), [0.25, 0.5, 0.75]);
    let src2 =
        "surface fc2(fixed<8,7> px_rc_s, float px_rc_ci[3]) {\n  px_rc_ci = {px_rc_s, 0, 0};\n}\n";
    let text = "Format 1 1 1\nScreenWindow -1 1 -1 1\nWorldBegin\nSurface \"fc2\"\n\
                Polygon \"P\" [-2 -2 1  2 -2 1  0 2 1] \"s\" [0.3 0.3 0.3]\nWorldEnd\n";
    let scene = parse_scene(FileId(0), text).unwrap_or_else(|d| panic!("{d:?}"));
    let mut shaders = ShaderSources::standard();
    shaders.add("fc2.pf", src2);
    let img = render(&scene, &shaders).unwrap_or_else(|e| panic!("{e}"));
    // 0.3 is not: round(38.4) / 128
    let s = img.pixel(0, 0).unwrap()[0];
    assert_eq!(s, 38.0 / 128.0);
}

#[test]
fn a_uniform_primitive_variable_binds_per_face() {
    let src = "surface uq(float px_rc_ci[3], float q = 0) {\n  px_rc_ci = {q, 0, 0};\n}\n";
    // two faces: the left half of the frame and the right half
    let text = "Format 2 1 1\nScreenWindow -1 1 -0.5 0.5\nWorldBegin\nSurface \"uq\"\n\
                PointsPolygons [4 4] [0 1 4 3  1 2 5 4]\n\
                \"P\" [-1 -1 1  0 -1 1  1 -1 1  -1 1 1  0 1 1  1 1 1]\n\
                \"uniform float q\" [0.25 0.75]\nWorldEnd\n";
    let scene = parse_scene(FileId(0), text).unwrap_or_else(|d| panic!("{d:?}"));
    let mut shaders = ShaderSources::standard();
    shaders.add("uq.pf", src);
    let img = render(&scene, &shaders).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(img.pixel(0, 0).unwrap()[0], 0.25);
    assert_eq!(img.pixel(1, 0).unwrap()[0], 0.75);
}
