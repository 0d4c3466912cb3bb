//! The scene side: shader lookup and binding, visibility per sample, the
//! rendering context, the box filter and the image. The rules are those of
//! `docs/rendering.md`.

use std::path::Path;

use pfman_hir::Database;
use pfman_hir::hir::{Attr, ShadingKind};
use pfman_hir::item_tree::ItemLoc;
use pfman_hir::sources::ShaderSources;
use pfman_hir::ty::Ty;
use pfman_scene::{Camera, Class, Geometry, Matrix, Primitive, Projection, Scene, ShaderRef};

use crate::eval::{LightInstance, LoadedShaders, Machine};
use crate::value::{Val, add, convert, dot, normalize, scale, sub};

/// A problem that stops the reference from rendering a scene: a shader it cannot
/// find or bind, or a shader that fails while running. `span` points into the
/// scene where the scene is at fault.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderError {
    pub message: String,
    pub span: Option<pfman_diag::Span>,
}

impl std::fmt::Display for RenderError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for RenderError {}

fn rerr<T>(message: impl Into<String>, span: Option<pfman_diag::Span>) -> Result<T, RenderError> {
    Err(RenderError {
        message: message.into(),
        span,
    })
}

/// The rendered image: f64 RGB per pixel after the box filter (before exposure),
/// how much of each pixel was covered, and which pixels lie on a silhouette.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    /// Row-major, top row first.
    pub color: Vec<[f64; 3]>,
    /// The fraction of the pixel's samples that hit a primitive.
    pub coverage: Vec<f64>,
    /// A pixel whose samples do not all see the same primitive (or some see
    /// none): an edge, where another renderer may differ by a sample.
    pub silhouette: Vec<bool>,
    pub exposure: pfman_scene::Exposure,
}

impl Image {
    fn index(&self, x: u32, y: u32) -> Option<usize> {
        (x < self.width && y < self.height).then(|| (y * self.width + x) as usize)
    }
    /// The filtered color of pixel `(x, y)` (`None` outside the image).
    pub fn pixel(&self, x: u32, y: u32) -> Option<[f64; 3]> {
        self.color.get(self.index(x, y)?).copied()
    }
    pub fn is_silhouette(&self, x: u32, y: u32) -> bool {
        self.index(x, y)
            .and_then(|i| self.silhouette.get(i).copied())
            .unwrap_or(false)
    }
    /// A pixel's value as the image stores it: `(gain · c)^(1/gamma)` clamped
    /// to [0, 1], times `max`, rounded (half away from zero).
    pub fn exposed_level(&self, c: f64, max: f64) -> f64 {
        let g = (self.exposure.gain * c).max(0.0);
        let v = if self.exposure.gamma == 1.0 {
            g
        } else {
            g.powf(1.0 / self.exposure.gamma)
        };
        (v.clamp(0.0, 1.0) * max).round()
    }
    /// 8-bit RGB, row-major.
    pub fn to_rgb8(&self) -> Vec<u8> {
        self.color
            .iter()
            .flat_map(|c| c.map(|x| self.exposed_level(x, 255.0) as u8))
            .collect()
    }
    /// 16-bit RGB, row-major.
    pub fn to_rgb16(&self) -> Vec<u16> {
        self.color
            .iter()
            .flat_map(|c| c.map(|x| self.exposed_level(x, 65535.0) as u16))
            .collect()
    }
    /// How `other` (8-bit RGB, row-major, the size of this image, as
    /// [`Image::to_rgb8`] lays it out) differs from this image's 8-bit values:
    /// the largest channel difference and where, over every pixel, or over the
    /// pixels off a silhouette when `skip_silhouettes`.
    pub fn compare_rgb8(
        &self,
        other: &[u8],
        skip_silhouettes: bool,
    ) -> Result<Comparison, RenderError> {
        let mine = self.to_rgb8();
        if other.len() != mine.len() {
            return rerr(
                format!(
                    "the images differ in size: {} bytes against the reference's {} ({}×{} RGB)",
                    other.len(),
                    mine.len(),
                    self.width,
                    self.height
                ),
                None,
            );
        }
        let mut c = Comparison {
            max_diff: 0,
            worst: None,
            compared: 0,
            skipped: 0,
        };
        for (i, (a, b)) in mine.chunks(3).zip(other.chunks(3)).enumerate() {
            if skip_silhouettes && self.silhouette.get(i).copied().unwrap_or(false) {
                c.skipped += 1;
                continue;
            }
            c.compared += 1;
            let d = a
                .iter()
                .zip(b)
                .map(|(x, y)| x.abs_diff(*y))
                .max()
                .unwrap_or(0);
            if d > c.max_diff {
                c.max_diff = d;
                let w = self.width.max(1) as usize;
                c.worst = Some(((i % w) as u32, (i / w) as u32));
            }
        }
        Ok(c)
    }

