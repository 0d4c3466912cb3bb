//! Rasterization on the array, as PixelFlow did it: per region, per sample pass
//! and per primitive touching the region, the host computes the coefficients of
//! linear and quadratic expressions in screen position and emits an instruction
//! stream that evaluates them with the array's expression evaluators
//! (`lin`, `quad`), keeps each PE's nearest sample in a z-buffer and writes the
//! winner's surface id and context into the G-buffer. The rules (coverage with
//! the tie rule, perspective-correct interpolation, sphere roots and clipping)
//! are those of `docs/rendering.md`, which `pfman-ref` follows in f64; the
//! formats and the error budget are in `docs/pipeline.md`.
//!
//! The host work here is uniform only: transforms, projections, edge and plane
//! coefficients, and which regions a primitive's raster bounds touch.

use pfman_hir::hir::Attr;
use pfman_scene::{Camera, Class, Geometry, Matrix, Primitive, Projection, Scene};
use pfman_sim::{
    BinOp, CmpOp, CvtMode, Field, FixedFmt, FloatFmt, Format, Imm, Instr, MAX_FIXED_EXP,
    MIN_FIXED_EXP, Operand, UnOp,
};

mod poly;

use poly::{
    Lin, Quad, is_const_l, is_const_q, ladd, lcross, ldot, lmul, lscale, mlin, q_as_lin, qadd,
    qscale,
};

/// Where the rasterizer writes one primitive's context: its surface
/// instance's layout (the G-buffer is a union keyed by surface id). A group is
/// written only when its stream reads it (`Some`); each element in the field's
/// format (a single is written in place, any other format is computed as a
/// single in the scratch and converted with `cvt`, rounding and saturating).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Target {
    pub p: Option<[Field; 3]>,
    pub n: Option<[Field; 3]>,
    pub i: Option<[Field; 3]>,
    pub s: Option<Field>,
    pub t: Option<Field>,
    pub cs: Option<[Field; 3]>,
    pub os: Option<[Field; 3]>,
    /// The instance's varying parameters, in the order of the primitive's
    /// [`ParamSpec`]s: their element fields and whether they are `unit`.
    pub params: Vec<(Vec<Field>, bool)>,
}

impl Target {
    /// The groups of a context layout (`ctx` gives a name's element fields).
    pub fn of(ctx: impl Fn(&str) -> Option<Vec<Field>>) -> Target {
        let three =
            |n: &str| ctx(n).and_then(|v| (v.len() == 3).then(|| std::array::from_fn(|k| v[k])));
        let one = |n: &str| ctx(n).and_then(|v| v.first().copied());
        Target {
            p: three("px_rc_p"),
            n: three("px_rc_n"),
            i: three("px_rc_i"),
            s: one("px_rc_s"),
            t: one("px_rc_t"),
            cs: three("px_rc_cs"),
            os: three("px_rc_os"),
            params: Vec::new(),
        }
    }
}

/// A shader parameter a primitive variable gives per face, vertex or corner:
/// interpolated by the rasterizer into pixel fields.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct ParamSpec {
    /// The primitive variable (and parameter) name.
    pub name: String,
    /// Numbers per element (the parameter's element count).
    pub count: usize,
    /// The parameter's `transform_as_*` attributes: object to eye space for
    /// each corner value on the host (linear maps, so they commute with the
    /// interpolation, whose weights sum to 1).
    pub attrs: Vec<Attr>,
    /// `unit`: each 3-vector normalized per pixel, after interpolation.
    pub unit: bool,
}

/// The G-buffer's fixed part and the rasterizer's scratch.
#[derive(Clone, Debug)]
pub(crate) struct Fields {
    pub id: Field,
    /// Scratch (after the G-buffer; shaders may reuse it later in a pass).
    pub zbuf: Field,
    flags: u32,
    e64: u32,
    floats: u32,
    /// One past the last scratch bit.
    pub end: u32,
}

/// Float scratch slots.
const NFLOAT: u32 = 22;
/// One-bit scratch slots.
const NFLAG: u32 = 8;
const F32: FloatFmt = FloatFmt::SINGLE;

// the float slots, by use
const Z: u32 = 0; // this primitive's depth (t for a sphere)
const TMP: u32 = 1;
const TMP2: u32 = 2;
const SQ: u32 = 3;
const NB: u32 = 4;
const A2: u32 = 5;
const T0: u32 = 6;
const T1: u32 = 7;
const QX: u32 = 8;
const QY: u32 = 9;
const QZ: u32 = 10;
const U: u32 = 11;
const V: u32 = 12;
const UV: u32 = 13;
const PHI: u32 = 14;
/// atan2 temporaries: 15..=21.
const AT: u32 = 15;
/// Where context values in another format than single are computed before
/// their `cvt` (slots dead once the depth test ran); `T0` for scalars.
const STAGE: [u32; 3] = [SQ, NB, A2];

// the flag slots
const FL: u32 = 0;
const V0: u32 = 1;
const V1: u32 = 2;
const COVER: u32 = 3;
const AF: u32 = 4; // 4..=7 for atan2

impl Fields {
    /// The surface-id field and the scratch after `gbuffer_end` (the end of the
    /// largest instance layout).
    pub fn new(id: Field, gbuffer_end: u32) -> Fields {
        let base = gbuffer_end.div_ceil(64) * 64;
        Fields {
            id,
            zbuf: Field::float(base, F32),
            flags: base + 32,
            e64: base + 64,
            floats: base + 128,
            end: base + 128 + 32 * NFLOAT,
        }
    }
    fn f(&self, k: u32) -> Field {
        Field::float(self.floats + 32 * k, F32)
    }
    /// A one-bit scratch field the selection of an instance's pixels may use
    /// once rasterization is done.
    pub fn match_flag(&self) -> Field {
        self.flag(FL)
    }
    fn flag(&self, k: u32) -> Field {
        debug_assert!(k < NFLAG);
        Field::flag(self.flags + k)
    }

    /// The start of every sample pass: no primitive, depth +infinity.
    pub fn init(&self) -> Vec<Instr> {
        vec![
            Instr::EnAll,
            Instr::Mov {
                d: self.id,
                a: Operand::Imm(Imm::int(0)),
            },
            Instr::Mov {
                d: self.zbuf,
                a: Operand::Imm(Imm::bits(0x7f80_0000)),
            },
        ]
    }
}

/// A per-pixel value of a triangle: the same everywhere, or one per corner.
#[derive(Clone, Copy, Debug)]
enum TriVal {
    Const(f64),
    Corners([f64; 3]),
}

fn tri_val(c: [f64; 3]) -> TriVal {
    if c[0] == c[1] && c[1] == c[2] {
        TriVal::Const(c[0])
    } else {
        TriVal::Corners(c)
    }
}

/// A triangle of a polygon fan, oriented so its raster area is positive, with
/// its context values per corner (eye space).
pub(crate) struct Tri {
    ras: [[f64; 2]; 3],
    z: [f64; 3],
    area: f64,
    p: [TriVal; 2],
    /// Per-corner normals still to be normalized per pixel, or the unit normal.
    n: [TriVal; 3],
    n_varies: bool,
    s: TriVal,
    t: TriVal,
    cs: [TriVal; 3],
    os: [TriVal; 3],
    /// The varying parameters' elements (eye space), per [`ParamSpec`].
    params: Vec<Vec<TriVal>>,
}

/// A per-pixel value of a sphere.
#[derive(Clone, Copy, Debug)]
enum SphVal {
    Const(f64),
    /// Bilinear over the parametric corners (u, v) = (0,0), (1,0), (0,1), (1,1).
    Bilinear([f64; 4]),
    U,
    V,
}

pub(crate) struct Sphere {
    radius: f64,
    zmin: f64,
    zmax: f64,
    tmax: f64,
    eye_to_object: Matrix,
    /// normal_to_eye / radius (rows).
    w: Matrix,
    /// Whether every point of the sphere's bounds is in front of the eye.
    in_front: bool,
    s: SphVal,
    t: SphVal,
    cs: [SphVal; 3],
    os: [SphVal; 3],
    /// The varying parameters' elements (eye space), per [`ParamSpec`].
    params: Vec<Vec<SphVal>>,
}

enum Shape {
    Sphere(Box<Sphere>),
    Tris(Vec<Tri>),
}

