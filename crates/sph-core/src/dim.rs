//! Compile-time checks, constants and small-matrix helpers that depend on the dimension `D`.

use crate::{Matrix, Real};

/// Fails to compile (in a const context) for any `D` outside 1, 2, 3.
///
/// Call it at the top of every function that is generic over `D` and relies on a
/// per-dimension constant: the check costs nothing at run time.
#[inline(always)]
pub const fn assert_supported_dim<const D: usize>() {
    const {
        assert!(D >= 1 && D <= 3, "sph supports dimensions 1, 2 and 3 only");
    }
}

/// Volume of the unit ball in `D` dimensions: 2, pi, 4 pi / 3.
pub const fn unit_ball_volume<const D: usize>() -> f64 {
    assert_supported_dim::<D>();
    match D {
        1 => 2.0,
        2 => std::f64::consts::PI,
        _ => 4.0 * std::f64::consts::PI / 3.0,
    }
}

/// The determinant of a `D x D` matrix, written out for D = 1, 2, 3 so that code generic
/// over `D` needs no nalgebra dimension bounds.
#[inline]
pub fn determinant<R: Real, const D: usize>(m: &Matrix<R, D>) -> R {
    assert_supported_dim::<D>();
    match D {
        1 => m[(0, 0)],
        2 => m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)],
        _ => {
            m[(0, 0)] * (m[(1, 1)] * m[(2, 2)] - m[(1, 2)] * m[(2, 1)])
                - m[(0, 1)] * (m[(1, 0)] * m[(2, 2)] - m[(1, 2)] * m[(2, 0)])
                + m[(0, 2)] * (m[(1, 0)] * m[(2, 1)] - m[(1, 1)] * m[(2, 0)])
        }
    }
}

/// The inverse of a `D x D` matrix by the adjugate, or `None` when the determinant is
/// zero or the result is not finite.
///
/// Written out for D = 1, 2, 3 (the kernel-gradient correction matrices and MLS moment
/// matrices of SPH are this small), so no caller spells nalgebra's inversion bounds.
#[inline]
pub fn try_inverse<R: Real, const D: usize>(m: &Matrix<R, D>) -> Option<Matrix<R, D>> {
    assert_supported_dim::<D>();
    let det = determinant(m);
    if det == R::zero() || !det.finite() {
        return None;
    }
    let inv_det = R::one() / det;
    let mut out = Matrix::<R, D>::zeros();
    match D {
        1 => out[(0, 0)] = inv_det,
        2 => {
            out[(0, 0)] = m[(1, 1)] * inv_det;
            out[(0, 1)] = -m[(0, 1)] * inv_det;
            out[(1, 0)] = -m[(1, 0)] * inv_det;
            out[(1, 1)] = m[(0, 0)] * inv_det;
        }
        _ => {
            // Cofactor C_ab with cyclic indices, transposed into the adjugate.
            for a in 0..3 {
                for b in 0..3 {
                    let (a1, a2) = ((a + 1) % 3, (a + 2) % 3);
                    let (b1, b2) = ((b + 1) % 3, (b + 2) % 3);
                    let cof = m[(a1, b1)] * m[(a2, b2)] - m[(a1, b2)] * m[(a2, b1)];
                    out[(b, a)] = cof * inv_det;
                }
            }
        }
    }
    out.iter().all(|v| v.finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_times_matrix_is_identity() {
        let m3 = Matrix::<f64, 3>::new(2.0, 0.3, -0.1, 0.4, 1.5, 0.2, -0.7, 0.1, 0.9);
        let i3 = try_inverse(&m3).expect("regular") * m3;
        assert!((i3 - Matrix::<f64, 3>::identity()).norm() < 1e-14, "{i3}");
        assert!((determinant(&m3) - m3.determinant()).abs() < 1e-14);
        let m2 = Matrix::<f64, 2>::new(0.5, -1.25, 2.0, 3.0);
        let i2 = try_inverse(&m2).expect("regular") * m2;
        assert!((i2 - Matrix::<f64, 2>::identity()).norm() < 1e-15, "{i2}");
        let m1 = Matrix::<f64, 1>::new(4.0);
        assert_eq!(try_inverse(&m1), Some(Matrix::<f64, 1>::new(0.25)));
    }

    #[test]
    fn singular_matrices_have_no_inverse() {
        let s = Matrix::<f64, 2>::new(1.0, 2.0, 2.0, 4.0);
        assert_eq!(try_inverse(&s), None);
        let n = Matrix::<f64, 3>::from_element(f64::NAN);
        assert_eq!(try_inverse(&n), None);
    }
}
