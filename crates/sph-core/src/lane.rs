//! The number types pair equations are written over: one real (the reference) or a
//! vector of lanes (explicit SIMD through `pulp`).
//!
//! A pair equation ([`crate::equation::PairEquation`]) is written once over `L: Lane<R>`;
//! the evaluator runs it with `L = R` (one pair at a time: the reference) and with `L` a
//! vector of lanes ([`vector_lanes`]): on x86-64 with AVX-512 one 512-bit register (eight
//! `f64`, sixteen `f32`); with AVX2 eight lanes of either (`f64` in two 256-bit registers:
//! sixteen `f32` in two registers made the cluster lanes slower than eight in one); an
//! array of eight scalars on any other CPU ([`on_widest_lanes`] chooses at run time). Every
//! path does the same IEEE operations in the same order: there are no fused multiply-adds
//! (Rust never contracts `a * b + c`, and the lane types offer none), no reassociation, no
//! approximate reciprocals, so a lane holds the bits the scalar reference computes.

// Lane loops index several arrays by the same lane or axis.
#![allow(clippy::needless_range_loop)]

use std::fmt::Debug;
use std::marker::PhantomData;
use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

use pulp::Simd;

use crate::Real;

/// The most lanes a vector holds (sixteen `f32` on AVX-512).
pub const MAX_LANES: usize = 16;

/// A true/false value per lane (`bool` for one real).
pub trait LaneMask:
    Copy + Debug + Send + Sync + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self>
{
}

impl LaneMask for bool {}

/// A sum (or a tuple or array of sums) that an equation accumulates over pairs, lane by
/// lane. Implemented for the lane types, arrays and tuples of them.
pub trait Terms: Copy + Debug + Send + Sync {
    /// The per-lane condition that [`Terms::add_where`] reads.
    type Mask: LaneMask;
    /// The same sums over one real.
    type Scalar: Copy + Debug + Send + Sync;
    /// All zero (`+0`).
    fn empty() -> Self;
    /// `self += term` in the lanes where `mask` holds, `self += +0` in the others (a select,
    /// not a product with the mask: an unused lane's term may be infinite or NaN).
    fn add_where(&mut self, mask: Self::Mask, term: Self);
    /// Lane `l`.
    fn lane(&self, l: usize) -> Self::Scalar;
}

/// A real or a vector of reals that pair equations compute with.
///
/// Arithmetic is IEEE and lane by lane; comparisons give a [`Terms::Mask`] and
/// [`Lane::select`] picks by it, so that an equation is written without branches.
pub trait Lane<R>:
    Terms<Scalar = R>
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// How many lanes: 1 for a real, [`vector_lanes`] for a vector.
    const WIDTH: usize;
    /// Every lane `x`.
    fn splat(x: R) -> Self;
    /// Lane `l` is `f(l)`, for `l < WIDTH`.
    fn from_fn<F: FnMut(usize) -> R>(f: F) -> Self;
    /// The correctly rounded square root.
    fn square_root(self) -> Self;
    /// `self < other`.
    fn less_than(self, other: Self) -> Self::Mask;
    /// `self <= other`.
    fn less_or_equal(self, other: Self) -> Self::Mask;
    /// `self > other`.
    fn greater_than(self, other: Self) -> Self::Mask;
    /// `self >= other`.
    fn greater_or_equal(self, other: Self) -> Self::Mask;
    /// `if_true` where `mask` holds, else `if_false`.
    fn select(mask: Self::Mask, if_true: Self, if_false: Self) -> Self;
    /// A mask with lane `l` set to `f(l)`.
    fn mask_from_fn<F: FnMut(usize) -> bool>(f: F) -> Self::Mask;
    /// Lane `l` is `a[l]` (`a` holds at least `WIDTH` values): a gather written as a loop
    /// into an array, then this, keeps closures out of the evaluator's loops.
    fn from_slice(a: &[R]) -> Self;
    /// A mask with lane `l` set to `a[l]`.
    fn mask_from_slice(a: &[bool]) -> Self::Mask;
    /// `f` applied lane by lane (for what has no vector form, such as `exp`).
    #[inline(always)]
    fn map<F: Fn(R) -> R>(self, f: F) -> Self {
        Self::from_fn(|l| f(self.lane(l)))
    }
    /// `self^n` for `n` = 1, 2, 3 by repeated multiplication, `x * x * x` (the same as
    /// `x * (x * x)`). In `f64` these are the bits of `powi(n)`; `f32`'s `powi(3)` can
    /// differ in the last bit, so the kernels use this form on every path.
    #[inline(always)]
    fn powi_small(self, n: usize) -> Self {
        match n {
            1 => self,
            2 => self * self,
            _ => self * self * self,
        }
    }
}

