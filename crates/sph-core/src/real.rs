use std::fmt::{Debug, Display};

use nalgebra::RealField;

use crate::lane::{F32Lanes, F64Lanes, Isa, Lane, Terms};

/// The floating-point scalar of a simulation: implemented for `f32` and `f64` only.
///
/// On top of nalgebra's [`RealField`] it adds the conversions SPH code needs in every
/// formula: [`Real::of`] for literals and [`Real::to_f64`] for reporting and error values.
pub trait Real:
    RealField
    + Copy
    + Default
    + Debug
    + Display
    + Send
    + Sync
    + PartialOrd
    + Lane<Self>
    + Terms<Mask = bool, Scalar = Self>
    + sealed::Sealed
    + 'static
{
    /// One vector of this type on instruction set `I` ([`crate::lane`]).
    type Lanes<I: Isa>: Lane<Self>;

    /// Machine epsilon of the type.
    const EPSILON: Self;

    /// Converts an `f64` literal or parameter (rounding to nearest for `f32`).
    fn of(value: f64) -> Self;

    /// Widens to `f64` (exact for both types).
    fn to_f64(self) -> f64;

    /// Whether the value is neither infinite nor NaN.
    fn finite(self) -> bool;

    /// The raw bits widened to `u64`, for bit-identity checks across runs and threads.
    fn bits(self) -> u64;
}

mod sealed {
    pub trait Sealed {}
    impl Sealed for f32 {}
    impl Sealed for f64 {}
}

impl Real for f32 {
    type Lanes<I: Isa> = F32Lanes<I>;
    const EPSILON: Self = f32::EPSILON;

    #[inline(always)]
    fn of(value: f64) -> Self {
        value as f32
    }

    #[inline(always)]
    fn to_f64(self) -> f64 {
        f64::from(self)
    }

    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }

    #[inline(always)]
    fn bits(self) -> u64 {
        u64::from(self.to_bits())
    }
}

impl Real for f64 {
    type Lanes<I: Isa> = F64Lanes<I>;
    const EPSILON: Self = f64::EPSILON;

    #[inline(always)]
    fn of(value: f64) -> Self {
        value
    }

    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }

    #[inline(always)]
    fn finite(self) -> bool {
        self.is_finite()
    }

    #[inline(always)]
    fn bits(self) -> u64 {
        self.to_bits()
    }
}

#[cfg(test)]
mod tests {
    use super::Real;

    #[test]
    fn conversions_round_trip() {
        assert_eq!(f32::of(0.5).to_f64(), 0.5);
        assert_eq!(f64::of(0.1).to_f64(), 0.1);
        assert!(!f64::of(f64::NAN).finite());
        assert_eq!(1.0_f32.bits(), u64::from(1.0_f32.to_bits()));
    }
}