    /// Writes an 8-bit RGB PNG.
    pub fn write_png(&self, path: &Path) -> Result<(), RenderError> {
        let file = std::fs::File::create(path).map_err(|e| RenderError {
            message: format!("cannot create {}: {e}", path.display()),
            span: None,
        })?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let fail = |e: png::EncodingError| RenderError {
            message: format!("cannot write {}: {e}", path.display()),
            span: None,
        };
        let mut w = enc.write_header().map_err(fail)?;
        w.write_image_data(&self.to_rgb8()).map_err(fail)?;
        Ok(())
    }
}

/// The result of [`Image::compare_rgb8`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Comparison {
    /// The largest difference of any channel, in 1/255 steps.
    pub max_diff: u8,
    /// The first pixel where it occurs (`None` when the images agree).
    pub worst: Option<(u32, u32)>,
    /// Pixels compared and pixels skipped (silhouettes).
    pub compared: usize,
    pub skipped: usize,
}

/// A shader with its uniform parameters bound.
#[derive(Clone, Debug)]
struct BoundShader {
    func: ItemLoc,
    args: Vec<Val>,
    /// Parameters a primitive variable gives per vertex: (parameter index,
    /// variable name, its class).
    varying: Vec<(usize, String)>,
}

/// Everything known of one primitive before its samples are shaded.
struct Prepared<'s> {
    prim: &'s Primitive,
    object_to_eye: Matrix,
    eye_to_object: Matrix,
    normal_to_eye: Matrix,
    surface: BoundShader,
    lights: Vec<LightInstance>,
    /// Polygon faces as eye-space vertex lists with their vertex indices into
    /// the primitive variables (vertex / facevarying), and the face index.
    faces: Vec<Face>,
}

struct Face {
    /// Eye-space positions.
    eye: Vec<[f64; 3]>,
    /// Index of each vertex into the vertex-class variables.
    vertex: Vec<usize>,
    /// Index of each vertex into the facevarying variables.
    facevarying: Vec<usize>,
    face: usize,
    normal: [f64; 3],
}

/// What a sample sees: the nearest hit.
#[derive(Clone, Debug)]
pub struct Hit {
    /// Index into `Scene::primitives`.
    pub prim: usize,
    /// Eye-space depth (z).
    pub depth: f64,
    pub p: [f64; 3],
    /// Unit geometric / interpolated normal (eye space).
    pub n: [f64; 3],
    pub i: [f64; 3],
    pub s: f64,
    pub t: f64,
    /// How to interpolate a primitive variable: weights per value index of
    /// each class.
    interp: Interp,
}

#[derive(Clone, Debug)]
enum Interp {
    /// Bilinear over the sphere's 4 corners (u, v).
    Sphere { u: f64, v: f64 },
    /// A polygon face: per-vertex weights (perspective-correct barycentrics).
    Face {
        face: usize,
        vertex: Vec<(usize, f64)>,
        facevarying: Vec<(usize, f64)>,
    },
}

