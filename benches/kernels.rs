//! Kernel benchmarks: segment distance, contact law, neighbour rebuild,
//! and a full step of a steady sheared packing.
//!
//! `cargo bench` runs N = 1e3; `RODFLOW_BENCH_LARGE=1 cargo bench` adds
//! N = 1e4 and 1e5 (their preparation takes minutes on 2 cores).

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use glam::DVec3;
use rodflow::bench::Workload;
use rodflow::contact::{ContactInput, ContactLaw, LinearSpringDashpot};
use rodflow::geometry::closest_points;
use std::hint::black_box;

fn geometry(c: &mut Criterion) {
    // A spread of relative positions and orientations.
    let cases: Vec<(DVec3, DVec3, DVec3)> = (0..1024)
        .map(|k| {
            let t = k as f64 * 0.618_034;
            let e1 = DVec3::new(t.cos(), (1.3 * t).sin(), 0.5).normalize();
            let e2 = DVec3::new((0.7 * t).sin(), 0.4, (2.1 * t).cos()).normalize();
            let r = DVec3::new((3.0 * t).sin(), (5.0 * t).cos(), (0.3 * t).sin()) * 1.5;
            (r, e1, e2)
        })
        .collect();
    let mut g = c.benchmark_group("segment");
    g.throughput(Throughput::Elements(cases.len() as u64));
    g.bench_function("closest_points", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for (r, e1, e2) in &cases {
                let cp = closest_points(*r, *e1, 0.5, *e2, 0.5);
                s += cp.s + cp.t;
            }
            black_box(s)
        })
    });
    g.finish();
}

fn contact_law(c: &mut Criterion) {
    let law = LinearSpringDashpot::new(1.0, 0.5, 0.4, false);
    let input = ContactInput {
        overlap: 1e-3,
        normal: DVec3::new(0.6, 0.8, 0.0),
        velocity: DVec3::new(1e-3, -2e-3, 5e-4),
        step_velocity: DVec3::new(1e-3, -2e-3, 5e-4),
        reduced_mass: 0.3,
        effective_radius: 0.25,
        new_contact: false,
        prepaid: 0.0,
    };
    c.bench_function("contact_law/evaluate", |b| {
        let mut spring = DVec3::new(0.0, 0.0, 1e-4);
        b.iter(|| black_box(law.evaluate(black_box(&input), &mut spring, 0.04)))
    });
}

fn sizes() -> Vec<usize> {
    let mut n = vec![1000];
    if std::env::var_os("RODFLOW_BENCH_LARGE").is_some() {
        n.extend([10_000, 100_000]);
    }
    n
}

fn steps(c: &mut Criterion) {
    for n in sizes() {
        let workload = Workload {
            particles: n,
            aspect_ratio: 2.0,
            friction: 0.4,
            inertial_number: 0.1,
            threads: 0,
            warmup: 500,
        };
        let sim = workload.prepare().expect("prepared packing");
        let mut g = c.benchmark_group(format!("N={n}"));
        g.sample_size(10);
        g.throughput(Throughput::Elements(n as u64));
        g.bench_function("step", |b| {
            let mut s = sim.clone();
            b.iter(|| s.step().unwrap())
        });
        g.bench_function("neighbour_rebuild", |b| {
            b.iter_batched_ref(
                || sim.clone(),
                |s| s.rebuild_neighbours().unwrap(),
                BatchSize::LargeInput,
            )
        });
        g.finish();
    }
}

/// Criterion's HTML reports draw with plotters, which (built without system
/// font lookup, see `plot::chart`) needs the embedded font registered.
fn config() -> Criterion {
    rodflow::plot::chart::register_font();
    Criterion::default()
}

criterion_group! {
    name = benches;
    config = config();
    targets = geometry, contact_law, steps
}
criterion_main!(benches);
