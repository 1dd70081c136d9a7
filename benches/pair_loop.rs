//! Micro benchmark of the pair loops (`cargo bench --bench pair_loop`): the density and
//! momentum passes of one step on the reference channel (36,000 particles) and on the demo
//! (9,018), at rest on the lattice, on the threads rayon gives (set RAYON_NUM_THREADS=1 for
//! one). Throughput figures for comparisons come from `fibersph bench`; this isolates the pair
//! arithmetic for profiling.

use fibersph::case;
use fibersph::sim::Simulation;

fn main() {
    divan::main();
}

fn simulation(name: &str, overrides: &[&str]) -> Simulation {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let c = case::parse(case::builtin(name).expect("built-in case"), name, &o).expect("valid");
    Simulation::new(&c)
}

#[divan::bench(sample_count = 20)]
fn reference_channel(b: divan::Bencher) {
    let mut sim = simulation("channel", fibersph::bench::REFERENCE_OVERRIDES);
    b.bench_local(|| sim.pair_passes());
}

#[divan::bench(sample_count = 40)]
fn demo(b: divan::Bencher) {
    let mut sim = simulation("demo", &[]);
    b.bench_local(|| sim.pair_passes());
}