/// Renders `scene` with the shaders of `shaders`, one sample at a time.
pub fn render(scene: &Scene, shaders: &ShaderSources) -> Result<Image, RenderError> {
    let db = Database::new();
    let prog = LoadedShaders::new(&db, shaders.source_files(&db));
    let prepared = prepare(scene, &prog, shaders)?;
    // the imager, bound before any pixel is shaded so a bad one fails at once;
    // its parameters are taken as the scene gives them
    let imager = match &scene.imager {
        Some(im) => Some(bind(
            &prog,
            shaders,
            im,
            ShadingKind::Image,
            &Matrix::IDENTITY,
            None,
        )?),
        None => None,
    };
    let cam = &scene.camera;
    let [sx, sy] = cam.pixel_samples;
    let (sx, sy) = (sx.max(1), sy.max(1));
    let n = (cam.width as usize) * (cam.height as usize);
    let mut color = vec![[0.0; 3]; n];
    let mut coverage = vec![0.0; n];
    let mut silhouette = vec![false; n];
    // the primitive the first sample of each pixel sees
    let mut first: Vec<Option<usize>> = vec![None; n];
    let per = f64::from(sx * sy);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let idx = (py * cam.width + px) as usize;
            let mut sum = [0.0; 3];
            let mut hits = 0u32;
            let mut seen: Option<Option<usize>> = None;
            let mut mixed = false;
            for j in 0..sy {
                for i in 0..sx {
                    let r = [
                        f64::from(px) + (f64::from(i) + 0.5) / f64::from(sx),
                        f64::from(py) + (f64::from(j) + 0.5) / f64::from(sy),
                    ];
                    let hit = visible(cam, &prepared, r);
                    let who = hit.as_ref().map(|h| h.prim);
                    match seen {
                        None => seen = Some(who),
                        Some(w) if w != who => mixed = true,
                        _ => {}
                    }
                    if let Some(h) = hit {
                        hits += 1;
                        let c = shade(&prog, &prepared, &h)?;
                        sum = add(sum, c);
                    }
                }
            }
            let cover = f64::from(hits) / per;
            let mut filtered = scale(sum, 1.0 / per);
            if let Some(im) = &imager {
                filtered = image_pixel(&prog, im, [px, py], filtered, cover, &scene.imager)?;
            }
            if let Some(slot) = color.get_mut(idx) {
                *slot = filtered;
            }
            if let Some(slot) = coverage.get_mut(idx) {
                *slot = cover;
            }
            if let Some(slot) = silhouette.get_mut(idx) {
                *slot = mixed;
            }
            if let Some(slot) = first.get_mut(idx) {
                *slot = seen.flatten();
            }
        }
    }
    // a pixel is on a silhouette when its samples see different primitives (or
    // some see none), or when a 4-neighbour's first sample sees another one than
    // its own: there another renderer's rounding may move the edge by a sample
    let mut grown = silhouette.clone();
    let (w, h) = (i64::from(cam.width), i64::from(cam.height));
    let at = |x: i64, y: i64| first.get((y * w + x) as usize).copied().flatten();
    for y in 0..h {
        for x in 0..w {
            let me = at(x, y);
            let edge = [(-1, 0), (1, 0), (0, -1), (0, 1)].iter().any(|(dx, dy)| {
                let (nx, ny) = (x + dx, y + dy);
                (0..w).contains(&nx) && (0..h).contains(&ny) && at(nx, ny) != me
            });
            if edge && let Some(s) = grown.get_mut((y * w + x) as usize) {
                *s = true;
            }
        }
    }
    Ok(Image {
        width: cam.width,
        height: cam.height,
        color,
        coverage,
        silhouette: grown,
        exposure: cam.exposure,
    })
}

/// The imager stage at one pixel (`docs/rendering.md`): the image function runs
/// with `px_rc_ci` the box-filtered color, `px_rc_oi` the coverage in each
/// channel, `px_rc_p` the pixel center in raster space (`x + ½, y + ½, 0`), and
/// what it leaves in `px_rc_ci` is the pixel's color.
fn image_pixel(
    prog: &LoadedShaders<'_>,
    im: &BoundShader,
    [x, y]: [u32; 2],
    color: [f64; 3],
    coverage: f64,
    sref: &Option<ShaderRef>,
) -> Result<[f64; 3], RenderError> {
    let mut m = Machine::new(prog, &[]);
    m.rc.insert(
        "px_rc_p",
        Val::vec3([f64::from(x) + 0.5, f64::from(y) + 0.5, 0.0]),
    );
    m.rc.insert("px_rc_ci", Val::vec3(color));
    m.rc.insert("px_rc_oi", Val::vec3([coverage; 3]));
    m.run_shading(im.func, &im.args).map_err(|e| RenderError {
        message: format!("while running the imager at pixel {x},{y}: {}", e.message),
        span: sref.as_ref().map(|s| s.name_span.clone()),
    })?;
    Ok(m.rc.get("px_rc_ci").map(Val::as3).unwrap_or([0.0; 3]))
}