macro_rules! scalar_lane {
    ($t:ty) => {
        impl Terms for $t {
            type Mask = bool;
            type Scalar = $t;
            #[inline(always)]
            fn empty() -> Self {
                0.0
            }
            #[inline(always)]
            fn add_where(&mut self, mask: bool, term: Self) {
                *self += if mask { term } else { 0.0 };
            }
            #[inline(always)]
            fn lane(&self, _: usize) -> $t {
                *self
            }
        }

        impl Lane<$t> for $t {
            const WIDTH: usize = 1;
            #[inline(always)]
            fn splat(x: $t) -> Self {
                x
            }
            #[inline(always)]
            fn from_fn<F: FnMut(usize) -> $t>(mut f: F) -> Self {
                f(0)
            }
            #[inline(always)]
            fn square_root(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn less_than(self, other: Self) -> bool {
                self < other
            }
            #[inline(always)]
            fn less_or_equal(self, other: Self) -> bool {
                self <= other
            }
            #[inline(always)]
            fn greater_than(self, other: Self) -> bool {
                self > other
            }
            #[inline(always)]
            fn greater_or_equal(self, other: Self) -> bool {
                self >= other
            }
            #[inline(always)]
            fn select(mask: bool, if_true: Self, if_false: Self) -> Self {
                if mask { if_true } else { if_false }
            }
            #[inline(always)]
            fn mask_from_fn<F: FnMut(usize) -> bool>(mut f: F) -> bool {
                f(0)
            }
            #[inline(always)]
            fn from_slice(a: &[$t]) -> Self {
                a[0]
            }
            #[inline(always)]
            fn mask_from_slice(a: &[bool]) -> bool {
                a[0]
            }
        }
    };
}

scalar_lane!(f32);
scalar_lane!(f64);

impl<T: Terms, const N: usize> Terms for [T; N] {
    type Mask = T::Mask;
    type Scalar = [T::Scalar; N];
    #[inline(always)]
    fn empty() -> Self {
        [T::empty(); N]
    }
    #[inline(always)]
    fn add_where(&mut self, mask: Self::Mask, term: Self) {
        for (s, t) in self.iter_mut().zip(term) {
            s.add_where(mask, t);
        }
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        let mut a = [self[0].lane(l); N];
        for (k, x) in a.iter_mut().enumerate() {
            *x = self[k].lane(l);
        }
        a
    }
}

impl Terms for () {
    type Mask = bool;
    type Scalar = ();
    #[inline(always)]
    fn empty() -> Self {}
    #[inline(always)]
    fn add_where(&mut self, _: bool, _: Self) {}
    #[inline(always)]
    fn lane(&self, _: usize) -> Self::Scalar {}
}

/// No sums, for lanes `L` (an equation part that sums nothing).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoSums<L>(PhantomData<L>);

impl<L: Terms> Terms for NoSums<L> {
    type Mask = L::Mask;
    type Scalar = NoSums<L::Scalar>;
    #[inline(always)]
    fn empty() -> Self {
        NoSums(PhantomData)
    }
    #[inline(always)]
    fn add_where(&mut self, _: L::Mask, _: Self) {}
    #[inline(always)]
    fn lane(&self, _: usize) -> Self::Scalar {
        NoSums(PhantomData)
    }
}

impl<A: Terms, B: Terms<Mask = A::Mask>> Terms for (A, B) {
    type Mask = A::Mask;
    type Scalar = (A::Scalar, B::Scalar);
    #[inline(always)]
    fn empty() -> Self {
        (A::empty(), B::empty())
    }
    #[inline(always)]
    fn add_where(&mut self, mask: Self::Mask, term: Self) {
        self.0.add_where(mask, term.0);
        self.1.add_where(mask, term.1);
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        (self.0.lane(l), self.1.lane(l))
    }
}

impl<A: Terms, B: Terms<Mask = A::Mask>, C: Terms<Mask = A::Mask>> Terms for (A, B, C) {
    type Mask = A::Mask;
    type Scalar = (A::Scalar, B::Scalar, C::Scalar);
    #[inline(always)]
    fn empty() -> Self {
        (A::empty(), B::empty(), C::empty())
    }
    #[inline(always)]
    fn add_where(&mut self, mask: Self::Mask, term: Self) {
        self.0.add_where(mask, term.0);
        self.1.add_where(mask, term.1);
        self.2.add_where(mask, term.2);
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        (self.0.lane(l), self.1.lane(l), self.2.lane(l))
    }
}

impl<A: Terms, B: Terms<Mask = A::Mask>, C: Terms<Mask = A::Mask>, E: Terms<Mask = A::Mask>> Terms
    for (A, B, C, E)
{
    type Mask = A::Mask;
    type Scalar = (A::Scalar, B::Scalar, C::Scalar, E::Scalar);
    #[inline(always)]
    fn empty() -> Self {
        (A::empty(), B::empty(), C::empty(), E::empty())
    }
    #[inline(always)]
    fn add_where(&mut self, mask: Self::Mask, term: Self) {
        self.0.add_where(mask, term.0);
        self.1.add_where(mask, term.1);
        self.2.add_where(mask, term.2);
        self.3.add_where(mask, term.3);
    }
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        (
            self.0.lane(l),
            self.1.lane(l),
            self.2.lane(l),
            self.3.lane(l),
        )
    }
}

