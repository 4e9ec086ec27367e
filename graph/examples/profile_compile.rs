//! Compiles a synthetic frame in a loop, for profilers: `cargo run --release -p fg-graph
//! --example profile_compile -- fan 10 100000`. Also counts heap allocations per compile.
//! Shapes: `fan` (chain length), `random` (one frame in flight), `random2` and `long_lived`
//! (two in flight); a fourth argument `stages` prints each stage's time instead.
//! `profile_compile table [reps]` prints the large-frame table: both two-in-flight shapes at
//! 300 to 10,000 passes, submissions, fastest compile, memory against the bounds, and each
//! stage's share. Times are the thread's CPU time (on a shared machine wall time counts the
//! other processes' work too).

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let shape = args.get(1).map_or("fan", String::as_str);
    if shape == "table" {
        return table(args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20));
    }
    let size: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let reps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let desc = synthetic(shape, size);
    if args.get(4).is_some_and(|a| a == "stages") {
        return stages(&desc, reps);
    }
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let graph = fg_graph::validate::validate(&desc, &Default::default()).unwrap();
    let validated = ALLOCATIONS.load(Ordering::Relaxed);
    std::hint::black_box(fg_graph::compile(&graph, &Default::default()).unwrap());
    let compiled = ALLOCATIONS.load(Ordering::Relaxed);
    println!(
        "allocations: validate {}, compile {}",
        validated - before,
        compiled - validated
    );
    let started = cpu_seconds();
    for _ in 0..reps {
        let graph = fg_graph::validate::validate(&desc, &Default::default()).unwrap();
        std::hint::black_box(fg_graph::compile(&graph, &Default::default()).unwrap());
    }
    println!(
        "{:.2} us per compile (validate and compile, CPU time)",
        (cpu_seconds() - started) * 1e6 / reps as f64
    );
}

/// Seconds of CPU time this thread has used.
fn cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write; CLOCK_THREAD_CPUTIME_ID needs nothing else.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) } == 0;
    assert!(ok, "no thread CPU clock");
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn synthetic(shape: &str, size: usize) -> fg_graph::desc::FrameDesc {
    use fg_graph::synth::{RandomSpec, fan_chain, long_lived, random};
    match shape {
        "random" => random(&RandomSpec {
            frames_in_flight: 1,
            ..RandomSpec::new(size, 1)
        }),
        "random2" => random(&RandomSpec::new(size, 1)),
        "long_lived" => long_lived(&RandomSpec::new(size, 1)),
        _ => fan_chain(size),
    }
}

/// The large-frame table: per shape and size, the fastest of `reps` compiles (graph to
/// schedule), memory against the lower bound and against the per-heap bound, and each stage's
/// share of the summed stage times (fastest of `reps` each).
fn table(reps: usize) {
    println!(
        "{:<11} {:>6} {:>6} {:>9} {:>7} {:>9} {:>9}  stage shares (validate separate)",
        "shape", "passes", "subs", "compile", "us/sub", "/bound", "/heaps"
    );
    for shape in ["random2", "long_lived"] {
        for passes in [300, 1_000, 3_000, 10_000] {
            let desc = synthetic(shape, passes);
            let graph = fg_graph::validate::validate(&desc, &Default::default()).unwrap();
            let mut fastest = f64::MAX;
            let mut schedule = None;
            for _ in 0..reps {
                let s = cpu_seconds();
                let compiled = fg_graph::compile(&graph, &Default::default()).unwrap();
                fastest = fastest.min((cpu_seconds() - s) * 1e6);
                schedule = Some(compiled);
            }
            let schedule = schedule.unwrap();
            let st = &schedule.stats;
            let heaps: u64 =
                fg_graph::stages::alias::heap_lower_bounds(&schedule.instances, &schedule.heaps)
                    .iter()
                    .sum();
            let times = stage_times(&desc, reps, true);
            let total: f64 = times[1..9].iter().sum();
            let shares: Vec<String> = STAGES[1..9]
                .iter()
                .zip(&times[1..9])
                .map(|(name, t)| format!("{name} {:.0}%", 100.0 * t / total))
                .collect();
            println!(
                "{:<11} {:>6} {:>6} {:>9.0} {:>7.3} {:>9.4} {:>9.4}  validate {:.0} us; {}",
                shape,
                passes,
                st.submissions,
                fastest,
                fastest / st.submissions as f64,
                st.transient_bytes_aliased as f64 / st.transient_bytes_lower_bound as f64,
                st.transient_bytes_aliased as f64 / heaps as f64,
                times[0] * 1e6,
                shares.join(", ")
            );
        }
    }
}

const STAGES: [&str; 10] = [
    "validate",
    "cull",
    "order",
    "unroll",
    "lifetimes",
    "alias",
    "memory preds",
    "sync",
    "barriers",
    "compile (all)",
];

/// Per-stage times (`stages` as the fourth argument), the mean over `reps`.
fn stages(desc: &fg_graph::desc::FrameDesc, reps: usize) {
    let t = stage_times(desc, reps, false);
    for (name, v) in STAGES.iter().zip(t) {
        println!("{name:>14}: {:8.2} us", v * 1e6 / reps as f64);
    }
}

/// Each stage's time over `reps` runs (the sum, or the fastest), in seconds, in [`STAGES`]
/// order.
fn stage_times(desc: &fg_graph::desc::FrameDesc, reps: usize, fastest: bool) -> [f64; 10] {
    use fg_graph::stages::*;
    let mut t = [if fastest { f64::MAX } else { 0.0 }; 10];
    let mut add = |k: usize, s: f64| {
        let v = cpu_seconds() - s;
        t[k] = if fastest { t[k].min(v) } else { t[k] + v };
    };
    for _ in 0..reps {
        let s = cpu_seconds();
        let graph = fg_graph::validate::validate(desc, &Default::default()).unwrap();
        add(0, s);
        let s = cpu_seconds();
        let live = cull::cull(&graph);
        add(1, s);
        let s = cpu_seconds();
        let order = order::order(&graph, &live);
        add(2, s);
        let s = cpu_seconds();
        let unrolled = unroll::unroll(&graph, &order);
        add(3, s);
        let s = cpu_seconds();
        let lifetimes::Lifetimes {
            mut instances,
            accesses,
            table,
        } = lifetimes::lifetimes(&graph, &unrolled, None);
        add(4, s);
        let s = cpu_seconds();
        let (_heaps, placements) = alias::alias(&graph, &instances, false);
        for (i, p) in instances.iter_mut().zip(placements) {
            i.placement = p;
        }
        add(5, s);
        let s = cpu_seconds();
        let preds = alias::memory_predecessors(&instances);
        add(6, s);
        let s = cpu_seconds();
        let sync = sync::sync(&unrolled, &accesses, &table, &preds);
        add(7, s);
        let s = cpu_seconds();
        std::hint::black_box(barriers::barriers(&accesses, &table, &sync.clocks));
        add(8, s);
        let s = cpu_seconds();
        std::hint::black_box(fg_graph::compile(&graph, &Default::default()).unwrap());
        add(9, s);
    }
    t
}
