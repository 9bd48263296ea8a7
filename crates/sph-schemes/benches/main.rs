//! Benchmarks of sph-schemes (written below).
fn main() {}
