//! Host-side rasterization: what each sample sees, by the rules of
//! `docs/rendering.md` (spheres as quadrics, polygons as triangle fans with
//! perspective-correct interpolation), and which regions a primitive can touch.

use pfman_scene::{Camera, Class, Geometry, Matrix, Primitive, Projection, Scene};
use pfman_sim::{CmpOp, Field, FixedFmt, FloatFmt, Imm, Instr, Operand};

/// Primitive variables the rasterizer interpolates itself into the context.
pub(crate) const BUILTIN_VARS: &[&str] = &["P", "N", "Cs", "Os", "st", "s", "t"];

/// The context of one sample: what the G-buffer receives.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Index into `Scene::primitives`.
    pub prim: usize,
    /// Eye-space depth.
    pub depth: f64,
    pub p: [f64; 3],
    pub n: [f64; 3],
    pub i: [f64; 3],
    pub s: f64,
    pub t: f64,
    pub cs: [f64; 3],
    pub os: [f64; 3],
}

/// A triangle of a polygon fan, in eye space and raster.
pub(crate) struct Tri {
    eye: [[f64; 3]; 3],
    ras: [[f64; 2]; 3],
    area: f64,
    /// Point indices (vertex/varying values) and face-vertex indices
    /// (facevarying values) of the three corners, and the face (uniform values).
    pidx: [usize; 3],
    fvidx: [usize; 3],
    face: usize,
}

/// Where a hit is, for interpolating primitive variables.
enum At<'a> {
    /// A sphere's parametric (u, v): bilinear over its 4 corners.
    Sphere(f64, f64),
    /// A triangle with perspective-correct weights.
    Tri(&'a Tri, [f64; 3]),
}

/// A primitive variable's value at a hit, by its class (`docs/rendering.md`).
fn var_at(prim: &Primitive, name: &str, at: &At<'_>) -> Option<Vec<f64>> {
    let v = prim.var(name)?;
    let n = v.components;
    let mix = |items: &[(usize, f64)]| -> Option<Vec<f64>> {
        let mut out = vec![0.0; n];
        for &(i, w) in items {
            let e = v.element(i)?;
            for (o, x) in out.iter_mut().zip(e) {
                *o += w * x;
            }
        }
        Some(out)
    };
    match (v.class, at) {
        (Class::Constant, _) => v.element(0).map(<[f64]>::to_vec),
        (Class::Uniform, At::Sphere(..)) => v.element(0).map(<[f64]>::to_vec),
        (Class::Uniform, At::Tri(t, _)) => v.element(t.face).map(<[f64]>::to_vec),
        (_, At::Sphere(u, w)) => mix(&[
            (0, (1.0 - u) * (1.0 - w)),
            (1, u * (1.0 - w)),
            (2, (1.0 - u) * w),
            (3, u * w),
        ]),
        (Class::FaceVarying, At::Tri(t, w)) => {
            mix(&[(t.fvidx[0], w[0]), (t.fvidx[1], w[1]), (t.fvidx[2], w[2])])
        }
        (_, At::Tri(t, w)) => mix(&[(t.pidx[0], w[0]), (t.pidx[1], w[1]), (t.pidx[2], w[2])]),
    }
}

fn three(v: Option<Vec<f64>>, or: [f64; 3]) -> [f64; 3] {
    match v.as_deref() {
        Some([a, b, c, ..]) => [*a, *b, *c],
        _ => or,
    }
}

/// `s`, `t` from `st`, else `s` / `t`, else the default.
fn st_at(prim: &Primitive, at: &At<'_>, or: [f64; 2]) -> [f64; 2] {
    if let Some(v) = var_at(prim, "st", at)
        && let [s, t, ..] = v.as_slice()
    {
        return [*s, *t];
    }
    let s = var_at(prim, "s", at).and_then(|v| v.first().copied());
    let t = var_at(prim, "t", at).and_then(|v| v.first().copied());
    [s.unwrap_or(or[0]), t.unwrap_or(or[1])]
}

pub(crate) struct Prepared<'s> {
    prim: &'s Primitive,
    index: usize,
    object_to_eye: Matrix,
    eye_to_object: Matrix,
    normal_to_eye: Matrix,
    tris: Vec<(Tri, [f64; 3])>,
    /// Raster bounding box `[x0, y0, x1, y1]`, or `None` for "anywhere".
    bbox: Option<[f64; 4]>,
}

fn to_raster(cam: &Camera, p: [f64; 3]) -> Option<[f64; 2]> {
    if matches!(cam.projection, Projection::Perspective { .. }) && p[2] <= 0.0 {
        return None;
    }
    cam.camera_to_screen(p).map(|s| cam.screen_to_raster(s))
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    if l > 0.0 {
        [a[0] / l, a[1] / l, a[2] / l]
    } else {
        a
    }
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
                at += n;
                out.push(face);
            }
            out
        }
    }
}

