//! Compile time, whole pipeline from a parsed description (`FrameDesc`) to a `Schedule`:
//! validation plus every stage. Fan/chain at 20 and 200 passes (the peers' graph), random
//! frames from 100 to 10,000 passes for the growth curve, and the large frames of two frames
//! in flight (two queues), today's random shape and the long-lived one, at 1,000 to 10,000
//! passes: graph to schedule, with each frame's memory against its bounds printed beside.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use fg_graph::stages::alias;
use fg_graph::synth::{RandomSpec, fan_chain, long_lived, random};
use fg_graph::{Options, compile, validate::validate};
use std::hint::black_box;

fn pipeline(desc: &fg_graph::desc::FrameDesc) -> fg_graph::Schedule {
    let graph = validate(desc, &Default::default()).expect("valid");
    compile(&graph, &Options::default()).expect("compiles")
}

fn fan_chain_bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("fan_chain");
    for chain in [10, 190] {
        let desc = fan_chain(chain);
        let passes = desc.passes.len();
        group.bench_with_input(
            BenchmarkId::new("desc_to_schedule", passes),
            &desc,
            |b, d| b.iter(|| pipeline(black_box(d))),
        );
        let graph = validate(&desc, &Default::default()).unwrap();
        group.bench_with_input(
            BenchmarkId::new("graph_to_schedule", passes),
            &graph,
            |b, g| b.iter(|| compile(black_box(g), &Options::default()).unwrap()),
        );
    }
    group.finish();
}

fn random_bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("random");
    group.sample_size(20);
    for passes in [100, 1_000, 10_000] {
        let desc = random(&RandomSpec {
            frames_in_flight: 1,
            async_compute: 0.3,
            ..RandomSpec::new(passes, 1)
        });
        group.bench_with_input(
            BenchmarkId::new("desc_to_schedule", passes),
            &desc,
            |b, d| b.iter(|| pipeline(black_box(d))),
        );
    }
    group.finish();
}

/// Two frames in flight, both shapes: compile time (graph to schedule), and the memory the
/// schedule aliases against the lower bound and against the per-heap bound, printed once per
/// frame (criterion reports only time). Few samples: a 10,000-pass compile takes milliseconds.
fn two_in_flight_bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("two_in_flight");
    group.sample_size(10);
    for (shape, make) in [
        (
            "random",
            random as fn(&RandomSpec) -> fg_graph::desc::FrameDesc,
        ),
        ("long_lived", long_lived),
    ] {
        for passes in [1_000, 3_000, 10_000] {
            let graph =
                validate(&make(&RandomSpec::new(passes, 1)), &Default::default()).expect("valid");
            let schedule = compile(&graph, &Options::default()).expect("compiles");
            let st = &schedule.stats;
            let heaps: u64 = alias::heap_lower_bounds(&schedule.instances, &schedule.heaps)
                .iter()
                .sum();
            println!(
                "two_in_flight/{shape}/{passes}: {} submissions, aliased / lower bound {:.4}, \
                 aliased / per-heap bound {:.4}",
                st.submissions,
                st.transient_bytes_aliased as f64 / st.transient_bytes_lower_bound as f64,
                st.transient_bytes_aliased as f64 / heaps as f64,
            );
            group.bench_with_input(
                BenchmarkId::new(format!("{shape}/graph_to_schedule"), passes),
                &graph,
                |b, g| b.iter(|| compile(black_box(g), &Options::default()).unwrap()),
            );
        }
    }
    group.finish();
}

criterion_group!(benches, fan_chain_bench, random_bench, two_in_flight_bench);
criterion_main!(benches);
