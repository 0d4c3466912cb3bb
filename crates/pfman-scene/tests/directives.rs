//! Each directive's effect on the scene model, and RenderMan's stacks.

use pfman_diag::FileId;
use pfman_scene::*;

fn parse(text: &str) -> Scene {
    match parse_scene(FileId(0), text) {
        Ok(s) => s,
        Err(d) => panic!("unexpected diagnostics for\n{text}\n{d:#?}"),
    }
}

/// A scene with `body` inside the world.
fn world(body: &str) -> Scene {
    parse(&format!("WorldBegin\n{body}\nWorldEnd\n"))
}

fn close(a: &Matrix, b: &Matrix) -> bool {
    a.approx_eq(b, 1e-12)
}

fn m(rows: [[f64; 4]; 4]) -> Matrix {
    Matrix { m: rows }
}

#[test]
fn camera_defaults_follow_renderman() {
    let s = world("");
    let c = &s.camera;
    assert_eq!((c.width, c.height, c.pixel_aspect), (640, 480, 1.0));
    assert_eq!(c.pixel_samples, [1, 1]);
    assert_eq!(c.projection, Projection::Orthographic);
    assert_eq!(
        c.exposure,
        Exposure {
            gain: 1.0,
            gamma: 1.0
        }
    );
    assert_eq!(c.world_to_camera, Matrix::IDENTITY);
    // 640/480: the wider side spans [-4/3, 4/3].
    let w = c.screen_window();
    assert!((w[0] + 4.0 / 3.0).abs() < 1e-12 && (w[1] - 4.0 / 3.0).abs() < 1e-12);
    assert_eq!((w[2], w[3]), (-1.0, 1.0));
    assert!(s.primitives.is_empty() && s.lights.is_empty() && s.imager.is_none());
}

#[test]
fn options_set_the_camera() {
    let s = parse(
        "Format 100 200 2\nPixelSamples 3 2\nProjection \"perspective\" \"fov\" [30]\n\
         ScreenWindow -1 1 -0.5 0.5\nExposure 1.5 2.2\nImager \"background\" \"bgcolor\" [0 0 1]\n\
         WorldBegin\nWorldEnd",
    );
    let c = &s.camera;
    assert_eq!((c.width, c.height, c.pixel_aspect), (100, 200, 2.0));
    assert_eq!(c.pixel_samples, [3, 2]);
    assert_eq!(c.projection, Projection::Perspective { fov: 30.0 });
    assert_eq!(c.screen_window(), [-1.0, 1.0, -0.5, 0.5]);
    assert_eq!(
        c.exposure,
        Exposure {
            gain: 1.5,
            gamma: 2.2
        }
    );
    let imager = s.imager.as_ref().expect("an imager");
    assert_eq!(imager.name, "background");
    assert_eq!(
        imager.param("bgcolor").and_then(Param::numbers),
        Some(&[0.0, 0.0, 1.0][..])
    );
    // A tall frame (aspect 1/4): the default window spans the height.
    let s = parse("Format 100 400 1 WorldBegin WorldEnd");
    assert_eq!(s.camera.screen_window(), [-1.0, 1.0, -4.0, 4.0]);
    // Perspective without fov: 90 degrees.
    let s = parse("Projection \"perspective\" WorldBegin WorldEnd");
    assert_eq!(s.camera.projection, Projection::Perspective { fov: 90.0 });
}

