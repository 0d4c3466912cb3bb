//! Lights decided on the host: a light whose `illuminate` cone (uniform
//! position, axis and angle, [`pfman_codegen::LightCone`]) cannot reach any
//! point a region's pixels can see of a primitive is not emitted into that
//! instance's stream for the region. Each distinct outcome (the set of lights
//! left out) is one stream, emitted once and run by every region with that
//! outcome; `--stats` says which light was left out where, and why.

use pfman_codegen::LightCone;

use crate::raster;

/// Why a light was not emitted for a region.
pub const CONE_MISSES: &str = "cone misses the region";

/// The slack of the decision, in the cosine of the angle: the array computes
/// the cone test in binary32 (a few roundings, ~10⁻⁶), so a light is left out
/// only when every point of the region is this much farther out of its cone.
const COS_MARGIN: f64 = 1e-4;

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Whether `cone` reaches no point of the eye-space box `[lo, hi]`: the box's
/// bounding sphere (center `c`, radius `r`) seen from the cone's apex spans
/// `asin(r / |c − from|)` around the direction to `c`; when even its nearest
/// edge is outside the cone (with [`COS_MARGIN`] to spare), so is every point.
pub fn cone_misses(cone: &LightCone, b: [[f64; 3]; 2]) -> bool {
    let [lo, hi] = b;
    let c = [0, 1, 2].map(|k| (lo[k] + hi[k]) / 2.0);
    let r = dot(sub(hi, lo), sub(hi, lo)).sqrt() / 2.0;
    let v = sub(c, cone.from);
    let d = dot(v, v).sqrt();
    let a = dot(cone.axis, cone.axis).sqrt();
    let finite = [d, r, a, cone.angle].iter().all(|x| x.is_finite());
    if !finite || a == 0.0 || d <= r || cone.angle >= std::f64::consts::PI {
        return false;
    }
    let phi = (dot(v, cone.axis) / (d * a)).clamp(-1.0, 1.0).acos();
    let gap = phi - (r / d).min(1.0).asin();
    gap > cone.angle && gap.cos() < cone.angle.cos() - COS_MARGIN
}

/// How often a region is split in four when its box is too coarse to decide:
/// at most 4³ = 64 boxes per region, light and primitive, each from four
/// ray–plane intersections (or a frustum piece) on the host.
const SPLITS: u32 = 3;

/// Whether `cone` reaches nothing prepared primitive `p` shows in the pixels
/// `b`: the box of what they see misses it, or, split in four (up to
/// [`SPLITS`] times), every part's box does. A part through which none of the
/// primitive is visible ([`raster::region_box`] gives no box) holds nothing to
/// light; the whole region without a box is left undecided.
pub(crate) fn misses_region(
    cone: &LightCone,
    cam: &pfman_scene::Camera,
    p: &raster::Prepared,
    b: [u32; 4],
    depth: u32,
) -> bool {
    let Some(bx) = raster::region_box(cam, p, b) else {
        return depth > 0;
    };
    if cone_misses(cone, bx) {
        return true;
    }
    let [x0, y0, x1, y1] = b;
    if depth >= SPLITS || x1 - x0 < 2 || y1 - y0 < 2 {
        return false;
    }
    let (xm, ym) = (x0 + (x1 - x0) / 2, y0 + (y1 - y0) / 2);
    [
        [x0, y0, xm, ym],
        [xm, y0, x1, ym],
        [x0, ym, xm, y1],
        [xm, ym, x1, y1],
    ]
    .into_iter()
    .all(|q| misses_region(cone, cam, p, q, depth + 1))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spot(axis: [f64; 3], deg: f64) -> LightCone {
        LightCone {
            light: 0,
            from: [0.0, 0.0, 0.0],
            axis,
            angle: deg.to_radians(),
        }
    }

    #[test]
    fn a_box_in_front_of_the_cone_is_reached_one_behind_is_not() {
        let ahead = [[-0.1, -0.1, 4.9], [0.1, 0.1, 5.1]];
        assert!(!cone_misses(&spot([0.0, 0.0, 1.0], 10.0), ahead));
        assert!(cone_misses(&spot([0.0, 0.0, -1.0], 10.0), ahead));
        // to the side: 45° off the axis, the box spans ~2.3°
        let side = [[4.9, -0.1, 4.9], [5.1, 0.1, 5.1]];
        assert!(cone_misses(&spot([0.0, 0.0, 1.0], 40.0), side));
        assert!(!cone_misses(&spot([0.0, 0.0, 1.0], 44.0), side));
        // a box around the apex, a wide cone, a degenerate axis: never decided
        let around = [[-1.0; 3], [1.0; 3]];
        assert!(!cone_misses(&spot([0.0, 0.0, 1.0], 1.0), around));
        assert!(!cone_misses(&spot([0.0, 0.0, -1.0], 180.0), ahead));
        assert!(!cone_misses(&spot([0.0, 0.0, 0.0], 10.0), ahead));
        let nan = [[f64::NAN; 3], [1.0; 3]];
        assert!(!cone_misses(&spot([0.0, 0.0, 1.0], 10.0), nan));
    }
}
