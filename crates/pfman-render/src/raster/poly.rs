//! The host's algebra of the rasterizer's expressions: linear and quadratic
//! polynomials in screen position (the coefficients the `lin` and `quad`
//! evaluators take), their sums, products and scalings.

use pfman_scene::Matrix;

/// A linear expression in screen position: `[c, a, b]` for `c + a·x + b·y`.
pub(super) type Lin = [f64; 3];
/// A quadratic one, in the order of `quad`'s coefficients:
/// `[a, b, c, d, e, f]` for `a·x² + b·x·y + c·y² + d·x + e·y + f`.
pub(super) type Quad = [f64; 6];

pub(super) fn lmul(p: Lin, q: Lin) -> Quad {
    [
        p[1] * q[1],
        p[1] * q[2] + p[2] * q[1],
        p[2] * q[2],
        p[0] * q[1] + p[1] * q[0],
        p[0] * q[2] + p[2] * q[0],
        p[0] * q[0],
    ]
}
pub(super) fn qadd(p: Quad, q: Quad) -> Quad {
    std::array::from_fn(|i| p[i] + q[i])
}
pub(super) fn qscale(p: Quad, k: f64) -> Quad {
    p.map(|x| x * k)
}
pub(super) fn lscale(p: Lin, k: f64) -> Lin {
    p.map(|x| x * k)
}
pub(super) fn ladd(p: Lin, q: Lin) -> Lin {
    [p[0] + q[0], p[1] + q[1], p[2] + q[2]]
}
pub(super) fn is_const_l(p: &Lin) -> bool {
    p[1] == 0.0 && p[2] == 0.0
}
pub(super) fn is_const_q(p: &Quad) -> bool {
    p[..5].iter().all(|&x| x == 0.0)
}
/// `Σ_k p_k · q_k` of two linear 3-vectors.
pub(super) fn ldot(p: &[Lin; 3], q: &[Lin; 3]) -> Quad {
    (0..3).fold([0.0; 6], |acc, k| qadd(acc, lmul(p[k], q[k])))
}
/// A 3×3 matrix (rows of the linear part of `m`) times a linear 3-vector.
pub(super) fn mlin(m: &Matrix, v: &[Lin; 3]) -> [Lin; 3] {
    std::array::from_fn(|r| (0..3).fold([0.0; 3], |acc, k| ladd(acc, lscale(v[k], m.m[r][k]))))
}
/// The cross product of two linear 3-vectors, quadratic.
pub(super) fn lcross(p: &[Lin; 3], q: &[Lin; 3]) -> [Quad; 3] {
    let sub = |a: Quad, b: Quad| qadd(a, qscale(b, -1.0));
    [
        sub(lmul(p[1], q[2]), lmul(p[2], q[1])),
        sub(lmul(p[2], q[0]), lmul(p[0], q[2])),
        sub(lmul(p[0], q[1]), lmul(p[1], q[0])),
    ]
}
/// A quadratic without its second-order terms as the linear expression it is.
pub(super) fn q_as_lin(q: Quad) -> Option<Lin> {
    (q[0] == 0.0 && q[1] == 0.0 && q[2] == 0.0).then_some([q[5], q[3], q[4]])
}