/// An instruction set the lanes run on. Sealed: its implementors are private, so a lane
/// vector exists only inside [`on_widest_lanes`], after the CPU was checked.
pub trait Isa: Copy + Debug + Send + Sync + 'static + isa::Sealed {
    /// The `pulp` token whose operations the `f64` lanes call.
    #[doc(hidden)]
    type Simd64: Simd;
    /// The `pulp` token whose operations the `f32` lanes call.
    #[doc(hidden)]
    type Simd32: Simd;
    /// The `f64` token.
    #[doc(hidden)]
    fn simd64() -> Self::Simd64;
    /// The `f32` token.
    #[doc(hidden)]
    fn simd32() -> Self::Simd32;
}

mod isa {
    use super::*;

    pub trait Sealed {}

    /// Plain scalar code on any CPU: 8 lanes of either type, as arrays.
    #[derive(Clone, Copy, Debug)]
    pub struct Baseline;
    impl Sealed for Baseline {}
    impl Isa for Baseline {
        type Simd64 = pulp::Scalar512b;
        type Simd32 = pulp::Scalar256b;
        #[inline(always)]
        fn simd64() -> pulp::Scalar512b {
            pulp::Scalar512b
        }
        #[inline(always)]
        fn simd32() -> pulp::Scalar256b {
            pulp::Scalar256b
        }
    }