/// Everything the rasterizer needs per primitive, computed once.
pub(crate) struct Prepared {
    /// Index into `Scene::primitives`.
    pub index: usize,
    shape: Shape,
    /// Raster bounding box `[x0, y0, x1, y1]`, or `None` for "anywhere".
    bbox: Option<[f64; 4]>,
    /// Eye-space bounding box `[lo, hi]` of the primitive's points.
    eye_box: [[f64; 3]; 2],
    /// A polygon's faces, their eye-space corners (empty for a sphere).
    faces: Vec<Vec<[f64; 3]>>,
}

/// Where a value is read, for interpolating primitive variables.
enum At {
    /// A triangle corner: point index, face-vertex index, face.
    Corner(usize, usize, usize),
}

/// A primitive variable's value by its class (`docs/rendering.md`).
fn var_at(prim: &Primitive, name: &str, at: &At) -> Option<Vec<f64>> {
    let v = prim.var(name)?;
    let At::Corner(p, fv, face) = *at;
    let e = match v.class {
        Class::Constant => v.element(0),
        Class::Uniform => v.element(face).or_else(|| v.element(0)),
        Class::FaceVarying => v.element(fv),
        _ => v.element(p),
    };
    e.map(|e| e.iter().take(v.components).copied().collect())
}

/// `s`, `t` from `st`, else `s` / `t`, else `None` (the shape's default).
fn st_at(prim: &Primitive, at: &At) -> [Option<f64>; 2] {
    if let Some(v) = var_at(prim, "st", at)
        && let [s, t, ..] = v.as_slice()
    {
        return [Some(*s), Some(*t)];
    }
    let s = var_at(prim, "s", at).and_then(|v| v.first().copied());
    let t = var_at(prim, "t", at).and_then(|v| v.first().copied());
    [s, t]
}

