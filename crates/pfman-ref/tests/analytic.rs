//! Analytic checks of the reference renderer itself: each expected value is
//! computed here from the scene's geometry, not taken from earlier output.

use pfman_diag::FileId;
use pfman_hir::sources::ShaderSources;
use pfman_ref::{Image, render, sample_hit};
use pfman_scene::{Scene, parse_scene};

fn scene(text: &str) -> Scene {
    match parse_scene(FileId(0), text) {
        Ok(s) => s,
        Err(d) => panic!("scene does not parse: {d:?}"),
    }
}

fn fixture(name: &str) -> Scene {
    let path = format!(
        "{}/../../fixtures/scenes/{name}",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).expect("fixture exists");
    scene(&text)
}

fn rendered(s: &Scene) -> Image {
    render(s, &ShaderSources::standard()).unwrap_or_else(|e| panic!("render failed: {e}"))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}

/// Where the eye ray through the center of pixel (x, y) meets the sphere of
/// radius `r` centered at eye-space `c` (nearest root), and the outward normal.
fn sphere_hit(s: &Scene, x: u32, y: u32, c: [f64; 3], r: f64) -> Option<([f64; 3], [f64; 3])> {
    let (o, d) = s
        .camera
        .raster_ray([f64::from(x) + 0.5, f64::from(y) + 0.5]);
    let oc = [o[0] - c[0], o[1] - c[1], o[2] - c[2]];
    let a = dot(d, d);
    let b = 2.0 * dot(oc, d);
    let cc = dot(oc, oc) - r * r;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return None;
    }
    let t = (-b - disc.sqrt()) / (2.0 * a);
    let p = [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]];
    let n = norm([p[0] - c[0], p[1] - c[1], p[2] - c[2]]);
    Some((p, n))
}

#[test]
fn matte_sphere_under_a_distant_light_is_kd_cl_n_dot_l() {
    let s = fixture("matte-sphere.rib");
    let img = rendered(&s);
    // the light travels along +z (from (0,0,0) to (0,0,1)): L = (0, 0, -1)
    let l = [0.0, 0.0, -1.0];
    let mut checked = 0;
    for y in (0..64).step_by(3) {
        for x in (0..64).step_by(3) {
            let got = img.pixel(x, y).unwrap();
            match sphere_hit(&s, x, y, [0.0, 0.0, 5.0], 1.0) {
                Some((_, n)) if !img.is_silhouette(x, y) => {
                    let want = 0.8 * dot(n, l).max(0.0);
                    for c in got {
                        assert!((c - want).abs() < 1e-9, "pixel {x},{y}: {c} vs {want}");
                    }
                    checked += 1;
                }
                None => assert_eq!(got, [0.0; 3], "background at {x},{y}"),
                _ => {}
            }
        }
    }
    assert!(checked > 50, "only {checked} pixels checked");
    // the center faces the light: 0.8 exactly
    let c = img.pixel(32, 32).unwrap();
    assert!(
        (c[0] - 0.8 * dot(sphere_hit(&s, 32, 32, [0.0, 0.0, 5.0], 1.0).unwrap().1, l)).abs()
            < 1e-12
    );
}

#[test]
fn a_red_matte_sphere_stays_red() {
    let s = fixture("colored-sphere.rib");
    let img = rendered(&s);
    let mut lit = 0;
    for y in 0..64 {
        for x in 0..64 {
            let [r, g, b] = img.pixel(x, y).unwrap();
            assert_eq!((g, b), (0.0, 0.0), "green/blue at {x},{y}");
            if r > 0.2 {
                lit += 1;
            }
        }
    }
    assert!(lit > 100);
    // ambient 0.2 + distant light from (-1, 1, -1): Ci.r = 0.2 + max(0, N·L̂)
    let (_, n) = sphere_hit(&s, 32, 32, [0.0, 0.0, 5.0], 1.0).unwrap();
    let l = norm([-1.0, 1.0, -1.0]);
    let want = 0.2 + dot(n, l).max(0.0);
    assert!((img.pixel(32, 32).unwrap()[0] - want).abs() < 1e-9);
}