    /// AVX2 (x86-64-v3): 8 lanes of either type, `f64` in two 256-bit registers.
    #[cfg(target_arch = "x86_64")]
    #[derive(Clone, Copy, Debug)]
    pub struct Avx2;
    #[cfg(target_arch = "x86_64")]
    impl Sealed for Avx2 {}
    #[cfg(target_arch = "x86_64")]
    impl Isa for Avx2 {
        type Simd64 = pulp::x86::V3_512b;
        type Simd32 = pulp::x86::V3;
        #[inline(always)]
        #[allow(unsafe_code)]
        fn simd64() -> pulp::x86::V3_512b {
            // SAFETY: `Avx2` is private to this module and only `on_widest_lanes` names
            // it, after `V3::try_new` found AVX2 on this CPU.
            pulp::x86::V3_512b(unsafe { pulp::x86::V3::new_unchecked() })
        }
        #[inline(always)]
        #[allow(unsafe_code)]
        fn simd32() -> pulp::x86::V3 {
            // SAFETY: as above.
            unsafe { pulp::x86::V3::new_unchecked() }
        }
    }

    /// AVX-512 (x86-64-v4): one 512-bit register, 8 `f64` or 16 `f32`.
    #[cfg(target_arch = "x86_64")]
    #[derive(Clone, Copy, Debug)]
    pub struct Avx512;
    #[cfg(target_arch = "x86_64")]
    impl Sealed for Avx512 {}
    #[cfg(target_arch = "x86_64")]
    impl Isa for Avx512 {
        type Simd64 = pulp::x86::V4;
        type Simd32 = pulp::x86::V4;
        #[inline(always)]
        #[allow(unsafe_code)]
        fn simd64() -> pulp::x86::V4 {
            // SAFETY: as for `Avx2`, after `V4::try_new` found AVX-512.
            unsafe { pulp::x86::V4::new_unchecked() }
        }
        #[inline(always)]
        #[allow(unsafe_code)]
        fn simd32() -> pulp::x86::V4 {
            // SAFETY: as above.
            unsafe { pulp::x86::V4::new_unchecked() }
        }
    }
}

