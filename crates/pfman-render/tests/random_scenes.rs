//! Random small scenes: spheres, cut spheres and triangles (with and without
//! per-vertex colors) at random places and angles, perspective or orthographic,
//! every standard surface, one or two lights of random kinds. The pipeline never
//! panics, and where it renders, it agrees with the reference renderer within
//! 2/255 off silhouettes.

mod common;

use proptest::prelude::*;

#[derive(Clone, Debug)]
enum Prim {
    Sphere {
        at: [f64; 3],
        r: f64,
        zcut: f64,
        thetamax: f64,
    },
    /// With per-vertex colors when the second part is given.
    Triangle([[f64; 3]; 3], Option<[[f64; 3]; 3]>),
}

fn coord() -> impl Strategy<Value = f64> {
    -2.0..2.0f64
}

fn color() -> impl Strategy<Value = [f64; 3]> {
    (0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64).prop_map(|(r, g, b)| [r, g, b])
}

fn point() -> impl Strategy<Value = [f64; 3]> {
    (coord(), coord(), -1.5..1.5f64).prop_map(|(x, y, z)| [x, y, z])
}

fn prim() -> impl Strategy<Value = Prim> {
    prop_oneof![
        (
            point(),
            0.2..1.5f64,
            0.3..1.0f64,
            prop_oneof![Just(360.0), 90.0..360.0f64]
        )
            .prop_map(|(at, r, zcut, thetamax)| Prim::Sphere {
                at,
                r,
                zcut,
                thetamax
            }),
        (
            [point(), point(), point()],
            prop::option::of([color(), color(), color()])
        )
            .prop_map(|(v, c)| Prim::Triangle(v, c)),
    ]
}

const SURFACES: &[&str] = &["constant", "matte", "plastic", "metal"];
const LIGHTS: &[&str] = &[
    "LightSource \"ambientlight\" {id} \"intensity\" [0.3]",
    "LightSource \"distantlight\" {id} \"from\" [1 2 -3] \"to\" [0 0 0]",
    "LightSource \"pointlight\" {id} \"from\" [-1 2 -3] \"intensity\" [8]",
    "LightSource \"spotlight\" {id} \"from\" [0 3 -3] \"to\" [0 0 0] \"intensity\" [12] \"coneangle\" [0.4]",
];

fn scene_text(
    prims: &[(Prim, usize, [f64; 3], [f64; 3])],
    lights: &[usize],
    samples: u32,
    ortho: bool,
) -> String {
    let projection = if ortho {
        "Projection \"orthographic\"\nScreenWindow -3 3 -2.4 2.4"
    } else {
        "Projection \"perspective\" \"fov\" [50]"
    };
    let mut s = format!(
        "Format 40 32 1\nPixelSamples {samples} {samples}\n{projection}\n\
         Translate 0 0 6\nWorldBegin\n"
    );
    for (k, l) in lights.iter().enumerate() {
        s.push_str(&LIGHTS[*l].replace("{id}", &(k + 1).to_string()));
        s.push('\n');
    }
    for (p, surf, rot, color) in prims {
        s.push_str("AttributeBegin\n");
        s.push_str(&format!("Color [{} {} {}]\n", color[0], color[1], color[2]));
        s.push_str(&format!("Surface \"{}\"\n", SURFACES[*surf]));
        match p {
            Prim::Sphere {
                at,
                r,
                zcut,
                thetamax,
            } => {
                s.push_str(&format!("Translate {} {} {}\n", at[0], at[1], at[2]));
                s.push_str(&format!(
                    "Rotate {} 1 0 0\nRotate {} 0 1 0\nRotate {} 0 0 1\n",
                    rot[0], rot[1], rot[2]
                ));
                s.push_str(&format!(
                    "Sphere {r} {} {} {thetamax}\n",
                    -r * zcut,
                    r * zcut
                ));
            }
            Prim::Triangle(v, cs) => {
                let list = |v: &[[f64; 3]; 3]| {
                    v.iter()
                        .map(|p| format!("{} {} {}", p[0], p[1], p[2]))
                        .collect::<Vec<_>>()
                        .join("  ")
                };
                s.push_str(&format!("Polygon \"P\" [{}]", list(v)));
                if let Some(c) = cs {
                    s.push_str(&format!(" \"Cs\" [{}]", list(c)));
                }
                s.push('\n');
            }
        }
        s.push_str("AttributeEnd\n");
    }
    s.push_str("WorldEnd\n");
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn random_scenes_match_the_reference(
        prims in prop::collection::vec(
            (prim(), 0..SURFACES.len(), [0.0..360.0f64, 0.0..360.0f64, 0.0..360.0f64],
             [0.1..1.0f64, 0.1..1.0f64, 0.1..1.0f64]),
            1..4,
        ),
        lights in prop::collection::vec(0..LIGHTS.len(), 1..3),
        samples in 1u32..3,
        ortho in any::<bool>(),
    ) {
        let text = scene_text(&prims, &lights, samples, ortho);
        let (scene, mut files) = common::scene_named("random.rib", &text);
        let frame = pfman_render::render(
            &scene,
            &pfman_hir::sources::ShaderSources::standard(),
            &common::pixelflow(),
            &mut files,
        );
        let frame = match frame {
            Ok(f) => f,
            // a coded error (a degenerate primitive, say) is an answer too
            Err(ds) => {
                prop_assert!(ds.iter().all(|d| d.code.starts_with('E')), "{ds:?}");
                return Ok(());
            }
        };
        let image = common::reference(&scene);
        let c = image.compare_rgb8(&frame.rgb8, true).expect("same size");
        prop_assert!(
            c.max_diff <= 2,
            "{}/255 at {:?} over {} pixels in\n{text}",
            c.max_diff,
            c.worst,
            c.compared
        );
    }
}
