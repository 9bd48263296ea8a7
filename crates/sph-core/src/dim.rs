//! Compile-time checks and constants that depend on the spatial dimension `D`.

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
