//! The one list of this crate's kernels.
//!
//! Each kernel is declared once, in the [`kernel_registry!`] call at the end of this file:
//! its type, its case-file name and the lattice consistency it is claimed to keep. From that
//! line come [`KernelKind`] (the case file's `kernel.kind`, deserialised by serde),
//! [`KernelKind::ALL`], the dispatch from a value to the type ([`KernelKind::visit`]), and
//! the claims the property suites check every registered kernel against
//! ([`KernelKind::lattice_tolerance`]). A kernel added there is selectable from a case file,
//! built by the `sph` command and covered by the suites without another edit.

use serde::{Deserialize, Serialize};
use sph_core::{Kernel, Real};

use crate::{CubicSpline, QuinticSpline, TruncatedGaussian, WendlandC2, WendlandC4, WendlandC6};

/// The largest lattice errors a kernel is claimed to keep for `1 <= h/dx <= 2`, anywhere in
/// a lattice cell, in 1, 2 and 3 dimensions (f64):
///
/// ```text
/// |sum_j V_j W_ij - 1| <= shepard,      |sum_j V_j (x_j - x_i) (x) grad_i W_ij + I| <= gradient
/// ```
///
/// The values are about 1.25 times the maxima of a sweep (`h/dx` in steps of 0.01, `6^D`
/// offsets per cell); Wendland kernels need `h/dx >= 1.5` for sub-percent consistency
/// (Dehnen & Aly 2012).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeTolerance {
    /// Bound on the Shepard (partition of unity) error.
    pub shepard: f64,
    /// Bound on the gradient-consistency error (largest entry of the matrix).
    pub gradient: f64,
}

/// A kernel of the registry: normalised in 1, 2 and 3 dimensions for both precisions, with
/// its [`KernelKind`].
pub trait RegisteredKernel:
    Kernel<f32, 1> + Kernel<f32, 2> + Kernel<f32, 3> + Kernel<f64, 1> + Kernel<f64, 2> + Kernel<f64, 3>
{
    /// The registry entry of this kernel.
    const KIND: KernelKind;
}

/// Code generic over the kernel, run with the type a [`KernelKind`] names
/// ([`KernelKind::visit`]): the one `match` from a case file's kernel to a monomorphised
/// solver.
pub trait KernelVisitor<R: Real, const D: usize> {
    /// What the visit returns.
    type Output;
    /// Runs with kernel type `K`.
    fn visit<K: Kernel<R, D> + RegisteredKernel>(self) -> Self::Output;
}

/// Declares the registry: one line per kernel, `Type => "case_name", shepard S, gradient G;`
/// with its doc comment. Generates [`KernelKind`] and its methods, and [`RegisteredKernel`]
/// for each type.
macro_rules! kernel_registry {
    ($($(#[doc = $doc:literal])* $kernel:ident => $name:literal, shepard $shepard:expr, gradient $gradient:expr;)+) => {
        /// The kernels of `sph-kernels`, as a case file names them (`kernel.kind`).
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        pub enum KernelKind {
            $(
                $(#[doc = $doc])*
                #[serde(rename = $name)]
                $kernel,
            )+
        }

        impl KernelKind {
            /// Every registered kernel, in declaration order.
            pub const ALL: &'static [KernelKind] = &[$(KernelKind::$kernel),+];

            /// The case-file name (`kernel.kind = "..."`).
            pub fn name(self) -> &'static str {
                match self {
                    $(KernelKind::$kernel => $name,)+
                }
            }

            /// The support radius in units of `h` ([`Kernel::SUPPORT`]).
            pub fn support(self) -> f64 {
                match self {
                    $(KernelKind::$kernel => <$kernel as Kernel<f64, 3>>::SUPPORT,)+
                }
            }

            /// The lattice errors the kernel is claimed to keep (checked by the property
            /// suite `check_kernel` of `sph-tests`).
            pub fn lattice_tolerance(self) -> LatticeTolerance {
                match self {
                    $(KernelKind::$kernel => LatticeTolerance {
                        shepard: $shepard,
                        gradient: $gradient,
                    },)+
                }
            }

            /// Runs `visitor` with the kernel type this value names.
            pub fn visit<R: Real, const D: usize, V: KernelVisitor<R, D>>(
                self,
                visitor: V,
            ) -> V::Output {
                match self {
                    $(KernelKind::$kernel => visitor.visit::<$kernel>(),)+
                }
            }
        }

        $(
            impl RegisteredKernel for $kernel {
                const KIND: KernelKind = KernelKind::$kernel;
            }
        )+
    };
}

/// Wendland C2, the kernel a case gets when it names none.
impl Default for KernelKind {
    fn default() -> Self {
        KernelKind::WendlandC2
    }
}

// Measured maxima of the sweep behind the tolerances (Shepard | gradient): M4 6.1e-3 |
// 3.5e-2, M6 2.1e-4 | 1.6e-3, C2 3.8e-2 | 1.4e-1, C4 6.7e-2 | 2.1e-1, C6 1.7e-1 | 5.3e-1,
// Gaussian 4.7e-4 | 1.4e-3.
kernel_registry! {
    /// Cubic spline M4 (Monaghan & Lattanzio 1985).
    CubicSpline => "cubic_spline", shepard 7.5e-3, gradient 4.5e-2;
    /// Quintic spline M6 (Morris 1996).
    QuinticSpline => "quintic_spline", shepard 3e-4, gradient 2e-3;
    /// Wendland C2 (Wendland 1995), the default.
    WendlandC2 => "wendland_c2", shepard 4.5e-2, gradient 0.17;
    /// Wendland C4 (Wendland 1995).
    WendlandC4 => "wendland_c4", shepard 8e-2, gradient 0.25;
    /// Wendland C6 (Wendland 1995).
    WendlandC6 => "wendland_c6", shepard 0.2, gradient 0.65;
    /// Gaussian truncated at 3h (Gingold & Monaghan 1977), renormalised to its support.
    TruncatedGaussian => "truncated_gaussian", shepard 6e-4, gradient 1.7e-3;
}
