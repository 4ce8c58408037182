//! Criterion benchmarks. Ids are stable so results can be compared over time:
//! `step/{rapier_only,with_muscles}/{one_dof,two_dof}`, `rest/{simulate,static}/{one_dof,two_dof}`,
//! `sweep/one_dof_11x11/threads_{1,2}`, `chain/{rapier_only,with_muscles}/N`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rapier_muscles::analysis::{
    activation_grid, analyse_point, max_activations, run_sweep, RestMethod, SweepSettings,
};
use rapier_muscles::arm::{chain, preset, ArmSpec, Rig};
use std::hint::black_box;

/// The rig's world alone: no muscle has ever applied a force (a warmed rig would keep its last
/// muscle forces forever, accelerate into a limit or blow up, and be quarantined by Rapier).
fn bare_rig(spec: &ArmSpec) -> Rig {
    let mut rig = Rig::from_spec(spec).unwrap();
    for _ in 0..30 {
        rig.world.step();
    }
    rig
}

/// A rig with mid-range activations, stepped for a while so the muscles pull.
fn warmed_rig(spec: &ArmSpec) -> Rig {
    let mut rig = Rig::from_spec(spec).unwrap();
    let activations: Vec<_> = (0..spec.muscles.len())
        .map(|i| if i % 2 == 0 { 0.7 } else { 0.3 })
        .collect();
    rig.set_activations(&activations).unwrap();
    for _ in 0..30 {
        rig.step().unwrap();
    }
    rig
}

fn step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    for (id, arm) in [("one_dof", "one-dof"), ("two_dof", "two-dof")] {
        let spec = preset(arm).unwrap();
        let mut rig = bare_rig(&spec);
        group.bench_function(BenchmarkId::new("rapier_only", id), |b| {
            b.iter(|| rig.world.step())
        });
        let mut rig = warmed_rig(&spec);
        group.bench_function(BenchmarkId::new("with_muscles", id), |b| {
            b.iter(|| rig.step().unwrap())
        });
    }
    group.finish();
}

fn mid_activations(spec: &ArmSpec) -> Vec<rapier_muscles::math::Real> {
    (0..spec.muscles.len())
        .map(|i| if i % 2 == 0 { 0.6 } else { 0.35 })
        .collect()
}

fn rest(c: &mut Criterion) {
    let mut group = c.benchmark_group("rest");
    group.sample_size(20);
    for (id, arm) in [("one_dof", "one-dof"), ("two_dof", "two-dof")] {
        let spec = preset(arm).unwrap();
        let activations = mid_activations(&spec);
        for method in [RestMethod::Simulate, RestMethod::Static] {
            let settings = SweepSettings {
                method,
                ..SweepSettings::default()
            };
            let mut rig = Rig::from_spec(&spec).unwrap();
            group.bench_function(BenchmarkId::new(method.to_string(), id), |b| {
                b.iter(|| black_box(analyse_point(&mut rig, &activations, &settings).unwrap()))
            });
        }
    }
    group.finish();
}

fn sweep(c: &mut Criterion) {
    let mut group = c.benchmark_group("sweep");
    group.sample_size(10);
    let spec = preset("one-dof").unwrap();
    let points = activation_grid(&max_activations(&spec), 11).unwrap();
    for threads in [1, 2] {
        let settings = SweepSettings {
            method: RestMethod::Simulate,
            threads: Some(threads),
            ..SweepSettings::default()
        };
        group.bench_function(
            BenchmarkId::new("one_dof_11x11", format!("threads_{threads}")),
            |b| b.iter(|| black_box(run_sweep(&spec, &points, &settings, None).unwrap())),
        );
    }
    group.finish();
}

fn chains(c: &mut Criterion) {
    let mut group = c.benchmark_group("chain");
    for links in [1, 2, 4, 8, 16] {
        let spec = chain(links);
        let mut rig = bare_rig(&spec);
        group.bench_function(BenchmarkId::new("rapier_only", links), |b| {
            b.iter(|| rig.world.step())
        });
        let mut rig = warmed_rig(&spec);
        group.bench_function(BenchmarkId::new("with_muscles", links), |b| {
            b.iter(|| rig.step().unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, step, rest, sweep, chains);
criterion_main!(benches);
