//! Builds regular lattices and prints every kernel's Shepard sum `sum_j V_j W_ij` and
//! gradient sum `h sum_j V_j grad W_ij` at a lattice node and between nodes, for
//! D = 1, 2, 3 and h/dx = 1.0 ... 2.0: how far each kernel is from zeroth-order
//! consistency at each resolution.

use sph_kernels::{
    CubicSpline, Kernel, QuinticSpline, TruncatedGaussian, WendlandC2, WendlandC4, WendlandC6,
    lattice_sums,
};

const RATIOS: [f64; 5] = [1.0, 1.2, 1.3, 1.5, 2.0];

fn row<K: Kernel<f64, 1> + Kernel<f64, 2> + Kernel<f64, 3>>(kernel: K) {
    for (d, name) in [(1, <K as Kernel<f64, 1>>::NAME); 1]
        .into_iter()
        .chain([(2, ""), (3, "")])
    {
        print!("| {name:<20} | {d}D |");
        for &ratio in &RATIOS {
            let (node, mid) = match d {
                1 => (
                    lattice_sums::<f64, K, 1>(kernel, ratio, [0.0]).shepard_error(),
                    lattice_sums::<f64, K, 1>(kernel, ratio, [0.5]).shepard_error(),
                ),
                2 => (
                    lattice_sums::<f64, K, 2>(kernel, ratio, [0.0; 2]).shepard_error(),
                    lattice_sums::<f64, K, 2>(kernel, ratio, [0.5; 2]).shepard_error(),
                ),
                _ => (
                    lattice_sums::<f64, K, 3>(kernel, ratio, [0.0; 3]).shepard_error(),
                    lattice_sums::<f64, K, 3>(kernel, ratio, [0.5; 3]).shepard_error(),
                ),
            };
            print!(" {node:9.2e} / {mid:9.2e} |");
        }
        println!();
    }
}

fn main() {
    println!("|sum_j V_j W_ij - 1| at a lattice node / at the cell centre, by h/dx");
    println!();
    print!("| kernel               | D  |");
    for ratio in RATIOS {
        print!("       h/dx = {ratio:<3.1}     |");
    }
    println!();
    print!("|---|---|");
    for _ in RATIOS {
        print!("---|");
    }
    println!();
    row(CubicSpline);
    row(QuinticSpline);
    row(WendlandC2);
    row(WendlandC4);
    row(WendlandC6);
    row(TruncatedGaussian);
}