fn to_raster(cam: &Camera, p: [f64; 3]) -> Option<[f64; 2]> {
    cam.camera_to_screen(p).map(|s| cam.screen_to_raster(s))
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
/// Unit length, as the reference's `normalize` (zero stays zero).
fn unit(v: [f64; 3]) -> [f64; 3] {
    let m = v[0].abs().max(v[1].abs()).max(v[2].abs());
    if !(m > 0.0 && m.is_finite()) {
        return [0.0; 3];
    }
    let w = v.map(|x| x / m);
    let l = dot(w, w).sqrt();
    w.map(|x| x / l)
}

/// A face: its object-space points, their point indices and face-vertex indices.
type Face = (Vec<[f64; 3]>, Vec<usize>, Vec<usize>);

fn faces(prim: &Primitive) -> Vec<Face> {
    match &prim.geometry {
        Geometry::Sphere { .. } => Vec::new(),
        Geometry::Polygon { points } => {
            let idx: Vec<usize> = (0..points.len()).collect();
            vec![(points.clone(), idx.clone(), idx)]
        }
        Geometry::PointsPolygons {
            nverts,
            vertices,
            points,
        } => {
            let mut out = Vec::new();
            let mut at = 0usize;
            for &n in nverts {
                let mut face = (Vec::new(), Vec::new(), Vec::new());
                for fv in at..at + n {
                    if let Some(&v) = vertices.get(fv)
                        && let Some(&p) = points.get(v)
                    {
                        face.0.push(p);
                        face.1.push(v);
                        face.2.push(fv);
                    }
                }
                // a face with a bad index is dropped whole, as the reference does
                if face.0.len() == n {
                    out.push(face);
                }
                at += n;
            }
            out
        }
    }
}

fn three(v: Option<Vec<f64>>, or: [f64; 3]) -> [f64; 3] {
    match v.as_deref() {
        Some([a, b, c, ..]) => [*a, *b, *c],
        _ => or,
    }
}

/// The triangles of one face, with their corner values.
#[allow(clippy::too_many_arguments)]
fn face_tris(
    prim: &Primitive,
    cam: &Camera,
    to_eye: &Matrix,
    normal_to_eye: &Matrix,
    params: &[ParamSpec],
    face_index: usize,
    eye: &[[f64; 3]],
    pidx: &[usize],
    fvidx: &[usize],
) -> Vec<Tri> {
    // Newell normal
    let mut nn = [0.0; 3];
    for (k, a) in eye.iter().enumerate() {
        let b = eye.get((k + 1) % eye.len()).copied().unwrap_or(*a);
        nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    let nn = unit(nn);
    let persp = matches!(cam.projection, Projection::Perspective { .. });
    let mut out = Vec::new();
    for k in 1..eye.len().saturating_sub(1) {
        let (Some(&v0), Some(&v1), Some(&v2)) = (eye.first(), eye.get(k), eye.get(k + 1)) else {
            continue;
        };
        if persp && [v0, v1, v2].iter().any(|v| v[2] <= 0.0) {
            continue;
        }
        let (Some(r0), Some(r1), Some(r2)) =
            (to_raster(cam, v0), to_raster(cam, v1), to_raster(cam, v2))
        else {
            continue;
        };
        let area = edge(r0, r1, r2);
        if area == 0.0 || !area.is_finite() {
            continue;
        }
        let at = |v: &[usize], i: usize| v.get(i).copied().unwrap_or(0);
        let mut corners = [0, k, k + 1];
        if area < 0.0 {
            corners.swap(1, 2);
        }
        let pos = [v0, v1, v2];
        let ras = [r0, r1, r2];
        let pick = |c: usize| {
            if c == 0 {
                0
            } else if c == k {
                1
            } else {
                2
            }
        };
        let eye3: [[f64; 3]; 3] = std::array::from_fn(|j| pos[pick(corners[j])]);
        let ras3: [[f64; 2]; 3] = std::array::from_fn(|j| ras[pick(corners[j])]);
        let ats: [At; 3] = std::array::from_fn(|j| {
            At::Corner(at(pidx, corners[j]), at(fvidx, corners[j]), face_index)
        });
        let per = |f: &dyn Fn(&At) -> [f64; 3]| -> [[f64; 3]; 3] {
            let v: [[f64; 3]; 3] = std::array::from_fn(|j| f(&ats[j]));
            // transpose: component-major
            std::array::from_fn(|c| [v[0][c], v[1][c], v[2][c]])
        };
        let cs = per(&|a| three(var_at(prim, "Cs", a), prim.attributes.color));
        let os = per(&|a| three(var_at(prim, "Os", a), prim.attributes.opacity));
        let st: [[Option<f64>; 2]; 3] = std::array::from_fn(|j| st_at(prim, &ats[j]));
        let pvals: Vec<Vec<TriVal>> = params
            .iter()
            .map(|ps| {
                let c: [Vec<f64>; 3] =
                    std::array::from_fn(|j| param_value(prim, ps, &ats[j], to_eye));
                (0..ps.count)
                    .map(|e| tri_val(std::array::from_fn(|j| c[j].get(e).copied().unwrap_or(0.0))))
                    .collect()
            })
            .collect();
        let s = tri_val(std::array::from_fn(|j| st[j][0].unwrap_or(0.0)));
        let t = tri_val(std::array::from_fn(|j| st[j][1].unwrap_or(0.0)));
        let normals: Option<[[f64; 3]; 3]> = {
            let v: Vec<[f64; 3]> = ats
                .iter()
                .filter_map(|a| match var_at(prim, "N", a).as_deref() {
                    Some([x, y, z, ..]) => Some(normal_to_eye.transform_vector([*x, *y, *z])),
                    _ => None,
                })
                .collect();
            (v.len() == 3).then(|| std::array::from_fn(|j| v[j]))
        };
        let (n, n_varies) = match normals {
            Some(c) if c[0] == c[1] && c[1] == c[2] => (unit(c[0]).map(TriVal::Const), false),
            Some(c) => (
                std::array::from_fn(|k| TriVal::Corners([c[0][k], c[1][k], c[2][k]])),
                true,
            ),
            None => (nn.map(TriVal::Const), false),
        };
        out.push(Tri {
            ras: ras3,
            z: [eye3[0][2], eye3[1][2], eye3[2][2]],
            area: area.abs(),
            p: [
                tri_val([eye3[0][0], eye3[1][0], eye3[2][0]]),
                tri_val([eye3[0][1], eye3[1][1], eye3[2][1]]),
            ],
            n,
            n_varies,
            s,
            t,
            cs: cs.map(tri_val),
            os: os.map(tri_val),
            params: pvals,
        });
    }
    out
}

/// A varying parameter's value at a triangle corner, by its variable's class,
/// carried to eye space.
fn param_value(prim: &Primitive, ps: &ParamSpec, at: &At, to_eye: &Matrix) -> Vec<f64> {
    let v = var_at(prim, &ps.name, at).unwrap_or_default();
    crate::bind::transform(&ps.attrs, &v, to_eye)
}

/// A varying parameter's elements on a sphere: one value (a `uniform` variable),
/// or bilinear over the four parametric corners, each carried to eye space.
fn sphere_param(prim: &Primitive, ps: &ParamSpec, to_eye: &Matrix) -> Vec<SphVal> {
    let Some(v) = prim.var(&ps.name) else {
        return vec![SphVal::Const(0.0); ps.count];
    };
    let at = |i: usize| {
        crate::bind::transform(
            &ps.attrs,
            v.element(i).or_else(|| v.element(0)).unwrap_or_default(),
            to_eye,
        )
    };
    let get = |c: &[f64], e: usize| c.get(e).copied().unwrap_or(0.0);
    match v.class {
        Class::Constant | Class::Uniform => {
            let c = at(0);
            (0..ps.count).map(|e| SphVal::Const(get(&c, e))).collect()
        }
        _ => {
            let c: [Vec<f64>; 4] = std::array::from_fn(at);
            (0..ps.count)
                .map(|e| {
                    let k: [f64; 4] = std::array::from_fn(|i| get(&c[i], e));
                    if k.iter().all(|&x| x == k[0]) {
                        SphVal::Const(k[0])
                    } else {
                        SphVal::Bilinear(k)
                    }
                })
                .collect()
        }
    }
}

/// A sphere's value of a primitive variable component (or the default).
fn sph_val(prim: &Primitive, name: &str, k: usize, or: SphVal) -> SphVal {
    let Some(v) = prim.var(name) else { return or };
    if v.components <= k {
        return or;
    }
    match v.class {
        Class::Constant | Class::Uniform => v
            .element(0)
            .and_then(|e| e.get(k).copied())
            .map_or(or, SphVal::Const),
        _ => {
            let c: Option<Vec<f64>> = (0..4)
                .map(|i| v.element(i).and_then(|e| e.get(k).copied()))
                .collect();
            match c.as_deref() {
                Some([a, b, c, d]) => SphVal::Bilinear([*a, *b, *c, *d]),
                _ => or,
            }
        }
    }
}

/// Everything the rasterizer needs per primitive, computed once; `params`
/// holds each primitive's varying parameters (by primitive index).
pub(crate) fn prepare(scene: &Scene, params: &[Vec<ParamSpec>]) -> Vec<Prepared> {
    let cam = &scene.camera;
    let w2e = cam.world_to_camera;
    let mut out = Vec::new();
    for (index, prim) in scene.primitives.iter().enumerate() {
        let specs = params.get(index).map_or(&[][..], Vec::as_slice);
        let object_to_eye = w2e.mul(&prim.object_to_world);
        let Some(eye_to_object) = object_to_eye.inverse() else {
            continue; // singular: flattened to nothing visible
        };
        let normal_to_eye = eye_to_object.transpose();
        let mut corners = Vec::new();
        let mut eye_faces = Vec::new();
        let shape = match prim.geometry {
            Geometry::Sphere {
                radius,
                zmin,
                zmax,
                thetamax,
            } => {
                let r = radius.abs();
                for &x in &[-r, r] {
                    for &y in &[-r, r] {
                        for &z in &[-r, r] {
                            corners.push(object_to_eye.transform_point([x, y, z]));
                        }
                    }
                }
                let mut w = normal_to_eye;
                for row in w.m.iter_mut() {
                    for x in row.iter_mut() {
                        *x /= radius;
                    }
                }
                // `st` wins whole when present, else `s`, `t`, else (u, v)
                let has_st = prim.var("st").is_some_and(|v| v.components >= 2);
                let (s, t) = if has_st {
                    (
                        sph_val(prim, "st", 0, SphVal::U),
                        sph_val(prim, "st", 1, SphVal::V),
                    )
                } else {
                    (
                        sph_val(prim, "s", 0, SphVal::U),
                        sph_val(prim, "t", 0, SphVal::V),
                    )
                };
                let col = |name: &str, or: [f64; 3]| -> [SphVal; 3] {
                    std::array::from_fn(|k| sph_val(prim, name, k, SphVal::Const(or[k])))
                };
                Shape::Sphere(Box::new(Sphere {
                    radius,
                    zmin,
                    zmax,
                    tmax: thetamax.to_radians(),
                    eye_to_object,
                    w,
                    in_front: corners.iter().all(|c| c[2] > 0.0),
                    s,
                    t,
                    cs: col("Cs", prim.attributes.color),
                    os: col("Os", prim.attributes.opacity),
                    params: specs
                        .iter()
                        .map(|ps| sphere_param(prim, ps, &object_to_eye))
                        .collect(),
                }))
            }
            _ => {
                let mut tris = Vec::new();
                for (face_index, (face, pidx, fvidx)) in faces(prim).into_iter().enumerate() {
                    let eye: Vec<[f64; 3]> = face
                        .iter()
                        .map(|&p| object_to_eye.transform_point(p))
                        .collect();
                    corners.extend(eye.iter().copied());
                    eye_faces.push(eye.clone());
                    tris.extend(face_tris(
                        prim,
                        cam,
                        &object_to_eye,
                        &normal_to_eye,
                        specs,
                        face_index,
                        &eye,
                        &pidx,
                        &fvidx,
                    ));
                }
                if tris.is_empty() {
                    continue; // covers nothing
                }
                Shape::Tris(tris)
            }
        };
        let projected: Option<Vec<[f64; 2]>> = corners.iter().map(|&p| to_raster(cam, p)).collect();
        let bbox = projected.filter(|v| !v.is_empty()).map(|v| {
            let mut b = [
                f64::INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::NEG_INFINITY,
            ];
            for [x, y] in v {
                b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            }
            b
        });
        let mut eye_box = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
        for c in &corners {
            for k in 0..3 {
                eye_box[0][k] = eye_box[0][k].min(c[k]);
                eye_box[1][k] = eye_box[1][k].max(c[k]);
            }
        }
        out.push(Prepared {
            index,
            shape,
            bbox,
            eye_box,
            faces: eye_faces,
        });
    }
    out
}

/// The prepared primitives (indices into the prepared list) whose raster bounds
/// meet the pixels `[x0, y0, x1, y1)`.
pub(crate) fn touching(prepared: &[Prepared], b: [u32; 4]) -> Vec<usize> {
    let [x0, y0, x1, y1] = b.map(f64::from);
    prepared
        .iter()
        .enumerate()
        .filter(|(_, p)| match p.bbox {
            None => true,
            Some([bx0, by0, bx1, by1]) => bx1 >= x0 && bx0 <= x1 && by1 >= y0 && by0 <= y1,
        })
        .map(|(i, _)| i)
        .collect()
}

/// An eye-space box holding every point of `p` that a sample of the pixels
/// `[x0, y0, x1, y1)` can see: the primitive's own box cut to the view through
/// those pixels between its nearest and farthest depth (the 8 corners of that
/// frustum piece bound it, since its cross-section is linear in depth), grown
/// by a relative 10⁻⁶ against rounding. `None`: no point of `p` is visible
/// there (a box with a non-finite coordinate means "cannot tell").
///
/// A polygon's box is the union of its fan triangles' boxes, each the box of
/// the four points where the rays through the pixels' corners meet the
/// triangle's plane (the part of the plane those pixels see), cut to the
/// triangle's own box; a triangle whose plane some corner ray meets behind the
/// eye, or runs parallel to, takes the frustum piece instead.
pub(crate) fn region_box(cam: &Camera, p: &Prepared, b: [u32; 4]) -> Option<[[f64; 3]; 2]> {
    if p.faces.is_empty() {
        return frustum_box(cam, p.eye_box, b);
    }
    let mut out: Option<[[f64; 3]; 2]> = None;
    for face in &p.faces {
        for i in 1..face.len().saturating_sub(1) {
            let tri = [face[0], face[i], face[i + 1]];
            let mut tb = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
            for c in &tri {
                for k in 0..3 {
                    tb[0][k] = tb[0][k].min(c[k]);
                    tb[1][k] = tb[1][k].max(c[k]);
                }
            }
            // the plane's part seen through the pixels holds every visible
            // point of the triangle: outside its box, none is visible
            let part = match plane_box(cam, tri, b) {
                Some(pb) => cut(grown(tb), pb),
                None => frustum_box(cam, tb, b),
            };
            if let Some(pb) = part {
                out = Some(match out {
                    None => pb,
                    Some(o) => [
                        [0, 1, 2].map(|k| o[0][k].min(pb[0][k])),
                        [0, 1, 2].map(|k| o[1][k].max(pb[1][k])),
                    ],
                });
            }
        }
    }
    out
}

/// The box of the points where the rays through the corners of the pixels `b`
/// meet the plane of `tri`, or `None` when a ray meets it behind the eye or
/// not at all.
fn plane_box(cam: &Camera, tri: [[f64; 3]; 3], b: [u32; 4]) -> Option<[[f64; 3]; 2]> {
    let e1 = [0, 1, 2].map(|k| tri[1][k] - tri[0][k]);
    let e2 = [0, 1, 2].map(|k| tri[2][k] - tri[0][k]);
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let [x0, y0, x1, y1] = b.map(f64::from);
    let mut out = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
    for r in [[x0, y0], [x1, y0], [x0, y1], [x1, y1]] {
        let (o, d) = cam.raster_ray(r);
        let den = dot(n, d);
        if den.abs() <= 1e-12 * dot(n, n).sqrt() * dot(d, d).sqrt() {
            return None;
        }
        let t = dot(n, [0, 1, 2].map(|k| tri[0][k] - o[k])) / den;
        if !(t > 0.0 && t.is_finite()) {
            return None;
        }
        for k in 0..3 {
            let v = o[k] + t * d[k];
            out[0][k] = out[0][k].min(v);
            out[1][k] = out[1][k].max(v);
        }
    }
    Some(grown(out))
}

/// `a ∩ b`, or `None` when they do not meet.
fn cut(a: [[f64; 3]; 2], b: [[f64; 3]; 2]) -> Option<[[f64; 3]; 2]> {
    let lo = [0, 1, 2].map(|k| a[0][k].max(b[0][k]));
    let hi = [0, 1, 2].map(|k| a[1][k].min(b[1][k]));
    (0..3).all(|k| lo[k] <= hi[k]).then_some([lo, hi])
}

/// A box grown by a relative 10⁻⁶ of its coordinates (against rounding).
fn grown(b: [[f64; 3]; 2]) -> [[f64; 3]; 2] {
    let mut out = b;
    for k in 0..3 {
        let g = 1e-6 * b[0][k].abs().max(b[1][k].abs()).max(1e-30);
        out[0][k] -= g;
        out[1][k] += g;
    }
    out
}

/// The box `[lo, hi]` cut to the frustum piece through the pixels `b` between
/// its nearest and farthest depth.
fn frustum_box(cam: &Camera, eye_box: [[f64; 3]; 2], b: [u32; 4]) -> Option<[[f64; 3]; 2]> {
    let [lo, hi] = eye_box;
    if !lo.iter().chain(&hi).all(|v| v.is_finite()) {
        // undecidable, not empty: the caller's test refuses a non-finite box
        return Some(eye_box);
    }
    let perspective = matches!(cam.projection, Projection::Perspective { .. });
    let z0 = if perspective { lo[2].max(0.0) } else { lo[2] };
    let z1 = hi[2];
    if z1 < z0 || (perspective && z1 <= 0.0) {
        return None;
    }
    let [x0, y0, x1, y1] = b.map(f64::from);
    let mut f = [[f64::INFINITY; 3], [f64::NEG_INFINITY; 3]];
    for r in [[x0, y0], [x1, y0], [x0, y1], [x1, y1]] {
        let (o, d) = cam.raster_ray(r);
        if d[2] == 0.0 {
            return Some(grown(eye_box));
        }
        for z in [z0, z1] {
            let t = (z - o[2]) / d[2];
            for k in 0..3 {
                let v = o[k] + t * d[k];
                f[0][k] = f[0][k].min(v);
                f[1][k] = f[1][k].max(v);
            }
        }
    }
    cut(grown(eye_box), grown(f))
}

fn edge(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
}

/// Whether a sample exactly on edge `a → b` belongs to the triangle (the tie rule).
fn owns_edge(a: [f64; 2], b: [f64; 2]) -> bool {
    let gx = -(b[1] - a[1]);
    let gy = b[0] - a[0];
    gx > 0.0 || (gx == 0.0 && gy > 0.0)
}

/// The exponent of a 64-bit `lin`/`quad` destination for an expression whose
/// terms are bounded by `bound` over the region: the largest that keeps the
/// value and every coefficient within 2⁶¹ stored units (`None`: not finite).
fn exp_for(bound: f64) -> Option<i32> {
    if !bound.is_finite() {
        return None;
    }
    if bound == 0.0 {
        return Some(0);
    }
    let e = (61.0 - bound.log2()).floor();
    Some(e.clamp(f64::from(MIN_FIXED_EXP), f64::from(MAX_FIXED_EXP)) as i32)
}

/// One region's emitter: the screen-position bounds of its PEs and the fields.
pub(crate) struct Emitter<'a> {
    pub f: &'a Fields,
    /// Largest |screen x| and |screen y| of the region's PEs.
    pub mx: f64,
    pub my: f64,
    pub persp: bool,
}

/// A sphere's eye rays, in eye space (`o + t·d`) and in object space
/// (`oo + t·dd`), each coordinate linear in the screen position, and the field
/// holding the winning root `t` (the eye-space depth).
#[derive(Clone, Copy)]
struct SphereRay {
    o: [Lin; 3],
    d: [Lin; 3],
    oo: [Lin; 3],
    dd: [Lin; 3],
    /// `oo`, `dd` scaled by μ and λ (the roots' space).
    oon: [Lin; 3],
    ddn: [Lin; 3],
    /// Whether the root is chosen by the flag `V0` (else it is `t0`).
    two_roots: bool,
    z: Field,
}

/// Where [`Out::sphere_hit`] left the hit: m' and δ'.
struct Hit {
    m: [Field; 3],
    delta: Field,
}

/// The stream being built for one primitive; `ok` turns false when a
/// coefficient is not finite (the primitive then covers nothing).
struct Out<'e> {
    e: &'e Emitter<'e>,
    v: Vec<Instr>,
    ok: bool,
}