/// Everything the rasterizer needs per primitive, computed once.
pub(crate) fn prepare(scene: &Scene) -> Vec<Prepared<'_>> {
    let cam = &scene.camera;
    let w2e = cam.world_to_camera;
    let mut out = Vec::new();
    for (index, prim) in scene.primitives.iter().enumerate() {
        let object_to_eye = w2e.mul(&prim.object_to_world);
        let Some(eye_to_object) = object_to_eye.inverse() else {
            continue; // singular: flattened to nothing visible
        };
        let normal_to_eye = eye_to_object.transpose();
        let mut tris = Vec::new();
        let mut corners = Vec::new();
        for (face_index, (face, pidx, fvidx)) in faces(prim).into_iter().enumerate() {
            let eye: Vec<[f64; 3]> = face
                .iter()
                .map(|&p| object_to_eye.transform_point(p))
                .collect();
            corners.extend(eye.iter().copied());
            // Newell normal
            let mut nn = [0.0; 3];
            for (k, a) in eye.iter().enumerate() {
                let b = eye.get((k + 1) % eye.len()).copied().unwrap_or(*a);
                nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
                nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
                nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
            }
            let nn = unit(nn);
            for k in 1..eye.len().saturating_sub(1) {
                let (Some(&v0), Some(&v1), Some(&v2)) = (eye.first(), eye.get(k), eye.get(k + 1))
                else {
                    continue;
                };
                let (Some(r0), Some(r1), Some(r2)) =
                    (to_raster(cam, v0), to_raster(cam, v1), to_raster(cam, v2))
                else {
                    continue;
                };
                let at = |v: &[usize], i: usize| v.get(i).copied().unwrap_or(0);
                let mut t = Tri {
                    eye: [v0, v1, v2],
                    ras: [r0, r1, r2],
                    area: edge(r0, r1, r2),
                    pidx: [at(&pidx, 0), at(&pidx, k), at(&pidx, k + 1)],
                    fvidx: [at(&fvidx, 0), at(&fvidx, k), at(&fvidx, k + 1)],
                    face: face_index,
                };
                if t.area < 0.0 {
                    t.eye.swap(1, 2);
                    t.ras.swap(1, 2);
                    t.pidx.swap(1, 2);
                    t.fvidx.swap(1, 2);
                    t.area = -t.area;
                }
                if t.area > 0.0 {
                    tris.push((t, nn));
                }
            }
        }
        if let Geometry::Sphere { radius, .. } = prim.geometry {
            let r = radius.abs();
            for &x in &[-r, r] {
                for &y in &[-r, r] {
                    for &z in &[-r, r] {
                        corners.push(object_to_eye.transform_point([x, y, z]));
                    }
                }
            }
        }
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
        out.push(Prepared {
            prim,
            index,
            object_to_eye,
            eye_to_object,
            normal_to_eye,
            tris,
            bbox,
        });
    }
    out
}

/// The prepared primitives (indices into the prepared list) whose raster bounds
/// meet the pixels `[x0, y0, x1, y1)`.
pub(crate) fn touching(prepared: &[Prepared<'_>], _cam: &Camera, b: [u32; 4]) -> Vec<usize> {
    let [x0, y0, x1, y1] = b.map(f64::from);
    prepared
        .iter()
        .enumerate()
        .filter(|(_, p)| match p.bbox {
            None => {
                !matches!(
                    p.prim.geometry,
                    Geometry::Polygon { .. } | Geometry::PointsPolygons { .. }
                ) || !p.tris.is_empty()
            }
            Some([bx0, by0, bx1, by1]) => bx1 >= x0 && bx0 <= x1 && by1 >= y0 && by0 <= y1,
        })
        .map(|(i, _)| i)
        .collect()
}

fn edge(a: [f64; 2], b: [f64; 2], q: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])
}

/// Whether a sample with edge value `e` on edge `a → b` is inside (the tie rule).
fn inside(a: [f64; 2], b: [f64; 2], e: f64) -> bool {
    if e > 0.0 {
        return true;
    }
    if e < 0.0 {
        return false;
    }
    let g = [-(b[1] - a[1]), b[0] - a[0]];
    g[0] > 0.0 || (g[0] == 0.0 && g[1] > 0.0)
}