#[test]
fn transforms_premultiply_as_renderman_does() {
    // Translate then Rotate: the object is rotated first, then translated.
    let s = world("Translate 1 2 3\nRotate 90 0 0 1\nSphere 1 -1 1 360");
    let expected = m([
        [0.0, -1.0, 0.0, 1.0],
        [1.0, 0.0, 0.0, 2.0],
        [0.0, 0.0, 1.0, 3.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    let o2w = s.primitives[0].object_to_world;
    assert!(close(&o2w, &expected), "{o2w:?}");
    // The object-space x axis points along world +y, the origin sits at (1, 2, 3).
    let p = o2w.transform_point([1.0, 0.0, 0.0]);
    assert!((p[0] - 1.0).abs() < 1e-12 && (p[1] - 3.0).abs() < 1e-12 && (p[2] - 3.0).abs() < 1e-12);

    // Scale then Translate: the translation is scaled.
    let s = world("Scale 2 3 4\nTranslate 1 1 1\nSphere 1 -1 1 360");
    let expected = m([
        [2.0, 0.0, 0.0, 2.0],
        [0.0, 3.0, 0.0, 3.0],
        [0.0, 0.0, 4.0, 4.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    assert!(close(&s.primitives[0].object_to_world, &expected));

    // Rotate 90 about x: y → z, z → -y.
    let s = world("Rotate 90 1 0 0\nSphere 1 -1 1 360");
    let expected = m([
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    assert!(close(&s.primitives[0].object_to_world, &expected));
}

#[test]
fn concat_transform_takes_renderman_row_vector_matrices() {
    // RenderMan's translation matrix has its translation in the last row.
    let s = world(
        "Scale 2 2 2\nConcatTransform [1 0 0 0  0 1 0 0  0 0 1 0  5 6 7 1]\nSphere 1 -1 1 360",
    );
    let expected = m([
        [2.0, 0.0, 0.0, 10.0],
        [0.0, 2.0, 0.0, 12.0],
        [0.0, 0.0, 2.0, 14.0],
        [0.0, 0.0, 0.0, 1.0],
    ]);
    assert!(close(&s.primitives[0].object_to_world, &expected));
    // The same 16 numbers bare.
    let s = world("ConcatTransform 1 0 0 0 0 1 0 0 0 0 1 0 5 6 7 1\nSphere 1 -1 1 360");
    assert!(close(
        &s.primitives[0].object_to_world,
        &Matrix::translate([5.0, 6.0, 7.0])
    ));
}

#[test]
fn the_camera_transform_is_what_is_current_at_world_begin() {
    let s = parse(
        "Translate 0 0 5\nRotate 90 0 1 0\nWorldBegin\nTranslate 1 0 0\nSphere 1 -1 1 360\nWorldEnd",
    );
    let w2c =
        Matrix::translate([0.0, 0.0, 5.0]).mul(&Matrix::rotate(90.0, [0.0, 1.0, 0.0]).unwrap());
    assert!(close(&s.camera.world_to_camera, &w2c));
    // World objects start from the identity.
    assert!(close(
        &s.primitives[0].object_to_world,
        &Matrix::translate([1.0, 0.0, 0.0])
    ));
    // Identity inside the world: object space = world space.
    let s = parse("Translate 0 0 5 WorldBegin Translate 1 0 0 Identity Sphere 1 -1 1 360 WorldEnd");
    assert!(close(&s.primitives[0].object_to_world, &Matrix::IDENTITY));
    assert!(close(
        &s.camera.world_to_camera,
        &Matrix::translate([0.0, 0.0, 5.0])
    ));
}

#[test]
fn transform_and_attribute_blocks_restore_what_they_saved() {
    let s = world(
        "Color 0 1 0\nTranslate 1 0 0\n\
         TransformBegin\n Translate 0 1 0\n Color 1 0 0\n Sphere 1 -1 1 360\nTransformEnd\n\
         Sphere 1 -1 1 360\n\
         AttributeBegin\n Translate 0 0 1\n Color 0 0 1\n Opacity 0.5 0.5 0.5\n Sphere 1 -1 1 360\nAttributeEnd\n\
         Sphere 1 -1 1 360",
    );
    let p = &s.primitives;
    assert_eq!(p.len(), 4);
    assert!(close(
        &p[0].object_to_world,
        &Matrix::translate([1.0, 1.0, 0.0])
    ));
    // TransformEnd restores the transform but not the color.
    assert!(close(
        &p[1].object_to_world,
        &Matrix::translate([1.0, 0.0, 0.0])
    ));
    assert_eq!(p[1].attributes.color, [1.0, 0.0, 0.0]);
    assert!(close(
        &p[2].object_to_world,
        &Matrix::translate([1.0, 0.0, 1.0])
    ));
    assert_eq!(
        (p[2].attributes.color, p[2].attributes.opacity),
        ([0.0, 0.0, 1.0], [0.5; 3])
    );
    // AttributeEnd restores both.
    assert!(close(
        &p[3].object_to_world,
        &Matrix::translate([1.0, 0.0, 0.0])
    ));
    assert_eq!(
        (p[3].attributes.color, p[3].attributes.opacity),
        ([1.0, 0.0, 0.0], [1.0; 3])
    );
}

#[test]
fn surfaces_bind_to_later_primitives_with_their_parameters() {
    let s = world(
        "Sphere 1 -1 1 360\nSurface \"matte\" \"Kd\" [0.8] \"uniform float Ka\" 0.5\nSphere 1 -1 1 360\n\
         AttributeBegin Surface \"metal\" Sphere 1 -1 1 360 AttributeEnd\nSphere 1 -1 1 360",
    );
    let names: Vec<Option<&str>> = s
        .primitives
        .iter()
        .map(|p| s.surface_of(p).map(|sh| sh.name.as_str()))
        .collect();
    assert_eq!(names, [None, Some("matte"), Some("metal"), Some("matte")]);
    let matte = &s.surfaces[0];
    let kd = matte.param("Kd").expect("Kd");
    assert_eq!(kd.values, Values::Numbers(vec![0.8]));
    assert_eq!(kd.decl, None);
    let ka = matte.param("Ka").expect("Ka");
    assert_eq!(
        ka.decl,
        Some(Decl {
            class: Some(Class::Uniform),
            ty: ParamType::Float,
            array_len: None
        })
    );
    assert_eq!(ka.values, Values::Numbers(vec![0.5]));
}

#[test]
fn parameter_values_keep_their_spans() {
    let text = "WorldBegin\nSurface \"plastic\" \"specularcolor\" [1 0.5 0]\nWorldEnd\n";
    let s = parse(text);
    let p = s.surfaces[0].param("specularcolor").expect("specularcolor");
    let slice = |sp: &pfman_diag::Span| &text[sp.range.clone()];
    assert_eq!(slice(&p.name_span), "\"specularcolor\"");
    assert_eq!(slice(&p.value_span), "[1 0.5 0]");
    let elems: Vec<&str> = p.element_spans.iter().map(slice).collect();
    assert_eq!(elems, ["1", "0.5", "0"]);
    assert_eq!(slice(&s.surfaces[0].name_span), "\"plastic\"");
}

#[test]
fn lights_join_the_current_light_list_with_their_transform() {
    let s = world(
        "LightSource \"ambientlight\" 1 \"intensity\" [0.2]\n\
         AttributeBegin\n Translate 0 3 0\n LightSource \"pointlight\" \"key\" \"from\" [0 0 0]\n Sphere 1 -1 1 360\nAttributeEnd\n\
         Sphere 1 -1 1 360",
    );
    assert_eq!(s.lights.len(), 2);
    assert_eq!(s.lights[0].handle.as_deref(), Some("1"));
    assert_eq!(s.lights[1].handle.as_deref(), Some("key"));
    assert!(close(
        &s.lights[1].light_to_world,
        &Matrix::translate([0.0, 3.0, 0.0])
    ));
    assert_eq!(
        s.lights[1].shader.param("from").and_then(Param::numbers),
        Some(&[0.0, 0.0, 0.0][..])
    );
    // Inside the block both lights shine; after it only the first.
    assert_eq!(s.primitives[0].attributes.lights, [LightId(0), LightId(1)]);
    assert_eq!(s.primitives[1].attributes.lights, [LightId(0)]);
    let names: Vec<&str> = s
        .lights_of(&s.primitives[0])
        .map(|l| l.shader.name.as_str())
        .collect();
    assert_eq!(names, ["ambientlight", "pointlight"]);
    // A light with no handle and one parameter.
    let s = world("LightSource \"distantlight\" \"to\" [0 0 1]");
    assert_eq!(s.lights[0].handle, None);
    assert!(s.lights[0].shader.param("to").is_some());
}

#[test]
fn spheres_clamp_z_to_the_radius() {
    let s = world("Sphere 2 -5 1 180\nSphere 0.5 [-1 1 360]");
    assert_eq!(
        s.primitives[0].geometry,
        Geometry::Sphere {
            radius: 2.0,
            zmin: -2.0,
            zmax: 1.0,
            thetamax: 180.0
        }
    );
    assert_eq!(
        s.primitives[1].geometry,
        Geometry::Sphere {
            radius: 0.5,
            zmin: -0.5,
            zmax: 0.5,
            thetamax: 360.0
        }
    );
}

#[test]
fn polygons_carry_per_vertex_variables() {
    let s = world(
        "Polygon \"P\" [0 0 0  1 0 0  1 1 0  0 1 0] \"Cs\" [1 0 0  0 1 0  0 0 1  1 1 1] \"st\" [0 0 1 0 1 1 0 1] \"N\" [0 0 1 0 0 1 0 0 1 0 0 1]\n\
         Polygon \"P\" [0 0 0  1 0 0  0 1 0] \"Cs\" [1 0 0] \"Kd\" [0.3]",
    );
    let quad = &s.primitives[0];
    let Geometry::Polygon { points } = &quad.geometry else {
        panic!("{:?}", quad.geometry)
    };
    assert_eq!(
        points,
        &[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0]
        ]
    );
    let cs = quad.var("Cs").expect("Cs");
    assert_eq!(
        (cs.class, cs.ty, cs.components),
        (Class::Varying, Some(ParamType::Color), 3)
    );
    assert_eq!(cs.element(2), Some(&[0.0, 0.0, 1.0][..]));
    let st = quad.var("st").expect("st");
    assert_eq!((st.class, st.components), (Class::Varying, 2));
    assert_eq!(st.element(1), Some(&[1.0, 0.0][..]));
    assert_eq!(quad.var("P").map(|v| v.class), Some(Class::Vertex));
    assert_eq!(quad.var("N").map(|v| v.ty), Some(Some(ParamType::Normal)));
    // One color for a triangle: one for the primitive; an undeclared name: constant.
    let tri = &s.primitives[1];
    assert_eq!(tri.var("Cs").map(|v| v.class), Some(Class::Uniform));
    let kd = tri.var("Kd").expect("Kd");
    assert_eq!((kd.class, kd.ty, kd.components), (Class::Constant, None, 1));
}

#[test]
fn points_polygons_share_points_and_count_by_class() {
    let s = world(
        "PointsPolygons [3 3] [0 1 2  0 2 3] \"P\" [0 0 0  1 0 0  1 1 0  0 1 0]\n\
         \"uniform color Cs\" [1 0 0  0 1 0] \"facevarying float[2] st\" [0 0 1 0 1 1  0 0 1 1 0 1]\n\
         \"varying float q\" [1 2 3 4]",
    );
    let p = &s.primitives[0];
    let Geometry::PointsPolygons {
        nverts,
        vertices,
        points,
    } = &p.geometry
    else {
        panic!()
    };
    assert_eq!(
        (nverts.as_slice(), vertices.as_slice(), points.len()),
        (&[3, 3][..], &[0, 1, 2, 0, 2, 3][..], 4)
    );
    assert_eq!(p.geometry.count(Class::Uniform), 2);
    assert_eq!(p.geometry.count(Class::Varying), 4);
    assert_eq!(p.geometry.count(Class::FaceVarying), 6);
    assert_eq!(p.var("Cs").map(|v| v.class), Some(Class::Uniform));
    let st = p.var("st").expect("st");
    assert_eq!((st.class, st.components), (Class::FaceVarying, 2));
    assert_eq!(
        p.var("q").map(|v| (v.class, v.components)),
        Some((Class::Varying, 1))
    );
}

#[test]
fn the_shader_search_path_splits_and_expands() {
    let s = parse(
        "Option \"searchpath\" \"shader\" [\"lib:/abs/shaders\"]\n\
         Option \"searchpath\" \"string shader\" \"mine:&\"\nWorldBegin WorldEnd",
    );
    let dirs: Vec<&str> = s.shader_path.iter().map(|d| d.path.as_str()).collect();
    assert_eq!(dirs, ["mine", "lib", "/abs/shaders"]);
    let mut s = s;
    s.base_dir = Some("/scenes".into());
    let resolved: Vec<String> = s
        .shader_dirs()
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    assert_eq!(resolved, ["/scenes/mine", "/scenes/lib", "/abs/shaders"]);
    // No search path: the scene's folder; `&` first time: the default.
    let mut s = parse("WorldBegin WorldEnd");
    s.base_dir = Some("/scenes".into());
    assert_eq!(s.shader_dirs(), [std::path::PathBuf::from("/scenes")]);
    let s = parse("Option \"searchpath\" \"shader\" \"&:x\" WorldBegin WorldEnd");
    let dirs: Vec<&str> = s.shader_path.iter().map(|d| d.path.as_str()).collect();
    assert_eq!(dirs, [".", "x"]);
}

#[test]
fn attributes_set_before_the_world_carry_into_it() {
    let s = parse("Color 0.5 0.5 0.5 Surface \"constant\" WorldBegin Sphere 1 -1 1 360 WorldEnd");
    assert_eq!(s.primitives[0].attributes.color, [0.5; 3]);
    assert_eq!(
        s.surface_of(&s.primitives[0]).map(|s| s.name.as_str()),
        Some("constant")
    );
}

#[test]
fn parse_scene_file_records_the_folder_and_the_file() {
    let dir = std::env::temp_dir().join(format!("pfman-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("a.rib");
    std::fs::write(&path, "WorldBegin\nSpher 1 -1 1 360\nWorldEnd\n").unwrap();
    let mut files = pfman_diag::Files::new();
    let diags = parse_scene_file(&path, &mut files).unwrap_err();
    let shown = pfman_diag::render_human(&files, &diags[0], false);
    assert!(shown.contains("a.rib:2:1"), "{shown}");
    assert!(shown.contains("did you mean `Sphere`?"), "{shown}");
    assert_eq!(check_scene_file(&path, &mut files).len(), 1);
    std::fs::write(&path, "WorldBegin\nWorldEnd\n").unwrap();
    let scene = parse_scene_file(&path, &mut files).unwrap();
    assert_eq!(scene.base_dir.as_deref(), Some(dir.as_path()));
    assert!(check_scene_file(&path, &mut files).is_empty());
    let missing = parse_scene_file(&dir.join("missing.rib"), &mut files).unwrap_err();
    assert_eq!(missing[0].code, "E0700");
    assert!(missing[0].primary.is_none());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_camera_maps_world_points_to_raster_as_renderman_does() {
    // 200×100, fov 90: screen window [-2, 2] × [-1, 1]; tan(45°) = 1.
    let s = parse(
        "Format 200 100 1 Projection \"perspective\" \"fov\" [90] Translate 0 0 5 WorldBegin WorldEnd",
    );
    let c = &s.camera;
    let near = |a: [f64; 3], b: [f64; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-9);
    // The world origin is 5 in front of the eye: the image center.
    assert!(near(
        c.world_to_raster([0.0, 0.0, 0.0]).unwrap(),
        [100.0, 50.0, 5.0]
    ));
    // (5, 5, 0) is at 45° up and right: screen (1, 1), the top edge, x three quarters across.
    assert!(near(
        c.world_to_raster([5.0, 5.0, 0.0]).unwrap(),
        [150.0, 0.0, 5.0]
    ));
    // (-10, -5, 5) at depth 10: screen (-1, -0.5).
    assert!(near(
        c.world_to_raster([-10.0, -5.0, 5.0]).unwrap(),
        [50.0, 75.0, 10.0]
    ));
    // Behind the eye: not visible.
    assert_eq!(c.world_to_raster([0.0, 0.0, -6.0]), None);
    // The ray through a raster point hits what maps there.
    let (o, d) = c.raster_ray([150.0, 0.0]);
    assert_eq!(o, [0.0; 3]);
    assert!(near(d, [1.0, 1.0, 1.0]));
    // Orthographic: screen = camera x, y; rays along +z.
    let s = parse("Format 100 100 1 ScreenWindow -10 10 -10 10 WorldBegin WorldEnd");
    let c = &s.camera;
    assert!(near(
        c.world_to_raster([5.0, 5.0, 3.0]).unwrap(),
        [75.0, 25.0, 3.0]
    ));
    let (o, d) = c.raster_ray([75.0, 25.0]);
    assert!(near(o, [5.0, 5.0, 0.0]) && near(d, [0.0, 0.0, 1.0]));
    assert_eq!(
        c.raster_to_screen(c.screen_to_raster([1.5, -2.5])),
        [1.5, -2.5]
    );
}