#[test]
fn constant_gives_cs_exactly() {
    let s = scene(
        "Format 8 8 1\nWorldBegin\nColor [0.3 0.6 0.9]\nOpacity [1 1 1]\nSurface \"constant\"\n\
         Translate 0 0 1\nPolygon \"P\" [-2 -2 0  2 -2 0  2 2 0  -2 2 0]\nWorldEnd\n",
    );
    let img = rendered(&s);
    for y in 0..8 {
        for x in 0..8 {
            assert_eq!(img.pixel(x, y).unwrap(), [0.3, 0.6, 0.9]);
        }
    }
    assert_eq!(img.to_rgb8()[..3], [77, 153, 230]);
}

/// A matte plane at z = 4 facing the eye (orthographic camera), lit by `light`.
fn plane_scene(light: &str) -> Scene {
    scene(&format!(
        "Format 32 32 1\nScreenWindow -4 4 -4 4\nWorldBegin\n{light}\n\
         Surface \"matte\" \"Ka\" [0]\nPolygon \"P\" [-4 -4 4  4 -4 4  4 4 4  -4 4 4]\nWorldEnd\n"
    ))
}

fn raster_to_plane(s: &Scene, x: u32, y: u32) -> [f64; 3] {
    let (o, _) = s
        .camera
        .raster_ray([f64::from(x) + 0.5, f64::from(y) + 0.5]);
    [o[0], o[1], 4.0]
}

#[test]
fn pointlight_falls_off_with_the_square_of_the_distance() {
    let s = plane_scene("LightSource \"pointlight\" 1 \"intensity\" [3] \"from\" [1 -1 1]");
    let img = rendered(&s);
    let from = [1.0, -1.0, 1.0];
    for (x, y) in [(16, 16), (3, 5), (28, 30), (20, 9)] {
        let p = raster_to_plane(&s, x, y);
        let to_light = [from[0] - p[0], from[1] - p[1], from[2] - p[2]];
        let d2 = dot(to_light, to_light);
        // the plane's normal faces the eye: (0, 0, -1)
        let want = 3.0 / d2 * dot([0.0, 0.0, -1.0], norm(to_light));
        let got = img.pixel(x, y).unwrap()[1];
        assert!((got - want).abs() < 1e-9, "{x},{y}: {got} vs {want}");
    }
    // doubling the distance quarters the light (straight below the light)
    // pixel (16, 16) is centered at (0.125, -0.125): the lights sit straight above it
    let near = plane_scene("LightSource \"pointlight\" 1 \"from\" [0.125 -0.125 3]");
    let far = plane_scene("LightSource \"pointlight\" 1 \"from\" [0.125 -0.125 2]");
    let (a, b) = (rendered(&near), rendered(&far));
    let ra = a.pixel(16, 16).unwrap()[0];
    let rb = b.pixel(16, 16).unwrap()[0];
    let p = raster_to_plane(&near, 16, 16);
    let want = |z: f64| {
        let v = [0.125 - p[0], -0.125 - p[1], z - 4.0];
        dot([0.0, 0.0, -1.0], norm(v)) / dot(v, v)
    };
    assert!((ra - want(3.0)).abs() < 1e-9 && (rb - want(2.0)).abs() < 1e-9);
    assert!(
        (ra - 1.0).abs() < 1e-12 && (rb - 0.25).abs() < 1e-12,
        "{ra} {rb}"
    );
}