/// The sample at raster point `r`: the nearest primitive hit, if any.
pub fn sample_hit(
    scene: &Scene,
    shaders: &ShaderSources,
    r: [f64; 2],
) -> Result<Option<Hit>, RenderError> {
    let db = Database::new();
    let prog = LoadedShaders::new(&db, shaders.source_files(&db));
    let prepared = prepare(scene, &prog, shaders)?;
    Ok(visible(&scene.camera, &prepared, r))
}

fn prepare<'s>(
    scene: &'s Scene,
    prog: &LoadedShaders<'_>,
    shaders: &ShaderSources,
) -> Result<Vec<Prepared<'s>>, RenderError> {
    let w2e = scene.camera.world_to_camera;
    // lights, bound once each
    let mut lights = Vec::new();
    for l in &scene.lights {
        let to_eye = w2e.mul(&l.light_to_world);
        let b = bind(prog, shaders, &l.shader, ShadingKind::Light, &to_eye, None)?;
        let ambient = prog.is_ambient_light(b.func).map_err(|e| RenderError {
            message: e.message,
            span: Some(l.shader.name_span.clone()),
        })?;
        lights.push(LightInstance {
            func: b.func,
            args: b.args,
            ambient,
        });
    }
    let default_surface = ShaderRef {
        name: "constant".into(),
        name_span: scene.world_span.clone(),
        span: scene.world_span.clone(),
        params: Vec::new(),
    };
    let mut out = Vec::new();
    for prim in &scene.primitives {
        let object_to_eye = w2e.mul(&prim.object_to_world);
        let Some(eye_to_object) = object_to_eye.inverse() else {
            // a singular transform flattens the primitive to nothing visible
            continue;
        };
        let normal_to_eye = eye_to_object.transpose();
        let sref = scene.surface_of(prim).unwrap_or(&default_surface);
        let surface = bind(
            prog,
            shaders,
            sref,
            ShadingKind::Surface,
            &object_to_eye,
            Some(prim),
        )?;
        let plights = prim
            .attributes
            .lights
            .iter()
            .filter_map(|id| lights.get(id.0).cloned())
            .collect();
        let faces = faces_of(prim, &object_to_eye);
        out.push(Prepared {
            prim,
            object_to_eye,
            eye_to_object,
            normal_to_eye,
            surface,
            lights: plights,
            faces,
        });
    }
    Ok(out)
}

fn faces_of(prim: &Primitive, to_eye: &Matrix) -> Vec<Face> {
    let mut faces = Vec::new();
    let mut push = |pts: Vec<[f64; 3]>, vertex: Vec<usize>, fv: Vec<usize>, face: usize| {
        let eye: Vec<[f64; 3]> = pts.iter().map(|p| to_eye.transform_point(*p)).collect();
        // Newell's normal of the polygon, eye space
        let mut n = [0.0; 3];
        for (k, a) in eye.iter().enumerate() {
            let b = eye.get((k + 1) % eye.len()).copied().unwrap_or(*a);
            n[0] += (a[1] - b[1]) * (a[2] + b[2]);
            n[1] += (a[2] - b[2]) * (a[0] + b[0]);
            n[2] += (a[0] - b[0]) * (a[1] + b[1]);
        }
        faces.push(Face {
            eye,
            vertex,
            facevarying: fv,
            face,
            normal: normalize(n),
        });
    };
    match &prim.geometry {
        Geometry::Polygon { points } => {
            let idx: Vec<usize> = (0..points.len()).collect();
            push(points.clone(), idx.clone(), idx, 0);
        }
        Geometry::PointsPolygons {
            nverts,
            vertices,
            points,
        } => {
            let mut at = 0;
            for (fi, &nv) in nverts.iter().enumerate() {
                let ids: Vec<usize> = vertices
                    .get(at..at + nv)
                    .map(<[usize]>::to_vec)
                    .unwrap_or_default();
                let pts: Vec<[f64; 3]> =
                    ids.iter().filter_map(|&i| points.get(i).copied()).collect();
                if pts.len() == nv {
                    push(pts, ids, (at..at + nv).collect(), fi);
                }
                at += nv;
            }
        }
        Geometry::Sphere { .. } => {}
    }
    faces
}

