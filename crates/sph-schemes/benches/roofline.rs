//! The machine's limits for the roofline estimate of BENCHMARKS.md: the peak of a simple
//! FMA loop and the memory bandwidth of a STREAM triad (McCalpin 1995), on 1 thread and on
//! all of them.
//!
//! - `fma/avx512`: 16 independent chains of 8-lane FMAs `a = a b + c` (enough in flight to
//!   cover the FMA latency on two ports), compiled for AVX-512 and run only where the CPU
//!   has it: the hardware's peak. `fma/baseline`: the same chains written `a * b + c` in
//!   the baseline x86-64 target our crates are built for (SSE2, no FMA): the peak our pair
//!   loops can reach without `target-cpu`. Throughput is in flops (2 per FMA or per
//!   multiply-add).
//! - `triad`: `a_i = b_i + s c_i` over three arrays of 2^22 f64 (32 MiB each, beyond the
//!   caches), in rayon chunks; throughput in bytes, 24 per element (the write-allocate read
//!   of `a` not counted, as STREAM does).
//!
//! `cargo bench -p sph-schemes --features bench --bench roofline` (`RAYON_NUM_THREADS=1`
//! for one thread: the `/1` rows pin themselves, the `/all` rows use the global pool).

// The AVX-512 chains need a `target_feature` function, and calling one is `unsafe` until
// the CPU's support is checked at run time (it is, just before). Nothing else here is.
#![allow(unsafe_code)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rayon::prelude::*;

const CHAINS: usize = 16;
const LANES: usize = 8;
const ROUNDS: usize = 1 << 16;

/// One round on one chain: `LANES` independent multiply-adds.
#[inline(always)]
fn round<const FUSED: bool>(a: &mut [f64; LANES], b: f64, c: f64) {
    for x in a.iter_mut() {
        *x = if FUSED { x.mul_add(b, c) } else { *x * b + c };
    }
}

/// `ROUNDS` rounds on `CHAINS` chains held in named variables: an array of chains
/// indexed in a loop is vectorised across the chains with gathers and scatters to memory,
/// sixteen variables stay in registers.
#[inline(always)]
fn chains<const FUSED: bool>(seed: f64) -> f64 {
    let (b, c) = (black_box(0.999_999_9), black_box(1e-9));
    let s = [seed; LANES];
    let (mut a0, mut a1, mut a2, mut a3, mut a4, mut a5, mut a6, mut a7) = (s, s, s, s, s, s, s, s);
    let (mut a8, mut a9, mut a10, mut a11, mut a12, mut a13, mut a14, mut a15) =
        (s, s, s, s, s, s, s, s);
    for _ in 0..ROUNDS {
        for a in [
            &mut a0, &mut a1, &mut a2, &mut a3, &mut a4, &mut a5, &mut a6, &mut a7, &mut a8,
            &mut a9, &mut a10, &mut a11, &mut a12, &mut a13, &mut a14, &mut a15,
        ] {
            round::<FUSED>(a, b, c);
        }
    }
    [
        a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15,
    ]
    .iter()
    .flatten()
    .sum()
}

/// The chains as multiply and add, in the baseline target.
fn chains_baseline(seed: f64) -> f64 {
    chains::<false>(seed)
}

/// The chains as fused multiply-adds, compiled for AVX-512.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,fma")]
fn chains_avx512(seed: f64) -> f64 {
    chains::<true>(seed)
}

/// A chains kernel: a seed in, the accumulators' sum out.
type Chains = fn(f64) -> f64;

fn avx512() -> Option<Chains> {
    #[cfg(target_arch = "x86_64")]
    if is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has both features (checked just above).
        return Some(|seed| unsafe { chains_avx512(seed) });
    }
    None
}

fn fma(c: &mut Criterion) {
    let flops = (2 * CHAINS * LANES * ROUNDS) as u64;
    let threads = rayon::current_num_threads();
    let mut group = c.benchmark_group("fma");
    group.throughput(Throughput::Elements(flops));
    let mut kernels: Vec<(&str, Chains)> = vec![("baseline", chains_baseline)];
    if let Some(k) = avx512() {
        kernels.push(("avx512", k));
    }
    for (name, kernel) in kernels {
        group.bench_function(format!("{name}/1"), |b| b.iter(|| kernel(black_box(1.0))));
        group.throughput(Throughput::Elements(flops * threads as u64));
        group.bench_function(format!("{name}/all"), |b| {
            b.iter(|| {
                (0..threads)
                    .into_par_iter()
                    .map(|t| kernel(black_box(1.0 + t as f64)))
                    .sum::<f64>()
            })
        });
        group.throughput(Throughput::Elements(flops));
    }
    group.finish();
}

fn triad(c: &mut Criterion) {
    const N: usize = 1 << 22;
    let b = vec![1.0_f64; N];
    let cc = vec![2.0_f64; N];
    let mut a = vec![0.0_f64; N];
    let s = black_box(3.0);
    let mut group = c.benchmark_group("triad");
    group.sample_size(20);
    group.throughput(Throughput::Bytes((24 * N) as u64));
    group.bench_function("1", |bench| {
        bench.iter(|| {
            for ((a, b), c) in a.iter_mut().zip(&b).zip(&cc) {
                *a = b + s * c;
            }
            black_box(a[N / 2])
        })
    });
    group.bench_function("all", |bench| {
        bench.iter(|| {
            a.par_chunks_mut(1 << 16)
                .zip(b.par_chunks(1 << 16).zip(cc.par_chunks(1 << 16)))
                .for_each(|(a, (b, c))| {
                    for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
                        *a = b + s * c;
                    }
                });
            black_box(a[N / 2])
        })
    });
    group.finish();
}

criterion_group!(benches, fma, triad);
criterion_main!(benches);