#[test]
fn spotlight_cone_inside_edge_and_outside() {
    // the spot at (0,0,0) points down +z at the plane z = 4; cone 0.3 rad, delta 0.1
    let s = plane_scene(
        "LightSource \"spotlight\" 1 \"from\" [0 0 0] \"to\" [0 0 1] \
         \"coneangle\" [0.3] \"conedeltaangle\" [0.1] \"beamdistribution\" [2]",
    );
    let img = rendered(&s);
    let expected = |p: [f64; 3]| {
        let l = norm(p); // light → surface
        let cosangle = l[2];
        if cosangle < 0.3f64.cos() - 1e-12 {
            return 0.0;
        }
        let t = ((cosangle - 0.3f64.cos()) / (0.2f64.cos() - 0.3f64.cos())).clamp(0.0, 1.0);
        let smooth = t * t * (3.0 - 2.0 * t);
        let cl = cosangle.powi(2) / dot(p, p) * smooth;
        cl * dot([0.0, 0.0, -1.0], [-l[0], -l[1], -l[2]])
    };
    let mut inside = 0;
    let mut edge = 0;
    let mut outside = 0;
    for y in 0..32 {
        for x in 0..32 {
            let p = raster_to_plane(&s, x, y);
            let want = expected(p);
            let got = img.pixel(x, y).unwrap()[2];
            assert!((got - want).abs() < 1e-9, "{x},{y}: {got} vs {want}");
            let ang = norm(p)[2].acos();
            if ang < 0.2 {
                inside += 1;
                assert!(got > 0.0);
            } else if ang < 0.3 {
                edge += 1;
                assert!(got < expected([0.0, 0.0, 4.0]));
            } else {
                outside += 1;
                assert_eq!(got, 0.0);
            }
        }
    }
    assert!(
        inside > 0 && edge > 0 && outside > 0,
        "{inside} {edge} {outside}"
    );
}

#[test]
fn each_standard_surface_under_each_light_type() {
    let lights = [
        "LightSource \"ambientlight\" 1 \"intensity\" [0.3]",
        "LightSource \"distantlight\" 1 \"from\" [-1 1 -1] \"to\" [0 0 0]",
        "LightSource \"pointlight\" 1 \"intensity\" [12] \"from\" [-2 2 1]",
        "LightSource \"spotlight\" 1 \"intensity\" [12] \"from\" [-2 2 1] \"to\" [0 0 5] \
         \"coneangle\" [0.6]",
    ];
    for surface in ["constant", "matte", "plastic", "metal"] {
        for light in lights {
            let s = scene(&format!(
                "Format 24 24 1\nProjection \"perspective\" \"fov\" [40]\nWorldBegin\n{light}\n\
                 Color [0.8 0.6 0.4]\nSurface \"{surface}\"\nTranslate 0 0 5\nSphere 1 -1 1 360\nWorldEnd\n"
            ));
            let img = render(&s, &ShaderSources::standard())
                .unwrap_or_else(|e| panic!("{surface} under {light}: {e}"));
            let mut max = 0.0f64;
            for c in &img.color {
                for &v in c {
                    assert!((0.0..10.0).contains(&v), "{surface}: {v}");
                    max = max.max(v);
                }
            }
            assert!(max > 0.0, "{surface} under {light} is black");
            let ambient = light.contains("ambient");
            if surface == "constant" {
                assert_eq!(img.pixel(12, 12).unwrap(), [0.8, 0.6, 0.4]);
            } else if !ambient && surface != "metal" {
                // the lights sit up and to the left: that side is brighter
                let lit = img.pixel(8, 8).unwrap();
                let dark = img.pixel(16, 16).unwrap();
                assert!(
                    lit[0] > dark[0],
                    "{surface} under {light}: {lit:?} vs {dark:?}"
                );
            }
        }
    }
}

#[test]
fn sample_hit_reports_the_sphere_geometry() {
    let s = fixture("matte-sphere.rib");
    let h = sample_hit(&s, &ShaderSources::standard(), [32.0, 32.0])
        .unwrap()
        .expect("the center sees the sphere");
    assert!((h.depth - 4.0).abs() < 1e-12);
    assert!((h.n[2] + 1.0).abs() < 1e-12);
    assert!(
        sample_hit(&s, &ShaderSources::standard(), [0.5, 0.5])
            .unwrap()
            .is_none()
    );
}

