//! Compiles a synthetic frame in a loop, for profilers: `cargo run --release -p fg-graph
//! --example profile_compile -- fan 10 100000`. Also counts heap allocations per compile.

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
    let size: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(10);
    let reps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10_000);
    let desc = match shape {
        "random" => fg_graph::synth::random(&fg_graph::synth::RandomSpec {
            frames_in_flight: 1,
            ..fg_graph::synth::RandomSpec::new(size, 1)
        }),
        _ => fg_graph::synth::fan_chain(size),
    };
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
    let started = std::time::Instant::now();
    for _ in 0..reps {
        let graph = fg_graph::validate::validate(&desc, &Default::default()).unwrap();
        std::hint::black_box(fg_graph::compile(&graph, &Default::default()).unwrap());
    }
    println!(
        "{:.2} us per compile",
        started.elapsed().as_secs_f64() * 1e6 / reps as f64
    );
}

/// Per-stage times (`stages` as the first argument).
#[allow(dead_code)]
fn stages(desc: &fg_graph::desc::FrameDesc, reps: usize) {
    use fg_graph::stages::*;
    use std::time::Instant;
    let mut t = [0f64; 10];
    for _ in 0..reps {
        let s = Instant::now();
        let graph = fg_graph::validate::validate(desc, &Default::default()).unwrap();
        t[0] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let live = cull::cull(&graph);
        t[1] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let order = order::order(&graph, &live);
        t[2] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let unrolled = unroll::unroll(&graph, &order);
        t[3] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let lifetimes::Lifetimes {
            mut instances,
            accesses,
            table,
        } = lifetimes::lifetimes(&graph, &unrolled);
        t[4] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let (_heaps, placements) = alias::alias(&graph, &instances, false);
        for (i, p) in instances.iter_mut().zip(placements) {
            i.placement = p;
        }
        t[5] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let preds = alias::memory_predecessors(&instances);
        t[9] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        let sync = sync::sync(&unrolled, &accesses, &table, &preds);
        t[6] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        std::hint::black_box(barriers::barriers(&accesses, &table, &sync.clocks));
        t[7] += s.elapsed().as_secs_f64();
        let s = Instant::now();
        std::hint::black_box(fg_graph::compile(&graph, &Default::default()).unwrap());
        t[8] += s.elapsed().as_secs_f64();
    }
    for (name, v) in [
        "validate",
        "cull",
        "order",
        "unroll",
        "lifetimes",
        "alias",
        "sync",
        "barriers",
        "compile (all)",
        "memory preds",
    ]
    .iter()
    .zip(t)
    {
        println!("{name:>14}: {:8.2} us", v * 1e6 / reps as f64);
    }
}