/// Binds a shader reference: finds the function, fills each ordinary parameter
/// from the scene (the directive's list, then for surfaces a constant or uniform
/// primitive variable of that name) or its default, transforms
/// `transform_as_*` parameters to eye space and normalizes `unit` ones.
fn bind(
    prog: &LoadedShaders<'_>,
    shaders: &ShaderSources,
    sref: &ShaderRef,
    kind: ShadingKind,
    to_eye: &Matrix,
    prim: Option<&Primitive>,
) -> Result<BoundShader, RenderError> {
    let Some((func, found)) = prog.shading_function(&sref.name) else {
        return rerr(
            format!(
                "no {} shader named `{}`: looked in {}",
                kind.as_str(),
                sref.name,
                if shaders.places.is_empty() {
                    "no files".to_string()
                } else {
                    shaders.places.join(", ")
                }
            ),
            Some(sref.name_span.clone()),
        );
    };
    if found != kind {
        return rerr(
            format!(
                "`{}` is a {} shader, not a {} shader",
                sref.name,
                found.as_str(),
                kind.as_str()
            ),
            Some(sref.name_span.clone()),
        );
    }
    let fail = |e: crate::eval::EvalError| RenderError {
        message: e.message,
        span: Some(sref.name_span.clone()),
    };
    let info = prog.info(func).map_err(fail)?;
    let defaults = prog.defaults(func).map_err(fail)?;
    let names = prog.param_names(func);
    for p in &sref.params {
        if !names.contains(&p.name) || pfman_hir::env::rc_param(&p.name).is_some() {
            return rerr(
                format!(
                    "the {} shader `{}` has no parameter `{}` (it declares: {})",
                    kind.as_str(),
                    sref.name,
                    p.name,
                    names
                        .iter()
                        .filter(|n| pfman_hir::env::rc_param(n).is_none())
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                Some(p.name_span.clone()),
            );
        }
    }
    let mut args = Vec::new();
    let mut varying = Vec::new();
    let normal_m = to_eye.inverse().map(|m| m.transpose());
    for (i, name) in names.iter().enumerate() {
        let ty = info.param_tys.get(i).cloned().unwrap_or(Ty::FLOAT);
        if pfman_hir::env::rc_param(name).is_some() {
            args.push(Val::zeros(&ty.dims));
            continue;
        }
        let want = ty.element_count() as usize;
        let from_prim = prim.and_then(|p| p.var(name));
        let given = match from_prim {
            Some(v) if v.class != Class::Constant => {
                varying.push((i, name.clone()));
                v.element(0).map(<[f64]>::to_vec)
            }
            Some(v) => v.element(0).map(<[f64]>::to_vec),
            None => match sref.param(name) {
                Some(p) => match p.numbers() {
                    Some(n) => Some(n.to_vec()),
                    None => {
                        return rerr(
                            format!(
                                "parameter `{name}` of `{}` is a {ty}, but the scene gives strings",
                                sref.name
                            ),
                            Some(p.value_span.clone()),
                        );
                    }
                },
                None => None,
            },
        };
        let raw = match given {
            Some(nums) => {
                if nums.len() != want {
                    let span = from_prim
                        .map(|v| v.param.value_span.clone())
                        .or_else(|| sref.param(name).map(|p| p.value_span.clone()));
                    return rerr(
                        format!(
                            "parameter `{name}` of `{}` is a {ty} ({want} number{}), but the scene gives {} value{}",
                            sref.name,
                            if want == 1 { "" } else { "s" },
                            nums.len(),
                            if nums.len() == 1 { "" } else { "s" }
                        ),
                        span,
                    );
                }
                Val {
                    dims: ty.dims.clone(),
                    data: nums,
                }
            }
            None => match defaults.get(i).cloned().flatten() {
                Some(v) => v,
                None => {
                    return rerr(
                        format!(
                            "parameter `{name}` of `{}` has no default and the scene gives no value",
                            sref.name
                        ),
                        Some(sref.span.clone()),
                    );
                }
            },
        };
        let attrs = info.param_attrs.get(i).cloned().unwrap_or_default();
        args.push(convert(
            transform_param(raw, &attrs, to_eye, normal_m.as_ref()),
            &ty,
        ));
    }
    Ok(BoundShader {
        func,
        args,
        varying,
    })
}

/// Applies a parameter's `transform_as_*` and `unit` attributes to each
/// 3-vector (or 4-plane) of its value.
fn transform_param(v: Val, attrs: &[Attr], to_eye: &Matrix, normal_m: Option<&Matrix>) -> Val {
    let mut v = v;
    let groups = |v: &mut Val, k: usize, f: &dyn Fn(&[f64]) -> Vec<f64>| {
        if !v.data.len().is_multiple_of(k) {
            return;
        }
        let out: Vec<f64> = v.data.chunks(k).flat_map(f).collect();
        v.data = out;
    };
    for a in attrs {
        match a {
            Attr::TransformAsPoint => groups(&mut v, 3, &|c| {
                to_eye.transform_point([c[0], c[1], c[2]]).to_vec()
            }),
            Attr::TransformAsVector => groups(&mut v, 3, &|c| {
                to_eye.transform_vector([c[0], c[1], c[2]]).to_vec()
            }),
            Attr::TransformAsNormal => {
                if let Some(m) = normal_m {
                    groups(&mut v, 3, &|c| {
                        m.transform_vector([c[0], c[1], c[2]]).to_vec()
                    })
                }
            }
            Attr::TransformAsPlane => {
                if let Some(m) = normal_m {
                    // a plane (a, b, c, d) maps by the inverse transpose of the 4×4
                    groups(&mut v, 4, &|c| {
                        (0..4)
                            .map(|r| (0..4).map(|k| m.m[r][k] * c[k]).sum())
                            .collect()
                    })
                }
            }
            Attr::TransformAsTexture | Attr::Unit => {}
        }
    }
    if attrs.contains(&Attr::Unit) && v.data.len() > 1 {
        groups(&mut v, 3, &|c| normalize([c[0], c[1], c[2]]).to_vec());
    }
    v
}

/// The nearest hit of any primitive at raster point `r`.
fn visible(cam: &Camera, prims: &[Prepared<'_>], r: [f64; 2]) -> Option<Hit> {
    let (o, d) = cam.raster_ray(r);
    let mut best: Option<Hit> = None;
    for (k, p) in prims.iter().enumerate() {
        let hit = match &p.prim.geometry {
            Geometry::Sphere {
                radius,
                zmin,
                zmax,
                thetamax,
            } => hit_sphere(p, k, o, d, *radius, *zmin, *zmax, *thetamax),
            _ => hit_faces(cam, p, k, r, o, d),
        };
        if let Some(h) = hit
            && h.depth > 0.0
            && best.as_ref().is_none_or(|b| h.depth < b.depth)
        {
            best = Some(h);
        }
    }
    best
}

#[allow(clippy::too_many_arguments)]
fn hit_sphere(
    p: &Prepared<'_>,
    k: usize,
    o: [f64; 3],
    d: [f64; 3],
    radius: f64,
    zmin: f64,
    zmax: f64,
    thetamax: f64,
) -> Option<Hit> {
    let oo = p.eye_to_object.transform_point(o);
    let dd = p.eye_to_object.transform_vector(d);
    let a = dot(dd, dd);
    let b = 2.0 * dot(oo, dd);
    let c = dot(oo, oo) - radius * radius;
    let disc = b * b - 4.0 * a * c;
    if disc.is_nan() || disc < 0.0 || a == 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let tmax = thetamax.to_radians();
    for t in [(-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)] {
        let q = add(oo, scale(dd, t));
        if q[2] < zmin || q[2] > zmax {
            continue;
        }
        let mut phi = q[1].atan2(q[0]);
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        if phi > tmax {
            continue;
        }
        let pe = add(o, scale(d, t));
        if pe[2] <= 0.0 {
            continue;
        }
        let n = normalize(p.normal_to_eye.transform_vector(scale(q, 1.0 / radius)));
        let u = if tmax > 0.0 { phi / tmax } else { 0.0 };
        let v = if zmax > zmin {
            (q[2] - zmin) / (zmax - zmin)
        } else {
            0.0
        };
        let _ = &p.object_to_eye;
        return Some(Hit {
            prim: k,
            depth: pe[2],
            p: pe,
            n,
            i: sub(pe, o),
            s: u,
            t: v,
            interp: Interp::Sphere { u, v },
        });
    }
    None
}

fn to_raster(cam: &Camera, p: [f64; 3]) -> Option<[f64; 2]> {
    cam.camera_to_screen(p).map(|s| cam.screen_to_raster(s))
}

/// Edge function of `a → b` at `q`.
fn edge(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
}

/// Whether a sample on edge `a → b` (of a triangle oriented so its edge functions
/// are positive inside) belongs to it: when the edge's inward normal points to +x,
/// or straight down (+y, raster rows) on a horizontal edge.
fn owns_edge(a: [f64; 2], b: [f64; 2]) -> bool {
    let gx = -(b[1] - a[1]);
    let gy = b[0] - a[0];
    gx > 0.0 || (gx == 0.0 && gy > 0.0)
}

fn hit_faces(
    cam: &Camera,
    p: &Prepared<'_>,
    k: usize,
    r: [f64; 2],
    o: [f64; 3],
    d: [f64; 3],
) -> Option<Hit> {
    let persp = matches!(cam.projection, Projection::Perspective { .. });
    let mut best: Option<Hit> = None;
    for face in &p.faces {
        let Some(v0) = face.eye.first().copied() else {
            continue;
        };
        for j in 1..face.eye.len().saturating_sub(1) {
            let (Some(&v1), Some(&v2)) = (face.eye.get(j), face.eye.get(j + 1)) else {
                continue;
            };
            let tri = [v0, v1, v2];
            let ids = [0, j, j + 1];
            if persp && tri.iter().any(|v| v[2] <= 0.0) {
                continue;
            }
            let (Some(r0), Some(r1), Some(r2)) =
                (to_raster(cam, v0), to_raster(cam, v1), to_raster(cam, v2))
            else {
                continue;
            };
            let mut rs = [r0, r1, r2];
            let mut order = [0usize, 1, 2];
            let area = edge(r0, r1, r2);
            if area == 0.0 || !area.is_finite() {
                continue;
            }
            if area < 0.0 {
                rs.swap(1, 2);
                order.swap(1, 2);
            }
            let area = area.abs();
            let mut w = [0.0; 3];
            let mut inside = true;
            for e in 0..3 {
                let (a, b) = (rs[(e + 1) % 3], rs[(e + 2) % 3]);
                let f = edge(a, b, r);
                if f < 0.0 || (f == 0.0 && !owns_edge(a, b)) {
                    inside = false;
                    break;
                }
                w[order[e]] = f / area;
            }
            if !inside {
                continue;
            }
            // perspective-correct: weights over eye-space z
            let bary = if persp {
                let q = [w[0] / tri[0][2], w[1] / tri[1][2], w[2] / tri[2][2]];
                let s = q[0] + q[1] + q[2];
                [q[0] / s, q[1] / s, q[2] / s]
            } else {
                w
            };
            let pe = add(
                add(scale(tri[0], bary[0]), scale(tri[1], bary[1])),
                scale(tri[2], bary[2]),
            );
            if best.as_ref().is_some_and(|b| b.depth <= pe[2]) {
                continue;
            }
            let vertex = ids
                .iter()
                .zip(bary)
                .filter_map(|(&i, b)| face.vertex.get(i).map(|&v| (v, b)))
                .collect();
            let facevarying = ids
                .iter()
                .zip(bary)
                .filter_map(|(&i, b)| face.facevarying.get(i).map(|&v| (v, b)))
                .collect();
            let interp = Interp::Face {
                face: face.face,
                vertex,
                facevarying,
            };
            let n = match interp_var(p.prim, "N", &interp) {
                Some(nv) => normalize(p.normal_to_eye.transform_vector([nv[0], nv[1], nv[2]])),
                None => face.normal,
            };
            let (s, t) = st_of(p.prim, &interp);
            best = Some(Hit {
                prim: k,
                depth: pe[2],
                p: pe,
                n,
                i: if persp {
                    pe
                } else {
                    sub(pe, [pe[0], pe[1], o[2]])
                },
                s,
                t,
                interp,
            });
            let _ = d;
        }
    }
    best
}

fn st_of(prim: &Primitive, interp: &Interp) -> (f64, f64) {
    if let Some(st) = interp_var(prim, "st", interp)
        && st.len() >= 2
    {
        return (st[0], st[1]);
    }
    let s = interp_var(prim, "s", interp).map(|v| v.first().copied().unwrap_or(0.0));
    let t = interp_var(prim, "t", interp).map(|v| v.first().copied().unwrap_or(0.0));
    match interp {
        Interp::Sphere { u, v } => (s.unwrap_or(*u), t.unwrap_or(*v)),
        Interp::Face { .. } => (s.unwrap_or(0.0), t.unwrap_or(0.0)),
    }
}

/// A primitive variable's value at a hit, interpolated by its class.
fn interp_var(prim: &Primitive, name: &str, interp: &Interp) -> Option<Vec<f64>> {
    let v = prim.var(name)?;
    let n = v.components;
    let weighted = |pairs: &[(usize, f64)]| -> Option<Vec<f64>> {
        let mut out = vec![0.0; n];
        for &(i, w) in pairs {
            let e = v.element(i)?;
            for (o, x) in out.iter_mut().zip(e) {
                *o += w * x;
            }
        }
        Some(out)
    };
    match (v.class, interp) {
        (Class::Constant, _) => v.element(0).map(<[f64]>::to_vec),
        (Class::Uniform, Interp::Face { face, .. }) => v
            .element(*face)
            .or_else(|| v.element(0))
            .map(<[f64]>::to_vec),
        (Class::Uniform, Interp::Sphere { .. }) => v.element(0).map(<[f64]>::to_vec),
        (_, Interp::Sphere { u, v: vv }) => weighted(&[
            (0, (1.0 - u) * (1.0 - vv)),
            (1, u * (1.0 - vv)),
            (2, (1.0 - u) * vv),
            (3, u * vv),
        ]),
        (Class::FaceVarying, Interp::Face { facevarying, .. }) => weighted(facevarying),
        (_, Interp::Face { vertex, .. }) => weighted(vertex),
    }
}

fn shade(
    prog: &LoadedShaders<'_>,
    prims: &[Prepared<'_>],
    h: &Hit,
) -> Result<[f64; 3], RenderError> {
    let Some(p) = prims.get(h.prim) else {
        return Ok([0.0; 3]);
    };
    let prim = p.prim;
    let cs = interp_var(prim, "Cs", &h.interp)
        .map(|v| [v[0], v[1], v[2]])
        .unwrap_or(prim.attributes.color);
    let os = interp_var(prim, "Os", &h.interp)
        .map(|v| [v[0], v[1], v[2]])
        .unwrap_or(prim.attributes.opacity);
    let mut args = p.surface.args.clone();
    if !p.surface.varying.is_empty() {
        let info = prog.info(p.surface.func).map_err(|e| RenderError {
            message: e.message,
            span: Some(prim.span.clone()),
        })?;
        for (i, name) in &p.surface.varying {
            if let (Some(v), Some(slot)) = (interp_var(prim, name, &h.interp), args.get_mut(*i)) {
                let ty = info.param_tys.get(*i).cloned().unwrap_or(Ty::FLOAT);
                let attrs = info.param_attrs.get(*i).cloned().unwrap_or_default();
                let normal_m = Some(p.normal_to_eye);
                *slot = convert(
                    transform_param(
                        Val {
                            dims: ty.dims.clone(),
                            data: v,
                        },
                        &attrs,
                        &p.object_to_eye,
                        normal_m.as_ref(),
                    ),
                    &ty,
                );
            }
        }
    }
    let mut m = Machine::new(prog, &p.lights);
    m.rc.insert("px_rc_p", Val::vec3(h.p));
    m.rc.insert("px_rc_n", Val::vec3(h.n));
    m.rc.insert("px_rc_i", Val::vec3(h.i));
    m.rc.insert("px_rc_s", Val::scalar(h.s));
    m.rc.insert("px_rc_t", Val::scalar(h.t));
    m.rc.insert("px_rc_cs", Val::vec3(cs));
    m.rc.insert("px_rc_os", Val::vec3(os));
    m.rc.insert("px_rc_ci", Val::vec3([0.0; 3]));
    m.rc.insert("px_rc_oi", Val::vec3([0.0; 3]));
    m.run_shading(p.surface.func, &args)
        .map_err(|e| RenderError {
            message: format!("while shading the primitive here: {}", e.message),
            span: Some(prim.span.clone()),
        })?;
    let ci = m.rc.get("px_rc_ci").map(Val::as3).unwrap_or([0.0; 3]);
    Ok(ci)
}