#[test]
fn binding_errors_say_what_is_wrong() {
    let bad = |text: &str| match render(&scene(text), &ShaderSources::standard()) {
        Err(e) => e,
        Ok(_) => panic!("rendered: {text}"),
    };
    let base = |surf: &str| {
        format!("Format 4 4 1\nWorldBegin\n{surf}\nPolygon \"P\" [0 0 1  1 0 1  1 1 1]\nWorldEnd\n")
    };
    let e = bad(&base("Surface \"glass\""));
    assert!(
        e.message.contains("no surface shader named `glass`"),
        "{}",
        e.message
    );
    assert!(e.message.contains("<builtin>/matte.pf"), "{}", e.message);
    assert!(e.span.is_some());
    let e = bad(&base("Surface \"matte\" \"Kx\" [1]"));
    assert!(
        e.message.contains("no parameter `Kx`") && e.message.contains("Ka, Kd"),
        "{}",
        e.message
    );
    let e = bad(&base("Surface \"matte\" \"Kd\" [1 2]"));
    assert!(e.message.contains("gives 2 values"), "{}", e.message);
    let e = bad(&base("Surface \"matte\" \"Kd\" \"high\""));
    assert!(e.message.contains("gives strings"), "{}", e.message);
    let e = bad(&base("Surface \"pointlight\""));
    assert!(e.message.contains("is a light shader"), "{}", e.message);
}

#[test]
fn polygon_edges_are_covered_once() {
    // two triangles sharing a diagonal that passes through sample centres:
    // every sample is covered exactly once, so the constant color is exact
    let s = scene(
        "Format 8 8 1\nScreenWindow -4 4 -4 4\nWorldBegin\nSurface \"constant\"\n\
         PointsPolygons [3 3] [0 1 2  0 2 3] \"P\" [-3.5 -3.5 1  3.5 -3.5 1  3.5 3.5 1  -3.5 3.5 1]\n\
         \"uniform color Cs\" [1 0 0  0 0 1]\nWorldEnd\n",
    );
    let img = rendered(&s);
    let mut red = 0;
    let mut blue = 0;
    for y in 0..8 {
        for x in 0..8 {
            match img.pixel(x, y).unwrap() {
                [1.0, 0.0, 0.0] => red += 1,
                [0.0, 0.0, 1.0] => blue += 1,
                [0.0, 0.0, 0.0] => {}
                other => panic!("a sample covered twice or blended at {x},{y}: {other:?}"),
            }
        }
    }
    // 7×7 sample centres inside; the 7 on the diagonal belong to one triangle
    assert_eq!(red + blue, 49);
    assert!(red == 28 || blue == 28, "{red} {blue}");
}

#[test]
fn demo_renders_to_png() {
    let path = format!(
        "{}/../../fixtures/scenes/demo.rib",
        env!("CARGO_MANIFEST_DIR")
    );
    // at 128×128: the same square framing for a sixteenth of the samples
    let mut s = fixture("demo.rib");
    s.camera.width = 128;
    s.camera.height = 128;
    let img = rendered(&s);
    assert_eq!((img.width, img.height), (128, 128));
    let out = std::env::temp_dir().join("pfman-ref-demo.png");
    img.write_png(&out).expect("png written");
    assert!(std::fs::metadata(&out).unwrap().len() > 1000, "{path}");
    // the ground and the three spheres cover most of the frame
    let covered = img.coverage.iter().filter(|&&c| c > 0.0).count();
    assert!(covered > img.coverage.len() / 3);
}

#[test]
fn silhouettes_are_marked_with_one_sample_per_pixel() {
    let s = fixture("matte-sphere.rib");
    let img = rendered(&s);
    // the center and the corners are not on the silhouette; some pixel on each
    // row through the sphere is
    assert!(!img.is_silhouette(32, 32) && !img.is_silhouette(0, 0));
    let row: Vec<bool> = (0..64).map(|x| img.is_silhouette(x, 32)).collect();
    let first = row
        .iter()
        .position(|&b| b)
        .expect("an edge on the middle row");
    // the edge pixel pair straddles coverage: one covered, one not
    let covered = |x: u32| img.coverage[(32 * 64 + x) as usize] > 0.0;
    assert_ne!(covered(first as u32), covered(first as u32 + 1));
}