macro_rules! vector_lane {
    ($name:ident, $mask:ident, $t:ty, $simd:ident, $token:ident, $lanes:ident, $vs:ident, $ms:ident,
     $add:ident, $sub:ident, $mul:ident, $div:ident, $sqrt:ident,
     $lt:ident, $le:ident, $gt:ident, $ge:ident, $select:ident,
     $and:ident, $or:ident, $not:ident, $splat:ident) => {
        /// One vector of lanes on instruction set `I` ([`Lane::WIDTH`] of them).
        #[derive(Clone, Copy, Debug)]
        #[repr(transparent)]
        pub struct $name<I: Isa>(<I::$simd as Simd>::$vs);

        /// The lane mask of
        #[doc = concat!("[`", stringify!($name), "`].")]
        #[derive(Clone, Copy, Debug)]
        #[repr(transparent)]
        pub struct $mask<I: Isa>(<I::$simd as Simd>::$ms);

        impl<I: Isa> BitAnd for $mask<I> {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                $mask(I::$token().$and(self.0, o.0))
            }
        }
        impl<I: Isa> BitOr for $mask<I> {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                $mask(I::$token().$or(self.0, o.0))
            }
        }
        impl<I: Isa> Not for $mask<I> {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                $mask(I::$token().$not(self.0))
            }
        }
        impl<I: Isa> LaneMask for $mask<I> {}

        impl<I: Isa> Add for $name<I> {
            type Output = Self;
            #[inline(always)]
            fn add(self, o: Self) -> Self {
                $name(I::$token().$add(self.0, o.0))
            }
        }
        impl<I: Isa> Sub for $name<I> {
            type Output = Self;
            #[inline(always)]
            fn sub(self, o: Self) -> Self {
                $name(I::$token().$sub(self.0, o.0))
            }
        }
        impl<I: Isa> Mul for $name<I> {
            type Output = Self;
            #[inline(always)]
            fn mul(self, o: Self) -> Self {
                $name(I::$token().$mul(self.0, o.0))
            }
        }
        impl<I: Isa> Div for $name<I> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                $name(I::$token().$div(self.0, o.0))
            }
        }
        impl<I: Isa> Neg for $name<I> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                // `0 - x` is not `-x` for x = 0; the sign bit flipped is.
                $name(I::$token().$sub(I::$token().$splat(-0.0), self.0))
            }
        }

        impl<I: Isa> Terms for $name<I> {
            type Mask = $mask<I>;
            type Scalar = $t;
            #[inline(always)]
            fn empty() -> Self {
                $name(I::$token().$splat(0.0))
            }
            #[inline(always)]
            fn add_where(&mut self, mask: $mask<I>, term: Self) {
                let s = I::$token();
                let zero = s.$splat(0.0);
                let kept = s.$select(mask.0, pulp::cast(term.0), pulp::cast(zero));
                self.0 = s.$add(self.0, pulp::cast(kept));
            }
            #[inline(always)]
            fn lane(&self, l: usize) -> $t {
                pulp::bytemuck::cast_slice::<_, $t>(core::slice::from_ref(&self.0))[l]
            }
        }

        impl<I: Isa> Lane<$t> for $name<I> {
            const WIDTH: usize = <I::$simd as Simd>::$lanes;
            #[inline(always)]
            fn splat(x: $t) -> Self {
                $name(I::$token().$splat(x))
            }
            #[inline(always)]
            fn from_fn<F: FnMut(usize) -> $t>(mut f: F) -> Self {
                let mut a = [0.0; MAX_LANES];
                for (l, x) in a.iter_mut().enumerate().take(Self::WIDTH) {
                    *x = f(l);
                }
                Self::from_slice(&a)
            }
            #[inline(always)]
            fn from_slice(a: &[$t]) -> Self {
                $name(pulp::bytemuck::pod_read_unaligned(
                    pulp::bytemuck::cast_slice(&a[..Self::WIDTH]),
                ))
            }
            #[inline(always)]
            fn mask_from_slice(a: &[bool]) -> $mask<I> {
                let mut ones = [0.0; MAX_LANES];
                for (x, &b) in ones.iter_mut().zip(&a[..Self::WIDTH]) {
                    *x = if b { 1.0 } else { 0.0 };
                }
                Self::from_slice(&ones).greater_than(Self::splat(0.0))
            }
            #[inline(always)]
            fn square_root(self) -> Self {
                $name(I::$token().$sqrt(self.0))
            }
            #[inline(always)]
            fn less_than(self, o: Self) -> $mask<I> {
                $mask(I::$token().$lt(self.0, o.0))
            }
            #[inline(always)]
            fn less_or_equal(self, o: Self) -> $mask<I> {
                $mask(I::$token().$le(self.0, o.0))
            }
            #[inline(always)]
            fn greater_than(self, o: Self) -> $mask<I> {
                $mask(I::$token().$gt(self.0, o.0))
            }
            #[inline(always)]
            fn greater_or_equal(self, o: Self) -> $mask<I> {
                $mask(I::$token().$ge(self.0, o.0))
            }
            #[inline(always)]
            fn select(mask: $mask<I>, if_true: Self, if_false: Self) -> Self {
                // The integer select: pulp's float select is not always inlined.
                let s = I::$token();
                $name(pulp::cast(s.$select(
                    mask.0,
                    pulp::cast(if_true.0),
                    pulp::cast(if_false.0),
                )))
            }
            #[inline(always)]
            fn mask_from_fn<F: FnMut(usize) -> bool>(mut f: F) -> $mask<I> {
                let mut a = [false; MAX_LANES];
                for (l, x) in a.iter_mut().enumerate().take(Self::WIDTH) {
                    *x = f(l);
                }
                Self::mask_from_slice(&a)
            }
        }
    };
}