fn imm(x: f64) -> Operand {
    Operand::Imm(Imm::real(x))
}
fn fld(f: Field) -> Operand {
    Operand::Field(f)
}

impl Out<'_> {
    /// Where a value for `d` is computed as a single: `d` itself when it is
    /// one, else float scratch slot `slot` (converted into `d` by [`Out::put`]).
    fn stage(&self, d: Field, slot: u32) -> Field {
        if d.fmt == Format::Float(F32) {
            d
        } else {
            self.e.f.f(slot)
        }
    }
    /// [`Out::stage`] for a 3-vector: the staging slots are dead once the
    /// depth test ran.
    fn stage3(&self, d: [Field; 3]) -> [Field; 3] {
        [
            self.stage(d[0], STAGE[0]),
            self.stage(d[1], STAGE[1]),
            self.stage(d[2], STAGE[2]),
        ]
    }
    /// `d := v` from a single: a `mov` in the same format, else a `cvt`
    /// (rounding to nearest, ties to even, and saturating).
    /// Stores a staged `P` into its fields, and into `I` too when `I = P`
    /// (perspective: the eye is at the origin).
    fn put_p(&mut self, st: [Field; 3], dst: [Field; 3], i: Option<[Field; 3]>) {
        if let Some(i) = i {
            for (d, v) in i.iter().zip(st) {
                self.put(*d, v);
            }
        }
        for (d, v) in dst.iter().zip(st) {
            self.put(*d, v);
        }
    }

    fn put(&mut self, d: Field, v: Field) {
        if d.fmt == v.fmt {
            self.mov(d, v);
        } else {
            self.cvt(d, v);
        }
    }
    fn push(&mut self, i: Instr) {
        self.v.push(i);
    }
    fn fixed(&mut self, e: Option<i32>) -> Field {
        let e = e.unwrap_or_else(|| {
            self.ok = false;
            0
        });
        Field::fixed(self.e.f.e64, FixedFmt::s(63, e))
    }
    /// `lin` of `c` into the 64-bit scratch, at the best exponent.
    fn lin(&mut self, c: Lin) -> Field {
        let bound = c[1].abs() * self.e.mx + c[2].abs() * self.e.my + c[0].abs();
        let d = self.fixed(exp_for(bound));
        if !c.iter().all(|x| x.is_finite()) {
            self.ok = false;
        }
        let k = |x: f64| Imm::real(if x.is_finite() { x } else { 0.0 });
        self.push(Instr::Lin {
            d,
            coef: [k(c[1]), k(c[2]), k(c[0])],
        });
        d
    }
    fn quad(&mut self, q: Quad) -> Field {
        let (x, y) = (self.e.mx, self.e.my);
        let bound = q[0].abs() * x * x
            + q[1].abs() * x * y
            + q[2].abs() * y * y
            + q[3].abs() * x
            + q[4].abs() * y
            + q[5].abs();
        let d = self.fixed(exp_for(bound));
        if !q.iter().all(|x| x.is_finite()) {
            self.ok = false;
        }
        let coef = q.map(|x| Imm::real(if x.is_finite() { x } else { 0.0 }));
        self.push(Instr::Quad { d, coef });
        d
    }
    fn cvt(&mut self, d: Field, a: Field) {
        self.push(Instr::Cvt {
            d,
            a: fld(a),
            mode: CvtMode::Round,
        });
    }
    /// `d := c(x, y)` as a float: a `mov` when `c` is constant.
    fn lin_to(&mut self, d: Field, c: Lin) {
        if is_const_l(&c) {
            self.mov_imm(d, c[0]);
        } else {
            let e = self.lin(c);
            self.cvt(d, e);
        }
    }
    fn mov_imm(&mut self, d: Field, x: f64) {
        if !x.is_finite() {
            self.ok = false;
        }
        self.push(Instr::Mov {
            d,
            a: imm(if x.is_finite() { x } else { 0.0 }),
        });
    }
    fn mov(&mut self, d: Field, a: Field) {
        if d != a {
            self.push(Instr::Mov { d, a: fld(a) });
        }
    }
    fn bin(&mut self, op: BinOp, d: Field, a: Operand, b: Operand) {
        self.push(Instr::Bin { op, d, a, b });
    }
    fn cmp(&mut self, op: CmpOp, d: Field, a: Operand, b: Operand) {
        self.push(Instr::Cmp { op, d, a, b });
    }
    fn sel(&mut self, d: Field, c: Field, a: Operand, b: Operand) {
        self.push(Instr::Sel { d, c: fld(c), a, b });
    }
    fn en_and(&mut self, f: Field) {
        self.push(Instr::EnAnd { f });
    }
    /// `d := l1 + t·l2` (floats; `l1`, `l2` linear in screen position).
    fn affine_t(&mut self, d: Field, l1: Lin, t: Field, l2: Lin) {
        let tmp = self.e.f.f(TMP);
        if is_const_l(&l2) {
            if l2[0] == 1.0 {
                self.mov(d, t);
            } else {
                self.bin(BinOp::Mul, d, fld(t), imm(l2[0]));
            }
        } else {
            self.lin_to(tmp, l2);
            self.bin(BinOp::Mul, d, fld(tmp), fld(t));
        }
        if is_const_l(&l1) {
            if l1[0] != 0.0 {
                self.bin(BinOp::Add, d, fld(d), imm(l1[0]));
            }
        } else {
            self.lin_to(tmp, l1);
            self.bin(BinOp::Add, d, fld(d), fld(tmp));
        }
    }
    /// Divides `v` by its length in place, as the `normalize` built-in does:
    /// first by its largest magnitude, so that the squares neither overflow nor
    /// underflow for any finite `v` (a zero vector becomes NaN; the reference
    /// keeps it zero, which no visible normal is).
    fn normalize(&mut self, v: [Field; 3]) {
        let (l, sq) = (self.e.f.f(TMP), self.e.f.f(TMP2));
        self.push(Instr::Un {
            op: UnOp::Abs,
            d: l,
            a: fld(v[0]),
        });
        for c in &v[1..] {
            self.push(Instr::Un {
                op: UnOp::Abs,
                d: sq,
                a: fld(*c),
            });
            self.bin(BinOp::Max, l, fld(l), fld(sq));
        }
        for c in v {
            self.bin(BinOp::Div, c, fld(c), fld(l));
        }
        self.bin(BinOp::Mul, l, fld(v[0]), fld(v[0]));
        for c in &v[1..] {
            self.bin(BinOp::Mul, sq, fld(*c), fld(*c));
            self.bin(BinOp::Add, l, fld(l), fld(sq));
        }
        self.push(Instr::Un {
            op: UnOp::Sqrt,
            d: l,
            a: fld(l),
        });
        for c in v {
            self.bin(BinOp::Div, c, fld(c), fld(l));
        }
    }
    /// `d := atan2(y, x)` taken in `[0, 2π)`, from the same reduction the
    /// built-in `atan` uses (`docs/builtins.md`): the ratio of the smaller to
    /// the larger magnitude, a shift by π/6 above tan 15°, an odd polynomial of
    /// degree 11, then the octant and quadrant.
    fn atan2(&mut self, d: Field, y: Field, x: Field) {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_6, PI, TAU};
        let f = self.e.f;
        let [ax, ay, mx, r, num, den, z] = std::array::from_fn(|k| f.f(AT + k as u32));
        let [fsw, fbig, fneg, fz] = std::array::from_fn(|k| f.flag(AF + k as u32));
        self.push(Instr::Un {
            op: UnOp::Abs,
            d: ax,
            a: fld(x),
        });
        self.push(Instr::Un {
            op: UnOp::Abs,
            d: ay,
            a: fld(y),
        });
        self.bin(BinOp::Max, mx, fld(ax), fld(ay));
        self.bin(BinOp::Min, r, fld(ax), fld(ay));
        self.bin(BinOp::Div, r, fld(r), fld(mx));
        // 0/0 at the axis: the angle is 0
        self.cmp(CmpOp::Eq, fz, fld(mx), imm(0.0));
        self.sel(r, fz, imm(0.0), fld(r));
        self.cmp(CmpOp::Gt, fsw, fld(ay), fld(ax));
        use pfman_codegen::atan_approx;
        let c = atan_approx::TAN_PI_6;
        self.cmp(CmpOp::Gt, fbig, fld(r), imm(atan_approx::TAN_PI_12));
        self.bin(BinOp::Sub, num, fld(r), imm(c));
        self.bin(BinOp::Mul, den, fld(r), imm(c));
        self.bin(BinOp::Add, den, fld(den), imm(1.0));
        self.bin(BinOp::Div, num, fld(num), fld(den));
        self.sel(r, fbig, fld(num), fld(r));
        self.bin(BinOp::Mul, z, fld(r), fld(r));
        let coefs = atan_approx::POLY;
        self.mov_imm(num, coefs[0]);
        for k in &coefs[1..] {
            self.bin(BinOp::Mul, num, fld(num), fld(z));
            self.bin(BinOp::Add, num, fld(num), imm(*k));
        }
        self.bin(BinOp::Mul, num, fld(num), fld(r));
        self.bin(BinOp::Add, den, fld(num), imm(FRAC_PI_6));
        self.sel(num, fbig, fld(den), fld(num));
        // the octant: atan(|y|/|x|) = π/2 − atan(|x|/|y|)
        self.bin(BinOp::Sub, den, imm(FRAC_PI_2), fld(num));
        self.push(Instr::Sel {
            d: num,
            c: fld(fsw),
            a: fld(den),
            b: fld(num),
        });
        // the quadrant: x < 0 → π − a; y < 0 → 2π − a
        self.cmp(CmpOp::Lt, fneg, fld(x), imm(0.0));
        self.bin(BinOp::Sub, den, imm(PI), fld(num));
        self.sel(num, fneg, fld(den), fld(num));
        self.cmp(CmpOp::Lt, fneg, fld(y), imm(0.0));
        self.bin(BinOp::Sub, den, imm(TAU), fld(num));
        self.sel(d, fneg, fld(den), fld(num));
    }
}

