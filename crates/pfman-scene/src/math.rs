//! 4×4 matrices for the scene's transforms.
//!
//! Convention: column vectors. `m[row][col]`, a point `p` maps to `M·p`, the
//! translation sits in the last column. RenderMan writes matrices for row vectors
//! (`p·M`, translation in the last row), so a `ConcatTransform` array is the
//! transpose of the [`Matrix`] it becomes ([`Matrix::from_renderman`]).
//! RenderMan's "premultiply onto the current transform" is, in this convention,
//! `ctm = ctm · M`: the newest transform acts on the object first.

/// A 4×4 matrix, column-vector convention (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Matrix {
    pub m: [[f64; 4]; 4],
}

impl Default for Matrix {
    fn default() -> Self {
        Matrix::IDENTITY
    }
}

impl Matrix {
    pub const IDENTITY: Matrix = Matrix {
        m: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
    };

    pub fn translate(d: [f64; 3]) -> Matrix {
        let mut r = Matrix::IDENTITY;
        r.m[0][3] = d[0];
        r.m[1][3] = d[1];
        r.m[2][3] = d[2];
        r
    }

    pub fn scale(s: [f64; 3]) -> Matrix {
        let mut r = Matrix::IDENTITY;
        r.m[0][0] = s[0];
        r.m[1][1] = s[1];
        r.m[2][2] = s[2];
        r
    }

    /// A rotation by `degrees` about `axis` (which need not be unit length; `None`
    /// when it is zero or not finite). `rotate(90, [0,0,1])` maps +x to +y, as
    /// RenderMan's `Rotate 90 0 0 1` does.
    pub fn rotate(degrees: f64, axis: [f64; 3]) -> Option<Matrix> {
        let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let [x, y, z] = [axis[0] / len, axis[1] / len, axis[2] / len];
        let (s, c) = degrees.to_radians().sin_cos();
        let t = 1.0 - c;
        Some(Matrix {
            m: [
                [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0],
                [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0],
                [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
        })
    }

    /// The matrix RenderMan writes as 16 numbers, row by row, for row vectors
    /// (`ConcatTransform [a0 … a15]`, translation in `a12 a13 a14`).
    pub fn from_renderman(a: [f64; 16]) -> Matrix {
        let mut r = Matrix::IDENTITY;
        for (row, line) in r.m.iter_mut().enumerate() {
            for (col, v) in line.iter_mut().enumerate() {
                *v = a[col * 4 + row];
            }
        }
        r
    }

    /// `self · other`: `other` applies first.
    pub fn mul(&self, other: &Matrix) -> Matrix {
        let mut r = [[0.0; 4]; 4];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = (0..4).map(|k| self.m[i][k] * other.m[k][j]).sum();
            }
        }
        Matrix { m: r }
    }

    pub fn transpose(&self) -> Matrix {
        let mut r = Matrix::IDENTITY;
        for i in 0..4 {
            for j in 0..4 {
                r.m[i][j] = self.m[j][i];
            }
        }
        r
    }

    /// The inverse, or `None` when the matrix is singular (or not finite).
    pub fn inverse(&self) -> Option<Matrix> {
        // Gauss-Jordan elimination with partial pivoting.
        let mut a = self.m;
        let mut inv = Matrix::IDENTITY.m;
        for col in 0..4 {
            let pivot = (col..4).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
            let p = a[pivot][col];
            if !(p.abs() > 1e-300 && p.is_finite()) {
                return None;
            }
            a.swap(col, pivot);
            inv.swap(col, pivot);
            for j in 0..4 {
                a[col][j] /= p;
                inv[col][j] /= p;
            }
            for i in 0..4 {
                if i != col {
                    let f = a[i][col];
                    for j in 0..4 {
                        a[i][j] -= f * a[col][j];
                        inv[i][j] -= f * inv[col][j];
                    }
                }
            }
        }
        let r = Matrix { m: inv };
        r.m.iter().flatten().all(|v| v.is_finite()).then_some(r)
    }

    /// `M·(p, 1)`, divided by `w` when `w` is neither 0 nor 1.
    pub fn transform_point(&self, p: [f64; 3]) -> [f64; 3] {
        let h = |i: usize| {
            self.m[i][0] * p[0] + self.m[i][1] * p[1] + self.m[i][2] * p[2] + self.m[i][3]
        };
        let w = h(3);
        let (x, y, z) = (h(0), h(1), h(2));
        if w != 0.0 && w != 1.0 {
            [x / w, y / w, z / w]
        } else {
            [x, y, z]
        }
    }

    /// `M·(v, 0)`: a direction, unaffected by translation.
    pub fn transform_vector(&self, v: [f64; 3]) -> [f64; 3] {
        let h = |i: usize| self.m[i][0] * v[0] + self.m[i][1] * v[1] + self.m[i][2] * v[2];
        [h(0), h(1), h(2)]
    }

    /// A normal: by the inverse transpose (`None` when the matrix is singular).
    pub fn transform_normal(&self, n: [f64; 3]) -> Option<[f64; 3]> {
        Some(self.inverse()?.transpose().transform_vector(n))
    }

    /// Whether every entry is within `eps` of `other`'s.
    pub fn approx_eq(&self, other: &Matrix, eps: f64) -> bool {
        self.m
            .iter()
            .flatten()
            .zip(other.m.iter().flatten())
            .all(|(a, b)| (a - b).abs() <= eps)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn rotation_follows_renderman() {
        let r = Matrix::rotate(90.0, [0.0, 0.0, 1.0]).unwrap();
        assert!(close(r.transform_point([1.0, 0.0, 0.0]), [0.0, 1.0, 0.0]));
        let r = Matrix::rotate(90.0, [1.0, 0.0, 0.0]).unwrap();
        assert!(close(r.transform_point([0.0, 1.0, 0.0]), [0.0, 0.0, 1.0]));
        let r = Matrix::rotate(90.0, [0.0, 2.0, 0.0]).unwrap();
        assert!(close(r.transform_point([0.0, 0.0, 1.0]), [1.0, 0.0, 0.0]));
        assert!(Matrix::rotate(10.0, [0.0, 0.0, 0.0]).is_none());
    }

    #[test]
    fn renderman_arrays_are_transposed() {
        let mut a = [0.0; 16];
        for i in [0, 5, 10, 15] {
            a[i] = 1.0;
        }
        a[12] = 1.0;
        a[13] = 2.0;
        a[14] = 3.0;
        assert_eq!(
            Matrix::from_renderman(a),
            Matrix::translate([1.0, 2.0, 3.0])
        );
    }

    #[test]
    fn inverse_and_normals() {
        let m = Matrix::translate([1.0, 2.0, 3.0])
            .mul(&Matrix::rotate(30.0, [1.0, 1.0, 0.0]).unwrap())
            .mul(&Matrix::scale([2.0, 3.0, 4.0]));
        let inv = m.inverse().unwrap();
        assert!(m.mul(&inv).approx_eq(&Matrix::IDENTITY, 1e-12));
        assert!(Matrix::scale([1.0, 0.0, 1.0]).inverse().is_none());
        // A normal stays perpendicular to a transformed tangent.
        let s = Matrix::scale([2.0, 1.0, 1.0]);
        let n = s.transform_normal([1.0, 1.0, 0.0]).unwrap();
        let t = s.transform_vector([1.0, -1.0, 0.0]);
        assert!((n[0] * t[0] + n[1] * t[1] + n[2] * t[2]).abs() < 1e-12);
    }
}
