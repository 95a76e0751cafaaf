//! Small fixed-size vector and matrix helpers on `[f64; 3]` and row-major `[[f64; 3]; 3]`,
//! the one small-math type of the workspace (the stylizer and the upsampler use these too).
//!
//! Plain functions rather than a vector type keep the storage (`Vec<[f64; 3]>`) and the arithmetic
//! the same thing, with no conversions in hot loops.

use std::ops::{Add, Mul, Sub};

/// A 3-vector.
pub type Vec3 = [f64; 3];

/// `a + b`.
#[inline]
pub fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `a - b`.
#[inline]
pub fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `s * a`.
#[inline]
pub fn scale(a: Vec3, s: f64) -> Vec3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

/// Dot product.
#[inline]
pub fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product `a x b`.
#[inline]
pub fn cross(a: Vec3, b: Vec3) -> Vec3 {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// A symmetric 3x3 matrix `A` through its adjugate: the cofactors `C` (symmetric too) and
/// `det A = a00 c00 + a01 c01 + a02 c02`, so `A x = b` is `x = C b / det` with one division,
/// and Sylvester's leading minors (`a00`, `c22`, `det`) come for free. The decimator's
/// quadric minimiser and the rotation fit's Newton step both solve such systems.
///
/// Generic over the number type so that the decimator's four-lane plans (`T = f64x4`) share
/// these expressions with the scalar ones, and so their bits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymAdjugate<T = f64> {
    /// `[c00, c01, c02, c11, c12, c22]`.
    pub c: [T; 6],
    /// `det A`.
    pub det: T,
}

impl<T: Copy + Add<Output = T> + Sub<Output = T> + Mul<Output = T>> SymAdjugate<T> {
    /// Of the matrix with upper triangle `[a00, a01, a02, a11, a12, a22]`.
    #[inline]
    pub fn of([a00, a01, a02, a11, a12, a22]: [T; 6]) -> Self {
        let c00 = a11 * a22 - a12 * a12;
        let c01 = a02 * a12 - a01 * a22;
        let c02 = a01 * a12 - a02 * a11;
        let c11 = a00 * a22 - a02 * a02;
        let c12 = a01 * a02 - a00 * a12;
        let c22 = a00 * a11 - a01 * a01;
        Self { c: [c00, c01, c02, c11, c12, c22], det: a00 * c00 + a01 * c01 + a02 * c02 }
    }

    /// `C b inv`: [`SymAdjugate::solve`] with `inv = 1 / det` given.
    #[inline]
    pub fn solve_scaled(&self, b: [T; 3], inv: T) -> [T; 3] {
        let [c00, c01, c02, c11, c12, c22] = self.c;
        [
            (c00 * b[0] + c01 * b[1] + c02 * b[2]) * inv,
            (c01 * b[0] + c11 * b[1] + c12 * b[2]) * inv,
            (c02 * b[0] + c12 * b[1] + c22 * b[2]) * inv,
        ]
    }
}

impl SymAdjugate {
    /// `A^-1 b = C b / det`.
    #[inline]
    pub fn solve(&self, b: Vec3) -> Vec3 {
        self.solve_scaled(b, 1.0 / self.det)
    }
}

/// Euclidean norm.
#[inline]
pub fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

/// `a / |a|`, or `None` for a zero (or non-finite) vector.
#[inline]
pub fn normalized(a: Vec3) -> Option<Vec3> {
    let n = norm(a);
    (n > 0.0 && n.is_finite()).then(|| scale(a, 1.0 / n))
}

/// A row-major 3x3 matrix, `m[row][col]`.
pub type Mat3 = [[f64; 3]; 3];

/// `tr(R S)`.
#[inline]
pub fn trace_product(r: &Mat3, s: &Mat3) -> f64 {
    let mut t = 0.0;
    for i in 0..3 {
        for k in 0..3 {
            t += r[i][k] * s[k][i];
        }
    }
    t
}

// The products below are written out entry by entry: as `[0, 1, 2].map(..)` closures they
// compiled to out-of-line `array::try_map` calls in the stylizer's hot loop (14% of its
// profile on bumpy.obj), since rustc declined to inline them there.

/// `R v`.
#[inline]
pub fn mul_vec(r: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [dot(r[0], v), dot(r[1], v), dot(r[2], v)]
}

/// `R^T v`.
#[inline]
pub fn mul_transpose_vec(r: &Mat3, v: [f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

/// `A B`.
#[inline]
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let row = |r: &[f64; 3]| {
        [
            r[0] * b[0][0] + r[1] * b[1][0] + r[2] * b[2][0],
            r[0] * b[0][1] + r[1] * b[1][1] + r[2] * b[2][1],
            r[0] * b[0][2] + r[1] * b[1][2] + r[2] * b[2][2],
        ]
    };
    [row(&a[0]), row(&a[1]), row(&a[2])]
}

/// `A^T`.
#[inline]
pub fn transpose(a: &Mat3) -> Mat3 {
    [[a[0][0], a[1][0], a[2][0]], [a[0][1], a[1][1], a[2][1]], [a[0][2], a[1][2], a[2][2]]]
}

/// Determinant.
#[inline]
pub fn det(a: &Mat3) -> f64 {
    a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
}