/// The nearest sample among `which` (indices into `prepared`) at raster `r`.
/// Ties in depth keep the earlier primitive.
pub(crate) fn nearest(
    prepared: &[Prepared<'_>],
    which: &[usize],
    cam: &Camera,
    r: [f64; 2],
) -> Option<Sample> {
    let (o, d) = cam.raster_ray(r);
    let mut best: Option<Sample> = None;
    for &k in which {
        let Some(p) = prepared.get(k) else { continue };
        let hit = match p.prim.geometry {
            Geometry::Sphere { .. } => sphere(p, o, d),
            _ => polygon(p, cam, r),
        };
        if let Some(h) = hit
            && best.as_ref().is_none_or(|b| h.depth < b.depth)
        {
            best = Some(h);
        }
    }
    best
}

fn sphere(p: &Prepared<'_>, o: [f64; 3], d: [f64; 3]) -> Option<Sample> {
    let Geometry::Sphere {
        radius,
        zmin,
        zmax,
        thetamax,
    } = p.prim.geometry
    else {
        return None;
    };
    let oo = p.eye_to_object.transform_point(o);
    let dd = p.eye_to_object.transform_vector(d);
    let a = dot(dd, dd);
    let b = 2.0 * dot(oo, dd);
    let c = dot(oo, oo) - radius * radius;
    let disc = b * b - 4.0 * a * c;
    if a == 0.0 || disc < 0.0 {
        return None;
    }
    let sq = disc.sqrt();
    let (t0, t1) = ((-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a));
    let tmax = thetamax.to_radians();
    for t in [t0.min(t1), t0.max(t1)] {
        let q = [oo[0] + t * dd[0], oo[1] + t * dd[1], oo[2] + t * dd[2]];
        if q[2] < zmin || q[2] > zmax {
            continue;
        }
        let mut phi = q[1].atan2(q[0]);
        if phi < 0.0 {
            phi += std::f64::consts::TAU;
        }
        if phi > tmax {
            continue;
        }
        let pe = p.object_to_eye.transform_point(q);
        if pe[2] <= 0.0 {
            continue;
        }
        let n =
            unit(
                p.normal_to_eye
                    .transform_vector([q[0] / radius, q[1] / radius, q[2] / radius]),
            );
        let u = if tmax > 0.0 { phi / tmax } else { 0.0 };
        let v = if zmax > zmin {
            (q[2] - zmin) / (zmax - zmin)
        } else {
            0.0
        };
        let at = At::Sphere(u, v);
        let [s, tt] = st_at(p.prim, &at, [u, v]);
        return Some(Sample {
            prim: p.index,
            depth: pe[2],
            p: pe,
            n,
            i: sub(pe, o),
            s,
            t: tt,
            cs: three(var_at(p.prim, "Cs", &at), p.prim.attributes.color),
            os: three(var_at(p.prim, "Os", &at), p.prim.attributes.opacity),
        });
    }
    None
}

fn polygon(p: &Prepared<'_>, cam: &Camera, r: [f64; 2]) -> Option<Sample> {
    let persp = matches!(cam.projection, Projection::Perspective { .. });
    let mut best: Option<Sample> = None;
    for (t, nn) in &p.tris {
        let [a, b, c] = t.ras;
        let (ea, eb, ec) = (edge(b, c, r), edge(c, a, r), edge(a, b, r));
        if !(inside(b, c, ea) && inside(c, a, eb) && inside(a, b, ec)) {
            continue;
        }
        let lam = [ea / t.area, eb / t.area, ec / t.area];
        let w = if persp {
            let q = [
                lam[0] / t.eye[0][2],
                lam[1] / t.eye[1][2],
                lam[2] / t.eye[2][2],
            ];
            let sum: f64 = q.iter().sum();
            if sum == 0.0 {
                continue;
            }
            [q[0] / sum, q[1] / sum, q[2] / sum]
        } else {
            lam
        };
        let mut pe = [0.0; 3];
        for (wi, e) in w.iter().zip(&t.eye) {
            for k in 0..3 {
                pe[k] += wi * e[k];
            }
        }
        if pe[2] <= 0.0 {
            continue;
        }
        let i = if persp { pe } else { [0.0, 0.0, pe[2]] };
        let at = At::Tri(t, w);
        let [s, tt] = st_at(p.prim, &at, [0.0, 0.0]);
        let n = match var_at(p.prim, "N", &at) {
            Some(v) if v.len() >= 3 => unit(p.normal_to_eye.transform_vector([v[0], v[1], v[2]])),
            _ => *nn,
        };
        let hit = Sample {
            prim: p.index,
            depth: pe[2],
            p: pe,
            n,
            i,
            s,
            t: tt,
            cs: three(var_at(p.prim, "Cs", &at), p.prim.attributes.color),
            os: three(var_at(p.prim, "Os", &at), p.prim.attributes.opacity),
        };
        if best.as_ref().is_none_or(|b| hit.depth < b.depth) {
            best = Some(hit);
        }
    }
    best
}

/// The instructions host rasterization stands for, for one primitive in one
/// region and sample, as `docs/pipeline.md` lists them; their cost is counted
/// with the simulator's cost table (the instructions are not run: the host
/// computes the same values). The addresses are placeholders: costs depend only
/// on formats.
pub(crate) fn stand_in(p: &Prepared<'_>) -> Vec<Instr> {
    let e = Field::fixed(0, FixedFmt::s(31, -8));
    let z = Field::fixed(32, FixedFmt::s(31, -16));
    let zbuf = Field::fixed(64, FixedFmt::s(31, -16));
    let id = Field::fixed(96, FixedFmt::u(32, 0));
    let flag = Field::flag(128);
    let num = Field::fixed(129, FixedFmt::s(31, -16));
    let f = Field::float(161, FloatFmt::SINGLE);
    let wf = Field::float(193, FloatFmt::SINGLE);
    let zero = || Operand::Imm(Imm::int(0));
    let lin = |d| Instr::Lin {
        d,
        coef: [Imm::int(0), Imm::int(0), Imm::int(0)],
    };
    let quad = |d| Instr::Quad {
        d,
        coef: [Imm::int(0); 6],
    };
    // the nearest-hit test and the writes of a winner
    let depth_test = [
        Instr::Cmp {
            op: CmpOp::Lt,
            d: flag,
            a: Operand::Field(z),
            b: Operand::Field(zbuf),
        },
        Instr::EnAnd { f: flag },
        Instr::Mov {
            d: zbuf,
            a: Operand::Field(z),
        },
        Instr::Mov {
            d: id,
            a: Operand::Imm(Imm::int(0)),
        },
    ];
    let mut v = Vec::new();
    match p.prim.geometry {
        Geometry::Sphere { .. } => {
            // coverage: the ray's discriminant, a quadratic in x, y
            v.push(quad(e));
            v.push(Instr::Cmp {
                op: CmpOp::Ge,
                d: flag,
                a: Operand::Field(e),
                b: zero(),
            });
            v.push(Instr::EnAnd { f: flag });
            // depth: the nearer root
            v.push(Instr::Cvt {
                d: f,
                a: Operand::Field(e),
                mode: pfman_sim::CvtMode::Round,
            });
            v.push(Instr::Un {
                op: pfman_sim::UnOp::Sqrt,
                d: f,
                a: Operand::Field(f),
            });
            v.push(quad(z));
            v.extend(depth_test.iter().cloned());
            // the context: 17 singles, each a quadratic plus the root's share
            for _ in 0..CONTEXT_SINGLES {
                v.push(quad(num));
                v.push(Instr::Cvt {
                    d: wf,
                    a: Operand::Field(num),
                    mode: pfman_sim::CvtMode::Round,
                });
                v.push(Instr::Bin {
                    op: pfman_sim::BinOp::Add,
                    d: wf,
                    a: Operand::Field(wf),
                    b: Operand::Field(f),
                });
            }
            v.push(Instr::EnAll);
        }
        _ => {
            for _ in &p.tris {
                // coverage: three edge functions
                for _ in 0..3 {
                    v.push(lin(e));
                    v.push(Instr::Cmp {
                        op: CmpOp::Ge,
                        d: flag,
                        a: Operand::Field(e),
                        b: zero(),
                    });
                    v.push(Instr::EnAnd { f: flag });
                }
                // depth: 1/z is linear in screen space; z = 1 / (1/z)
                v.push(lin(z));
                v.push(Instr::Cvt {
                    d: f,
                    a: Operand::Field(z),
                    mode: pfman_sim::CvtMode::Round,
                });
                v.push(Instr::Bin {
                    op: pfman_sim::BinOp::Div,
                    d: f,
                    a: Operand::Imm(Imm::real(1.0)),
                    b: Operand::Field(f),
                });
                v.extend(depth_test.iter().cloned());
                // the context, perspective-correct: (value/z) linear, times z
                for _ in 0..CONTEXT_SINGLES {
                    v.push(lin(num));
                    v.push(Instr::Cvt {
                        d: wf,
                        a: Operand::Field(num),
                        mode: pfman_sim::CvtMode::Round,
                    });
                    v.push(Instr::Bin {
                        op: pfman_sim::BinOp::Mul,
                        d: wf,
                        a: Operand::Field(wf),
                        b: Operand::Field(f),
                    });
                }
                v.push(Instr::EnAll);
            }
        }
    }
    v
}

/// Singles of the context the rasterizer writes: P, N, I (3 each), s, t, Cs, Os.
const CONTEXT_SINGLES: usize = 17;
