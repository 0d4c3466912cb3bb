//! The example scenes in `fixtures/scenes/` parse cleanly and say what they mean.

use std::path::PathBuf;

use pfman_diag::Files;
use pfman_scene::*;

fn fixture(name: &str) -> Scene {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/scenes")
        .join(name);
    let mut files = Files::new();
    match parse_scene_file(&path, &mut files) {
        Ok(s) => s,
        Err(diags) => {
            let shown: String = diags
                .iter()
                .map(|d| pfman_diag::render_human(&files, d, false))
                .collect();
            panic!("{name} does not parse:\n{shown}");
        }
    }
}

const STANDARD: &[&str] = &[
    "constant",
    "matte",
    "metal",
    "plastic",
    "ambientlight",
    "distantlight",
    "pointlight",
    "spotlight",
];

/// The shading functions the fixture scenes' own shader folder defines
/// (`fixtures/scenes/shaders/*.pf`), found by their declarations.
fn own_shaders(dir: &std::path::Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir.join("shaders")).unwrap().flatten() {
        let text = std::fs::read_to_string(e.path()).unwrap_or_default();
        for line in text.lines() {
            for kind in ["surface ", "light ", "image "] {
                if let Some(rest) = line.trim_start().strip_prefix(kind)
                    && let Some((name, _)) = rest.split_once('(')
                {
                    out.push(name.trim().to_string());
                }
            }
        }
    }
    out
}

#[test]
fn every_fixture_parses_and_names_only_shaders_that_exist() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes");
    let own = own_shaders(&dir);
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".rib"))
        .collect();
    names.sort();
    assert!(names.len() >= 4, "{names:?}");
    for n in &names {
        let s = fixture(n);
        assert!(!s.primitives.is_empty(), "{n} has no primitives");
        for sh in s.surfaces.iter().chain(s.lights.iter().map(|l| &l.shader)) {
            assert!(
                STANDARD.contains(&sh.name.as_str()) || own.contains(&sh.name),
                "{n}: {} is neither a standard shader nor one of {own:?}",
                sh.name
            );
        }
    }
}

#[test]
fn the_matte_sphere_is_lit_by_one_distant_light() {
    let s = fixture("matte-sphere.rib");
    assert_eq!((s.camera.width, s.camera.height), (64, 64));
    assert_eq!(s.camera.projection, Projection::Perspective { fov: 40.0 });
    assert_eq!(s.camera.world_to_camera, Matrix::translate([0.0, 0.0, 5.0]));
    assert_eq!(s.lights.len(), 1);
    assert_eq!(s.lights[0].shader.name, "distantlight");
    let [sphere] = s.primitives.as_slice() else {
        panic!("{:?}", s.primitives)
    };
    assert_eq!(
        sphere.geometry,
        Geometry::Sphere {
            radius: 1.0,
            zmin: -1.0,
            zmax: 1.0,
            thetamax: 360.0
        }
    );
    assert_eq!(sphere.attributes.lights, [LightId(0)]);
    let matte = s.surface_of(sphere).unwrap();
    assert_eq!(matte.param("Kd").and_then(Param::numbers), Some(&[0.8][..]));
}

#[test]
fn the_colored_sphere_is_red() {
    let s = fixture("colored-sphere.rib");
    assert_eq!(s.primitives[0].attributes.color, [1.0, 0.0, 0.0]);
    assert_eq!(s.primitives[0].attributes.lights.len(), 2);
}

#[test]
fn the_demo_has_every_light_type_and_four_primitives() {
    let s = fixture("demo.rib");
    let lights: Vec<&str> = s.lights.iter().map(|l| l.shader.name.as_str()).collect();
    assert_eq!(
        lights,
        ["ambientlight", "distantlight", "pointlight", "spotlight"]
    );
    assert_eq!(s.camera.pixel_samples, [2, 2]);
    assert_eq!(s.primitives.len(), 4);
    let surfaces: Vec<&str> = s
        .primitives
        .iter()
        .map(|p| s.surface_of(p).unwrap().name.as_str())
        .collect();
    assert_eq!(surfaces, ["matte", "matte", "plastic", "metal"]);
    assert!(
        matches!(s.primitives[0].geometry, Geometry::Polygon { ref points } if points.len() == 4)
    );
    for p in &s.primitives {
        assert_eq!(p.attributes.lights.len(), 4);
    }
    // The metal sphere is translated, then rotated about x.
    let o2w = s.primitives[3].object_to_world;
    let expected =
        Matrix::translate([2.2, 0.0, 0.0]).mul(&Matrix::rotate(90.0, [1.0, 0.0, 0.0]).unwrap());
    assert!(o2w.approx_eq(&expected, 1e-12));
}

#[test]
fn the_per_vertex_scene_has_its_search_path_and_data() {
    let s = fixture("per-vertex.rib");
    let dirs: Vec<&str> = s.shader_path.iter().map(|d| d.path.as_str()).collect();
    assert_eq!(dirs, ["shaders", "."]);
    let base = s.base_dir.clone().unwrap();
    assert_eq!(s.shader_dirs(), [base.join("shaders"), base.join(".")]);
    let quad = &s.primitives[0];
    assert_eq!(quad.var("Cs").map(|v| v.class), Some(Class::Varying));
    assert_eq!(
        quad.var("st").and_then(|v| v.element(3)),
        Some(&[0.0, 1.0][..])
    );
    let mesh = &s.primitives[1];
    assert_eq!(mesh.var("Cs").map(|v| v.class), Some(Class::Uniform));
    assert_eq!(mesh.var("N").map(|v| v.class), Some(Class::Varying));
    assert!(
        mesh.object_to_world
            .approx_eq(&Matrix::translate([0.0, 0.0, 2.0]), 1e-12)
    );
    let plastic = s.surface_of(mesh).unwrap();
    assert_eq!(
        plastic
            .param("specularcolor")
            .and_then(|p| p.decl.clone())
            .map(|d| d.ty),
        Some(ParamType::Color)
    );
}