#[test]
fn per_vertex_colors_interpolate_over_the_fan_triangles() {
    let s = fixture("per-vertex.rib");
    let img =
        render(&s, &ShaderSources::for_dirs(&s.shader_dirs())).unwrap_or_else(|e| panic!("{e}"));
    // pixel (19, 19) is centred at (0.4375, -0.4375), in the triangle P0 P1 P2
    // with barycentrics (0.28125, 0.4375, 0.28125); the constant quad is in front
    let want = [0.28125, 0.4375, 0.28125];
    let got = img.pixel(19, 19).unwrap();
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{got:?}");
    }
}

#[test]
fn comparison_finds_the_worst_pixel_and_skips_silhouettes() {
    let s = fixture("matte-sphere.rib");
    let img = rendered(&s);
    let mut other = img.to_rgb8();
    let same = img.compare_rgb8(&other, true).unwrap();
    assert_eq!((same.max_diff, same.worst), (0, None));
    assert_eq!(same.compared + same.skipped, 64 * 64);
    assert!(same.skipped > 0);
    // change the center by 3 and a silhouette pixel by 200
    let center = (32 * 64 + 32) * 3;
    other[center + 1] = other[center + 1].wrapping_add(3);
    let edge = (0..64 * 64).find(|&i| img.silhouette[i]).unwrap();
    other[edge * 3] = other[edge * 3].wrapping_add(200);
    let c = img.compare_rgb8(&other, true).unwrap();
    assert_eq!((c.max_diff, c.worst), (3, Some((32, 32))));
    let all = img.compare_rgb8(&other, false).unwrap();
    assert!(all.max_diff >= 56);
    assert!(img.compare_rgb8(&other[3..], true).is_err());
}

/// A flat shader's color on a polygon filling a 4×4 frame.
fn flat_color(shader: &str, name: &str) -> [f64; 3] {
    let mut shaders = ShaderSources::new();
    shaders.add("inv.pf", shader);
    shaders.add_standard();
    let s = scene(&format!(
        "Format 4 4 1\nWorldBegin\n  Surface \"{name}\"\n  Polygon \"P\" [-10 -10 5  10 -10 5  10 10 5  -10 10 5]\nWorldEnd\n"
    ));
    let img = render(&s, &shaders).unwrap_or_else(|e| panic!("render failed: {e}"));
    img.pixel(1, 1).expect("a pixel")
}

#[test]
fn a_matrix_divisor_is_an_inverse() {
    // m = [[4, 7], [2, 6]]: det 10, inverse [[0.6, −0.7], [−0.2, 0.4]] (by hand);
    // {1, 2} / m = {1·0.6 + 2·(−0.2), 1·(−0.7) + 2·0.4} = {0.2, 0.1};
    // (2 / m)[1][1] = 0.8; s = [[1, 2], [2, 4]] is singular: 1 / s is zero.
    // The matrices vary (px_rc_s), so nothing is folded at compile time.
    let c = flat_color(
        "surface inv(float px_rc_s, float px_rc_ci[3]) {
            float one = 1 + 0 * px_rc_s;
            float m[2][2] = {{4 * one, 7}, {2, 6}};
            float sing[2][2] = {{one, 2}, {2, 4}};
            float v[2] = {1, 2} / m;
            px_rc_ci = {v[0], v[1], (2 / m)[1][1] - 0.5 + (1 / sing)[0][0]};
        }",
        "inv",
    );
    let want = [0.2, 0.1, 0.3];
    for (g, w) in c.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{c:?} vs {want:?}");
    }
    // 3×3 with a row exchange: m = [[0, 4, 0], [2, 0, 0], [1, 0, 1]], inverse by
    // hand [[0, 1/2, 0], [1/4, 0, 0], [0, −1/2, 1]]
    let c = flat_color(
        "surface inv3(float px_rc_s, float px_rc_ci[3]) {
            float z = 0 * px_rc_s;
            float m[3][3] = {{z, 4, 0}, {2, 0, 0}, {1, 0, 1}};
            float i[3][3] = 1 / m;
            px_rc_ci = {i[0][1], i[1][0], i[2][1] + 1};
        }",
        "inv3",
    );
    let want = [0.5, 0.25, 0.5];
    for (g, w) in c.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{c:?} vs {want:?}");
    }
}