vector_lane!(
    F64Lanes,
    F64Mask,
    f64,
    Simd64,
    simd64,
    F64_LANES,
    f64s,
    m64s,
    add_f64s,
    sub_f64s,
    mul_f64s,
    div_f64s,
    sqrt_f64s,
    less_than_f64s,
    less_than_or_equal_f64s,
    greater_than_f64s,
    greater_than_or_equal_f64s,
    select_u64s,
    and_m64s,
    or_m64s,
    not_m64s,
    splat_f64s
);
vector_lane!(
    F32Lanes,
    F32Mask,
    f32,
    Simd32,
    simd32,
    F32_LANES,
    f32s,
    m32s,
    add_f32s,
    sub_f32s,
    mul_f32s,
    div_f32s,
    sqrt_f32s,
    less_than_f32s,
    less_than_or_equal_f32s,
    greater_than_f32s,
    greater_than_or_equal_f32s,
    select_u32s,
    and_m32s,
    or_m32s,
    not_m32s,
    splat_f32s
);

/// An operation generic over the lane type, run by [`on_widest_lanes`].
pub trait WithLanes<R: Real> {
    /// What it returns.
    type Output;
    /// Runs it with lanes `L` ([`Real::Lanes`] of the chosen instruction set).
    fn with<L: Lane<R>>(self) -> Self::Output;
}

/// `op` run with the lanes of `I` inside `pulp`'s target-feature context for `I`.
struct OnIsa<R, Op, I>(Op, PhantomData<(R, I)>);

impl<R: Real, I: Isa, Op: WithLanes<R>> pulp::WithSimd for OnIsa<R, Op, I> {
    type Output = Op::Output;
    #[inline(always)]
    fn with_simd<S: Simd>(self, _: S) -> Op::Output {
        self.0.with::<R::Lanes<I>>()
    }
}

impl<R: Real, I: Isa, Op: WithLanes<R>> OnIsa<R, Op, I> {
    fn new(op: Op) -> Self {
        OnIsa(op, PhantomData)
    }
}

/// Runs `op` with the lanes of the widest instruction set this CPU has: AVX-512, else
/// AVX2, else the baseline; compiled for each, chosen at run time (through `pulp`). The
/// results are the same bits on every path.
#[inline]
pub fn on_widest_lanes<R: Real, Op: WithLanes<R>>(op: Op) -> Op::Output {
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(simd) = pulp::x86::V4::try_new() {
            return Simd::vectorize(simd, OnIsa::<R, Op, isa::Avx512>::new(op));
        }
        if let Some(simd) = pulp::x86::V3::try_new() {
            return Simd::vectorize(simd, OnIsa::<R, Op, isa::Avx2>::new(op));
        }
    }
    op.with::<R::Lanes<isa::Baseline>>()
}

/// How many lanes of `R` a vector holds on this CPU's widest instruction set (the size of a
/// cluster in the cluster lanes): 8 `f64` everywhere; 16 `f32` with AVX-512, 8 without.
pub fn vector_lanes<R: Real>() -> usize {
    struct Width;
    impl<R: Real> WithLanes<R> for Width {
        type Output = usize;
        fn with<L: Lane<R>>(self) -> usize {
            L::WIDTH
        }
    }
    on_widest_lanes::<R, _>(Width)
}

/// Runs `op` with the lanes of every instruction set this CPU has, for tests that compare
/// paths: returns each path's name and result.
pub fn on_every_lanes<R: Real, Op: WithLanes<R> + Clone>(
    op: Op,
) -> Vec<(&'static str, Op::Output)> {
    let mut out = vec![("baseline", op.clone().with::<R::Lanes<isa::Baseline>>())];
    #[cfg(target_arch = "x86_64")]
    {
        if let Some(simd) = pulp::x86::V3::try_new() {
            out.push((
                "avx2",
                Simd::vectorize(simd, OnIsa::<R, Op, isa::Avx2>::new(op.clone())),
            ));
        }
        if let Some(simd) = pulp::x86::V4::try_new() {
            out.push((
                "avx512",
                Simd::vectorize(simd, OnIsa::<R, Op, isa::Avx512>::new(op.clone())),
            ));
        }
    }
    out
}