impl<'e> Emitter<'e> {
    /// The stream that rasterizes prepared primitive `p` for the sample at
    /// offset `off` within each pixel, writing surface id `p.index + 1` and
    /// the context groups of `target` (the primitive's instance layout) where
    /// it is nearest.
    pub fn primitive(
        &'e self,
        p: &Prepared,
        cam: &Camera,
        off: (f64, f64),
        target: &Target,
    ) -> Vec<Instr> {
        let mut o = Out {
            e: self,
            v: Vec::new(),
            ok: true,
        };
        let id = p.index as i64 + 1;
        match &p.shape {
            Shape::Tris(tris) => {
                for t in tris {
                    let mut one = Out {
                        e: self,
                        v: Vec::new(),
                        ok: true,
                    };
                    one.tri(t, id, off, target);
                    if one.ok {
                        o.v.extend(one.v);
                    }
                }
            }
            Shape::Sphere(s) => {
                o.sphere(s, cam, id, off, target);
            }
        }
        if o.ok { o.v } else { Vec::new() }
    }
}

impl Out<'_> {
    /// The depth test against the z-buffer and the writes of depth and id.
    fn depth_test(&mut self, z: Field, id: i64) {
        let f = self.e.f;
        self.cmp(CmpOp::Lt, f.flag(FL), fld(z), fld(f.zbuf));
        self.en_and(f.flag(FL));
        self.mov(f.zbuf, z);
        self.push(Instr::Mov {
            d: f.id,
            a: Operand::Imm(Imm::int(id)),
        });
    }

    fn tri(&mut self, t: &Tri, id: i64, off: (f64, f64), tg: &Target) {
        let f = self.e.f;
        let persp = self.e.persp;
        self.push(Instr::EnAll);
        // coverage: the three edge functions, each λ_i · area
        let mut lam = [[0.0; 3]; 3];
        for (e, l) in lam.iter_mut().enumerate() {
            let (a, b) = (t.ras[(e + 1) % 3], t.ras[(e + 2) % 3]);
            let ca = -(b[1] - a[1]);
            let cb = b[0] - a[0];
            let cc = (b[1] - a[1]) * a[0] - (b[0] - a[0]) * a[1];
            let c = [cc + ca * off.0 + cb * off.1, ca, cb];
            let d = self.lin(c);
            let op = if owns_edge(a, b) {
                CmpOp::Ge
            } else {
                CmpOp::Gt
            };
            self.cmp(op, f.flag(FL), fld(d), Operand::Imm(Imm::int(0)));
            self.en_and(f.flag(FL));
            *l = lscale(c, 1.0 / t.area);
        }
        // Σ λ_i · k_i
        let comb = |k: [f64; 3]| -> Lin {
            (0..3).fold([0.0; 3], |acc, i| ladd(acc, lscale(lam[i], k[i])))
        };
        let z = f.f(Z);
        if persp {
            // 1/z is linear in screen position
            let q = comb(t.z.map(|z| 1.0 / z));
            let qf = f.f(TMP2);
            self.lin_to(qf, q);
            self.bin(BinOp::Div, z, imm(1.0), fld(qf));
        } else {
            self.lin_to(z, comb(t.z));
            if t.z.iter().any(|&z| z <= 0.0) {
                self.cmp(CmpOp::Gt, f.flag(FL), fld(z), imm(0.0));
                self.en_and(f.flag(FL));
            }
        }
        self.depth_test(z, id);
        // a value interpolated perspective-correctly: (value/z) is linear
        let attr = |o: &mut Out<'_>, d: Field, v: TriVal, times_z: bool| match v {
            TriVal::Const(x) => o.mov_imm(d, x),
            TriVal::Corners(c) if persp => {
                let l = comb([c[0] / t.z[0], c[1] / t.z[1], c[2] / t.z[2]]);
                if times_z {
                    let tmp = o.e.f.f(TMP);
                    o.lin_to(tmp, l);
                    o.bin(BinOp::Mul, d, fld(tmp), fld(z));
                } else {
                    o.lin_to(d, l);
                }
            }
            TriVal::Corners(c) => o.lin_to(d, comb(c)),
        };
        // a value into `d` (any format): an immediate when it is constant,
        // else computed as a single (in `d` or the staging slot) and put
        let value = |o: &mut Out<'_>, d: Field, v: TriVal, times_z: bool| {
            if let TriVal::Const(x) = v {
                o.mov_imm(d, x);
            } else {
                let st = o.stage(d, T0);
                attr(o, st, v, times_z);
                o.put(d, st);
            }
        };
        // P, and under perspective I = P
        let p_dst = tg.p.or(if persp { tg.i } else { None });
        if let Some(dst) = p_dst {
            let st = self.stage3(dst);
            attr(self, st[0], t.p[0], true);
            attr(self, st[1], t.p[1], true);
            self.mov(st[2], z);
            self.put_p(st, dst, (persp && tg.p.is_some()).then_some(tg.i).flatten());
        }
        if let (false, Some(i)) = (persp, tg.i) {
            self.mov_imm(i[0], 0.0);
            self.mov_imm(i[1], 0.0);
            self.put(i[2], z);
        }
        if let Some(n) = tg.n {
            if t.n_varies {
                // a normal is normalized per pixel, so 1/z's scale may stay
                let st = self.stage3(n);
                for (d, v) in st.iter().zip(t.n) {
                    attr(self, *d, v, false);
                }
                self.normalize(st);
                for (d, v) in n.iter().zip(st) {
                    self.put(*d, v);
                }
            } else {
                for (d, v) in n.iter().zip(t.n) {
                    value(self, *d, v, false);
                }
            }
        }
        if let Some(d) = tg.s {
            value(self, d, t.s, true);
        }
        if let Some(d) = tg.t {
            value(self, d, t.t, true);
        }
        for (dst, vals) in [(tg.cs, t.cs), (tg.os, t.os)] {
            if let Some(dst) = dst {
                for k in 0..3 {
                    value(self, dst[k], vals[k], true);
                }
            }
        }
        // the varying parameters
        for ((fields, is_unit), vals) in tg.params.iter().zip(&t.params) {
            if *is_unit {
                for (d, v) in fields.chunks(3).zip(vals.chunks(3)) {
                    let (Ok(d3), Ok(v3)) = (<[Field; 3]>::try_from(d), <[TriVal; 3]>::try_from(v))
                    else {
                        for (d, v) in d.iter().zip(v) {
                            value(self, *d, *v, true);
                        }
                        continue;
                    };
                    if let [TriVal::Const(a), TriVal::Const(b), TriVal::Const(c)] = v3 {
                        for (d, x) in d3.iter().zip(unit([a, b, c])) {
                            self.mov_imm(*d, x);
                        }
                        continue;
                    }
                    let st = self.stage3(d3);
                    for k in 0..3 {
                        attr(self, st[k], v3[k], false);
                    }
                    self.normalize(st);
                    for k in 0..3 {
                        self.put(d3[k], st[k]);
                    }
                }
            } else {
                for (d, v) in fields.iter().zip(vals) {
                    value(self, *d, *v, true);
                }
            }
        }
    }

    /// A sphere: its coverage and depth test, then the context of the pixels
    /// it wins and the values its stream reads.
    fn sphere(&mut self, s: &Sphere, cam: &Camera, id: i64, off: (f64, f64), tg: &Target) {
        let Some(ray) = self.sphere_depth(s, cam, id, off) else {
            return;
        };
        self.sphere_context(s, &ray, tg);
        self.sphere_values(s, &ray, tg);
    }

    /// The sphere's coverage and depth test: the eye ray of each PE, in object
    /// space, meets the sphere at a root that passes the front, z and angle
    /// tests, nearer than the z-buffer. The ray and the depth field (`None`,
    /// and `ok` cleared, for a form the streams cannot express).
    fn sphere_depth(
        &mut self,
        s: &Sphere,
        cam: &Camera,
        id: i64,
        off: (f64, f64),
    ) -> Option<SphereRay> {
        let f = self.e.f;
        let persp = self.e.persp;
        // the eye ray of the PE at screen (x, y): o + t·d, each linear in x, y
        let ray = |x: f64, y: f64| cam.raster_ray([x + off.0, y + off.1]);
        let (o0, d0) = ray(0.0, 0.0);
        let (ox, dx) = ray(1.0, 0.0);
        let (oy, dy) = ray(0.0, 1.0);
        let o: [Lin; 3] = std::array::from_fn(|k| [o0[k], ox[k] - o0[k], oy[k] - o0[k]]);
        let d: [Lin; 3] = std::array::from_fn(|k| [d0[k], dx[k] - d0[k], dy[k] - d0[k]]);
        // in object space
        let m = &s.eye_to_object;
        let oo: [Lin; 3] = {
            let v = mlin(m, &o);
            std::array::from_fn(|r| ladd(v[r], [m.m[r][3], 0.0, 0.0]))
        };
        let dd = mlin(m, &d);
        // the roots are found in object space scaled by μ and for the direction
        // scaled by λ, powers of 2 (exact) that bring the radius and the ray's
        // origin, and its direction, near 1: a, b, c and the discriminant then
        // neither overflow nor underflow a single for a scene scaled by 1e±20;
        // the root t' found is t·μ/λ
        let (mx, my) = (self.e.mx, self.e.my);
        let lin_bound = |v: &[Lin; 3]| {
            v.iter()
                .map(|c| c[0].abs() + c[1].abs() * mx + c[2].abs() * my)
                .fold(0.0f64, f64::max)
        };
        let lambda = near_1(lin_bound(&dd));
        let mu = near_1(lin_bound(&oo).max(s.radius.abs()));
        let ddn: [Lin; 3] = std::array::from_fn(|k| lscale(dd[k], lambda));
        let oon: [Lin; 3] = std::array::from_fn(|k| lscale(oo[k], mu));
        let a = ldot(&ddn, &ddn);
        let b2 = ldot(&oon, &ddn); // b / 2
        let rn = s.radius * mu;
        let c = qadd(ldot(&oon, &oon), [0.0, 0.0, 0.0, 0.0, 0.0, -rn * rn]);
        // b is linear; one of a, c is constant (a perspective ray starts at the
        // eye, an orthographic one has a constant direction)
        if b2[..3].iter().any(|&x| x != 0.0) {
            self.ok = false;
            return None;
        }
        let b: Lin = [2.0 * b2[5], 2.0 * b2[3], 2.0 * b2[4]];
        let ac = if is_const_q(&a) {
            qscale(c, a[5])
        } else if is_const_q(&c) {
            qscale(a, c[5])
        } else {
            self.ok = false;
            return None;
        };
        // b² − 4ac = 4(a·r² − |oon × ddn|²) (Lagrange's identity): the cross
        // product is small near the sphere however far it is, where b² and 4ac
        // are about |oon|²·a each and cancelled to their last digits
        let cr = lcross(&oon, &ddn);
        let disc = match (q_as_lin(cr[0]), q_as_lin(cr[1]), q_as_lin(cr[2])) {
            (Some(x), Some(y), Some(z)) => qscale(
                qadd(
                    qscale(a, rn * rn),
                    qscale(ldot(&[x, y, z], &[x, y, z]), -1.0),
                ),
                4.0,
            ),
            _ => qadd(lmul(b, b), qscale(ac, -4.0)),
        };
        self.push(Instr::EnAll);
        let e = self.quad(disc);
        self.cmp(CmpOp::Ge, f.flag(FL), fld(e), Operand::Imm(Imm::int(0)));
        self.en_and(f.flag(FL));
        let sq = f.f(SQ);
        self.cvt(sq, e);
        self.push(Instr::Un {
            op: UnOp::Sqrt,
            d: sq,
            a: fld(sq),
        });
        let nb = f.f(NB);
        self.lin_to(nb, lscale(b, -1.0));
        let a2 = f.f(A2);
        if is_const_q(&a) {
            self.mov_imm(a2, 2.0 * a[5]);
        } else {
            let e = self.quad(qscale(a, 2.0));
            self.cvt(a2, e);
        }
        let (t0, t1) = (f.f(T0), f.f(T1));
        self.bin(BinOp::Sub, t0, fld(nb), fld(sq));
        self.bin(BinOp::Div, t0, fld(t0), fld(a2));
        // which tests a root needs: in front of the eye (eye-space z = t), the
        // z range, the angle
        let clip_z = s.zmin > -s.radius.abs() || s.zmax < s.radius.abs();
        let clip_phi = s.tmax < std::f64::consts::TAU;
        let eye_inside = persp && (c[5] <= 0.0);
        let test_front = !s.in_front;
        let two_roots = clip_z || clip_phi || eye_inside || (!persp && test_front);
        let q_of = |o: &mut Out<'_>, t: Field, k: usize, dst: Field| {
            o.affine_t(dst, oon[k], t, ddn[k]);
        };
        let phi = f.f(PHI);
        let validity = |o: &mut Out<'_>, t: Field, v: Field| {
            // v := every test of root t
            o.push(Instr::Mov {
                d: v,
                a: Operand::Imm(Imm::int(1)),
            });
            let fl = o.e.f.flag(FL);
            let and = |o: &mut Out<'_>, op: CmpOp, a: Field, b: f64| {
                o.cmp(op, fl, fld(a), imm(b));
                o.bin(BinOp::And, v, fld(v), fld(fl));
            };
            if test_front {
                and(o, CmpOp::Gt, t, 0.0);
            }
            if clip_z {
                let qz = o.e.f.f(QZ);
                q_of(o, t, 2, qz);
                and(o, CmpOp::Ge, qz, s.zmin * mu);
                and(o, CmpOp::Le, qz, s.zmax * mu);
            }
            if clip_phi {
                let (qx, qy) = (o.e.f.f(QX), o.e.f.f(QY));
                q_of(o, t, 0, qx);
                q_of(o, t, 1, qy);
                o.atan2(phi, qy, qx);
                and(o, CmpOp::Le, phi, s.tmax);
            }
        };
        let z = f.f(Z);
        if two_roots {
            self.bin(BinOp::Add, t1, fld(nb), fld(sq));
            self.bin(BinOp::Div, t1, fld(t1), fld(a2));
            validity(self, t0, f.flag(V0));
            validity(self, t1, f.flag(V1));
            self.sel(z, f.flag(V0), fld(t0), fld(t1));
            self.bin(BinOp::Or, f.flag(COVER), fld(f.flag(V0)), fld(f.flag(V1)));
            self.en_and(f.flag(COVER));
        } else {
            self.mov(z, t0);
            if test_front {
                self.cmp(CmpOp::Gt, f.flag(FL), fld(z), imm(0.0));
                self.en_and(f.flag(FL));
            }
        }
        // t = t'·λ/μ, the eye-space depth
        if lambda != mu {
            self.bin(BinOp::Mul, z, fld(z), imm(lambda / mu));
        }
        self.depth_test(z, id);
        Some(SphereRay {
            o,
            d,
            oo,
            dd,
            oon,
            ddn,
            two_roots,
            z,
        })
    }

    /// The sphere's hit for its normal, without cancellation however far
    /// the sphere is from the eye: q' = m' + δ'·ddn, where m' = ddn × (oon ×
    /// ddn) / (ddn·ddn) is the ray's point nearest the centre (a quadratic in
    /// screen position over `a`, evaluated exactly, where `oon + t'·ddn`
    /// lost everything to cancellation once |oon| ≫ r) and δ' = ∓√disc/(2a)
    /// the chosen root's offset from it. `m'` in `QX`–`QZ`, δ' in `T1`; `None`
    /// when both the origin and the direction vary (no quadratic).
    fn sphere_hit(&mut self, ray: &SphereRay) -> Option<Hit> {
        let f = self.e.f;
        let c = lcross(&ray.oon, &ray.ddn);
        let c: [Lin; 3] = [q_as_lin(c[0])?, q_as_lin(c[1])?, q_as_lin(c[2])?];
        let mq = lcross(&ray.ddn, &c);
        let (sq, a2, delta) = (f.f(SQ), f.f(A2), f.f(T1));
        self.bin(BinOp::Div, delta, fld(sq), fld(a2));
        let tmp = f.f(TMP);
        self.push(Instr::Un {
            op: UnOp::Neg,
            d: tmp,
            a: fld(delta),
        });
        if ray.two_roots {
            // t0 (the nearer) when V0, else t1
            self.sel(delta, f.flag(V0), fld(tmp), fld(delta));
        } else {
            self.mov(delta, tmp);
        }
        let m = [f.f(QX), f.f(QY), f.f(QZ)];
        for (k, &mk) in m.iter().enumerate() {
            let e = self.quad(mq[k]);
            self.cvt(mk, e);
            self.bin(BinOp::Mul, mk, fld(mk), imm(2.0));
            self.bin(BinOp::Div, mk, fld(mk), fld(a2));
        }
        Some(Hit { m, delta })
    }

    /// The context of the pixels the sphere won: P, under perspective I = P −
    /// eye (orthographic: the ray's direction), and the normal.
    fn sphere_context(&mut self, s: &Sphere, ray: &SphereRay, tg: &Target) {
        let persp = self.e.persp;
        let SphereRay { o, d, z, .. } = *ray;
        // the hit for the normal, before P's staging reuses the roots' slots
        let hit = if tg.n.is_some() {
            self.sphere_hit(ray)
        } else {
            None
        };
        let p_dst = tg.p.or(if persp { tg.i } else { None });
        if let Some(dst) = p_dst {
            let st = self.stage3(dst);
            for k in 0..3 {
                self.affine_t(st[k], o[k], z, d[k]);
            }
            self.put_p(st, dst, (persp && tg.p.is_some()).then_some(tg.i).flatten());
        }
        if let (false, Some(i)) = (persp, tg.i) {
            for (dst, dk) in i.iter().zip(d) {
                let st = self.stage(*dst, T0);
                self.affine_t(st, [0.0; 3], z, dk);
                self.put(*dst, st);
            }
        }
        if let (Some(n), Some(hit)) = (tg.n, hit) {
            // N = W·q' (q' = μ·q, the hit in the roots' space) = W·m' +
            // δ'·W·ddn, scaled by κ, the power of 2 that brings |W| near 1
            // (W alone is 1e20 for a scene scaled by 1e-20): the coefficients,
            // found in f64, fit a single; normalize takes any length
            let wmax = s.w.m[..3]
                .iter()
                .flat_map(|row| row[..3].iter())
                .fold(0.0f64, |a, x| a.max(x.abs()));
            let kappa = near_1(wmax);
            let wd = mlin(&s.w, &ray.ddn);
            let st = self.stage3(n);
            let tmp = self.e.f.f(TMP);
            for (k, &dst) in st.iter().enumerate() {
                self.bin(BinOp::Mul, dst, fld(hit.m[0]), imm(s.w.m[k][0] * kappa));
                for j in 1..3 {
                    self.bin(BinOp::Mul, tmp, fld(hit.m[j]), imm(s.w.m[k][j] * kappa));
                    self.bin(BinOp::Add, dst, fld(dst), fld(tmp));
                }
                self.lin_to(tmp, lscale(wd[k], kappa));
                self.bin(BinOp::Mul, tmp, fld(tmp), fld(hit.delta));
                self.bin(BinOp::Add, dst, fld(dst), fld(tmp));
            }
            self.normalize(st);
            for k in 0..3 {
                self.put(n[k], st[k]);
            }
        } else if let Some(n) = tg.n {
            // (not reached: a sphere whose ray origin and direction both vary
            // has no depth stream) N = W·oo + t·W·dd
            let (wo, wd) = (mlin(&s.w, &ray.oo), mlin(&s.w, &ray.dd));
            let st = self.stage3(n);
            for k in 0..3 {
                self.affine_t(st[k], wo[k], z, wd[k]);
            }
            self.normalize(st);
            for k in 0..3 {
                self.put(n[k], st[k]);
            }
        }
    }

    /// The values the stream reads that vary over the sphere: from its
    /// parametric (u, v) when a value needs them (`s`, `t`, `Cs`, `Os` and the
    /// varying parameters, unit ones normalized in groups of 3).
    fn sphere_values(&mut self, s: &Sphere, ray: &SphereRay, tg: &Target) {
        let f = self.e.f;
        let SphereRay { oo, dd, z, .. } = *ray;
        let phi = f.f(PHI);
        let q_of = |o: &mut Out<'_>, t: Field, k: usize, dst: Field| {
            o.affine_t(dst, oo[k], t, dd[k]);
        };
        let mut wanted: Vec<(Field, SphVal)> = Vec::new();
        if let Some(d) = tg.s {
            wanted.push((d, s.s));
        }
        if let Some(d) = tg.t {
            wanted.push((d, s.t));
        }
        for (dst, vals) in [(tg.cs, s.cs), (tg.os, s.os)] {
            if let Some(dst) = dst {
                wanted.extend(dst.into_iter().zip(vals));
            }
        }
        // unit parameters are normalized as groups of 3
        let mut groups: Vec<([Field; 3], [SphVal; 3])> = Vec::new();
        for ((fields, is_unit), vals) in tg.params.iter().zip(&s.params) {
            if *is_unit {
                for (d, v) in fields.chunks(3).zip(vals.chunks(3)) {
                    match (<[Field; 3]>::try_from(d), <[SphVal; 3]>::try_from(v)) {
                        (Ok(d3), Ok(v3)) => groups.push((d3, v3)),
                        _ => wanted.extend(d.iter().copied().zip(v.iter().copied())),
                    }
                }
            } else {
                wanted.extend(fields.iter().copied().zip(vals.iter().copied()));
            }
        }
        let all: Vec<SphVal> = wanted
            .iter()
            .map(|w| w.1)
            .chain(groups.iter().flat_map(|g| g.1))
            .collect();
        let bilinear = all.iter().any(|w| matches!(w, SphVal::Bilinear(_)));
        let need_u = bilinear || all.iter().any(|w| matches!(w, SphVal::U));
        let need_v = bilinear || all.iter().any(|w| matches!(w, SphVal::V));
        let (u, v) = (f.f(U), f.f(V));
        if need_u {
            let (qx, qy) = (f.f(QX), f.f(QY));
            q_of(self, z, 0, qx);
            q_of(self, z, 1, qy);
            self.atan2(phi, qy, qx);
            if s.tmax > 0.0 {
                self.bin(BinOp::Div, u, fld(phi), imm(s.tmax));
            } else {
                self.mov_imm(u, 0.0);
            }
        }
        if need_v {
            if s.zmax > s.zmin {
                let qz = f.f(QZ);
                q_of(self, z, 2, qz);
                self.bin(BinOp::Sub, v, fld(qz), imm(s.zmin));
                self.bin(BinOp::Div, v, fld(v), imm(s.zmax - s.zmin));
            } else {
                self.mov_imm(v, 0.0);
            }
        }
        let uv = f.f(UV);
        if bilinear {
            self.bin(BinOp::Mul, uv, fld(u), fld(v));
        }
        // one value into the single `d`
        let elem = |o: &mut Out<'_>, d: Field, val: SphVal| match val {
            SphVal::Const(x) => o.mov_imm(d, x),
            SphVal::U => o.mov(d, u),
            SphVal::V => o.mov(d, v),
            SphVal::Bilinear([c0, c1, c2, c3]) => {
                // c0 + u(c1 − c0) + v(c2 − c0) + uv(c0 − c1 − c2 + c3)
                let tmp = o.e.f.f(TMP);
                o.bin(BinOp::Mul, d, fld(u), imm(c1 - c0));
                o.bin(BinOp::Mul, tmp, fld(v), imm(c2 - c0));
                o.bin(BinOp::Add, d, fld(d), fld(tmp));
                o.bin(BinOp::Mul, tmp, fld(uv), imm(c0 - c1 - c2 + c3));
                o.bin(BinOp::Add, d, fld(d), fld(tmp));
                o.bin(BinOp::Add, d, fld(d), imm(c0));
            }
        };
        for (dst, val) in wanted {
            match val {
                SphVal::Const(x) => self.mov_imm(dst, x),
                _ => {
                    let st = self.stage(dst, T0);
                    elem(self, st, val);
                    self.put(dst, st);
                }
            }
        }
        for (d3, v3) in groups {
            if let [SphVal::Const(a), SphVal::Const(b), SphVal::Const(c)] = v3 {
                for (d, x) in d3.iter().zip(unit([a, b, c])) {
                    self.mov_imm(*d, x);
                }
                continue;
            }
            let st = self.stage3(d3);
            for k in 0..3 {
                elem(self, st[k], v3[k]);
            }
            self.normalize(st);
            for k in 0..3 {
                self.put(d3[k], st[k]);
            }
        }
    }
}

/// The power of 2 that brings `bound` near 1 (1 for 0 or a non-finite bound):
/// an exact scale for values of about that magnitude.
fn near_1(bound: f64) -> f64 {
    if bound > 0.0 && bound.is_finite() {
        (-bound.log2().round()).exp2()
    } else {
        1.0
    }
}