#[test]
fn badly_scaled_matrices_invert_by_the_scale_invariant_rule() {
    // issue 13, defect 4: diag(1, 1, 1e-7, 1) and diag(2e5, 1, 1, 1) are well
    // conditioned (rows equilibrated, every pivot 1); scale(1, 1, 0) is singular
    use pfman_ref::builtins::inverse;
    let diag = |d: [f64; 4]| {
        let mut m = vec![0.0; 16];
        for (i, x) in d.iter().enumerate() {
            m[i * 4 + i] = *x;
        }
        m
    };
    let rel = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-15 * y.abs())
    };
    assert!(rel(
        &inverse(&diag([1.0, 1.0, 1e-7, 1.0]), 4),
        &diag([1.0, 1.0, 1e7, 1.0])
    ));
    assert!(rel(
        &inverse(&diag([2e5, 1.0, 1.0, 1.0]), 4),
        &diag([5e-6, 1.0, 1.0, 1.0])
    ));
    assert_eq!(inverse(&diag([1.0, 1.0, 0.0, 1.0]), 4), vec![0.0; 16]);
    // [[1, 1], [1, 1 + e]]: singular for e = 2^-22, inverted for e = 2^-18
    assert_eq!(
        inverse(&[1.0, 1.0, 1.0, 1.0 + 2f64.powi(-22)], 2),
        vec![0.0; 4]
    );
    let e = 2f64.powi(-18);
    let inv = inverse(&[1.0, 1.0, 1.0, 1.0 + e], 2);
    // condition number about 2^20: f64 keeps about 1e-10 of it
    let want = [1.0 + 1.0 / e, -1.0 / e, -1.0 / e, 1.0 / e];
    assert!(
        inv.iter()
            .zip(want)
            .all(|(x, y)| (x - y).abs() <= 1e-9 * y.abs()),
        "{inv:?}"
    );
    // through a shader: a varying diag(1, 1e-7) times its inverse is the identity
    let c = flat_color(
        "surface inv(float px_rc_s, float px_rc_ci[3]) {
            float one = 1 + 0 * px_rc_s;
            float m[2][2] = {{one, 0}, {0, 1e-7 * one}};
            float i[2][2] = 1 / m;
            px_rc_ci = {i[0][0], i[1][1] * 1e-7, i[0][1]};
        }",
        "inv",
    );
    let want = [1.0, 1.0, 0.0];
    for (g, w) in c.iter().zip(want) {
        assert!((g - w).abs() < 1e-6, "{c:?} vs {want:?}");
    }
}

#[test]
fn the_wedge_of_two_vectors_is_their_antisymmetric_product() {
    // (s + 3, 1) ∧ (2, s + 3) with s = 0 on this polygon: [0][1] = 3·3 − 1·2 = 7;
    // fixed 4-vectors (3, 1, 0, 0) ∧ (2, 3, 1, 1): [0][2] = 3·1 − 0·2 = 3,
    // [3][1] = 0·3 − 1·1 = −1, so 0.5 + [3][1]/4 = 0.25 (by hand)
    let c = flat_color(
        "surface w(float px_rc_s, float px_rc_ci[3]) {
            float u[2] = {px_rc_s + 3, 1};
            float v[2] = {2, px_rc_s + 3};
            fixed<8,4> a[4] = {3 + px_rc_s, 1, 0, 0};
            fixed<8,4> b[4] = {2, 3 + px_rc_s, 1, 1};
            float w[2][2] = u ^ v;
            px_rc_ci = {w[0][1] / 10, (a ^ b)[0][2] / 10, 0.5 + (a ^ b)[3][1] / 4};
        }",
        "w",
    );
    let want = [0.7, 0.3, 0.25];
    for (g, w) in c.iter().zip(want) {
        assert!((g - w).abs() < 1e-12, "{c:?} vs {want:?}");
    }
}