/// An array of `N` empty sums, `N` from the context.
#[inline(always)]
pub fn empty_array<T: Terms, const N: usize>() -> [T; N] {
    [T::empty(); N]
}

/// `[e(0), e(1), ..]` for an expression `e` of the index `k`, the length from the
/// context: `each!(k => a[k] * s)`. A loop written in place, not a closure: a closure
/// called from the evaluator's loops can be compiled out of line, without the vector
/// instruction set, and every lane value then goes through memory.
#[macro_export]
macro_rules! each {
    ($k:ident => $e:expr) => {{
        let mut out = $crate::lane::empty_array();
        for $k in 0..out.len() {
            out[$k] = $e;
        }
        out
    }};
}

/// `a . b` summed left to right (nalgebra's order for these sizes).
#[inline(always)]
pub fn dot<R, L: Lane<R>, const D: usize>(a: &[L; D], b: &[L; D]) -> L {
    let mut s = a[0] * b[0];
    for k in 1..D {
        s = s + a[k] * b[k];
    }
    s
}

/// `a - b`, component by component.
#[inline(always)]
pub fn sub<R, L: Lane<R>, const D: usize>(a: &[L; D], b: &[L; D]) -> [L; D] {
    crate::each!(k => a[k] - b[k])
}

/// `a s`, component by component.
#[inline(always)]
pub fn scale<R, L: Lane<R>, const D: usize>(a: &[L; D], s: L) -> [L; D] {
    crate::each!(k => a[k] * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone)]
    struct Ops(Vec<f64>);

    impl WithLanes<f64> for Ops {
        type Output = Vec<u64>;
        fn with<L: Lane<f64>>(self) -> Vec<u64> {
            let mut out = Vec::new();
            for chunk in self.0.chunks_exact(2 * L::WIDTH) {
                let a = L::from_fn(|l| chunk[l]);
                let b = L::from_fn(|l| chunk[L::WIDTH + l]);
                let r = (a * b + a / b - (-a)).square_root();
                let m = a.less_than(b) & !b.greater_or_equal(L::splat(0.5));
                let mut s = L::empty();
                s.add_where(m, r);
                let t = L::select(a.less_or_equal(b) | a.greater_than(L::splat(0.9)), a - b, b);
                for l in 0..L::WIDTH {
                    out.push(s.lane(l).to_bits());
                    out.push(t.lane(l).to_bits());
                    out.push(a.powi_small(3).lane(l).to_bits());
                }
            }
            out
        }
    }

    #[test]
    fn every_instruction_set_gives_the_scalar_bits() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let values: Vec<f64> = (0..16 * 64)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect();
        // The scalar reference in chunks of the vector width, so that the outputs line up.
        let scalar: Vec<u64> = values
            .chunks_exact(16)
            .flat_map(|c| {
                let (a, b) = c.split_at(8);
                (0..8).flat_map(move |l| Ops(vec![a[l], b[l]]).with::<f64>())
            })
            .collect();
        let paths = on_every_lanes::<f64, _>(Ops(values));
        assert!(!paths.is_empty());
        for (name, bits) in paths {
            assert_eq!(bits, scalar, "{name}");
        }
    }

    #[test]
    fn small_powers_have_the_bits_of_powi() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        for _ in 0..100_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let x = f64::from_bits((state >> 12) | 0x3ff0_0000_0000_0000) * 3.7 - 1.0;
            for n in 1..=3 {
                assert_eq!(
                    x.powi(n as i32).to_bits(),
                    x.powi_small(n).to_bits(),
                    "{x}^{n}"
                );
            }
        }
    }
}
