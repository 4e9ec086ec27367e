//! Property: every random valid frame (both shapes) compiles to a schedule that verifies under
//! the eight rules (docs/SCHEDULE.md), with no redundant barrier, and aliasing never goes below the lower bound.

use fg_graph::desc::FrameDesc;
use fg_graph::synth::{RandomSpec, long_lived, random};
use fg_graph::verify::verify;
use fg_graph::{Options, compile, contract, validate::validate};
use proptest::prelude::*;

fn check(spec: RandomSpec, options: Options) -> Result<(), TestCaseError> {
    check_shape(random, spec, options)
}

fn check_shape(
    shape: fn(&RandomSpec) -> FrameDesc,
    spec: RandomSpec,
    options: Options,
) -> Result<(), TestCaseError> {
    let desc = shape(&spec);
    let graph = validate(&desc, &Default::default()).map_err(|e| {
        TestCaseError::fail(format!("random frame {spec:?} does not validate: {e:?}"))
    })?;
    let schedule = compile(&graph, &options).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let faults = verify(&graph, &contract::from_schedule(&graph, &schedule));
    prop_assert!(
        faults.is_empty(),
        "{spec:?} {options:?}: {} faults, first: {}",
        faults.len(),
        faults[0]
    );
    let st = &schedule.stats;
    prop_assert!(st.transient_bytes_aliased >= st.transient_bytes_lower_bound);
    // Each heap holds at least its own peak, and the heaps' peaks are at least the bound.
    let heap_bounds =
        fg_graph::stages::alias::heap_lower_bounds(&schedule.instances, &schedule.heaps);
    for (heap, bound) in schedule.heaps.iter().zip(&heap_bounds) {
        prop_assert!(
            heap.bytes >= *bound,
            "{spec:?}: heap {heap:?} under its bound {bound}"
        );
    }
    prop_assert!(heap_bounds.iter().sum::<u64>() >= st.transient_bytes_lower_bound);
    prop_assert!(
        st.transient_bytes_aliased
            <= st.transient_bytes_unaliased + 256 * schedule.instances.len() as u64
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn random_frames_verify(passes in 1usize..=200, seed in any::<u64>(), frames_in_flight in 1u32..=2, async_share in 0.0f64..0.6) {
        let spec = RandomSpec { frames_in_flight, async_compute: async_share, ..RandomSpec::new(passes, seed) };
        check(spec, Options::default())?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 100, ..ProptestConfig::default() })]

    #[test]
    fn random_frames_verify_without_aliasing_or_reordering(passes in 1usize..=120, seed in any::<u64>(), frames_in_flight in 1u32..=2) {
        let spec = RandomSpec { frames_in_flight, ..RandomSpec::new(passes, seed) };
        check(spec, Options { no_alias: true, declaration_order: true })?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn long_lived_frames_verify(passes in 1usize..=200, seed in any::<u64>(), frames_in_flight in 1u32..=2, async_share in 0.0f64..0.6) {
        let spec = RandomSpec { frames_in_flight, async_compute: async_share, ..RandomSpec::new(passes, seed) };
        check_shape(long_lived, spec, Options::default())?;
    }
}

#[test]
fn long_lived_frames_have_mip_chains_history_and_long_reads() {
    let desc = long_lived(&RandomSpec::new(200, 7));
    let text = format!("{desc:?}");
    for needle in [
        "History",
        "previous: true",
        "mips: Some((3, 1))",
        "AsyncCompute",
    ] {
        assert!(
            text.contains(needle),
            "long-lived frames should contain {needle}"
        );
    }
    // Reads reach back: some pass reads an output made at least eight passes earlier.
    let made_by = |name: &str| {
        desc.passes
            .iter()
            .position(|p| p.writes.iter().any(|w| w.resource == name))
    };
    let reach = desc
        .passes
        .iter()
        .enumerate()
        .flat_map(|(i, p)| {
            p.reads
                .iter()
                .filter_map(move |r| i.checked_sub(made_by(&r.resource)?))
        })
        .max();
    assert!(
        reach >= Some(8),
        "longest read reaches back {reach:?} passes"
    );
}

#[test]
fn three_thousand_long_lived_passes_on_two_queues_verify() {
    check_shape(long_lived, RandomSpec::new(3_000, 3), Options::default()).unwrap();
}

/// Issue 18: a long-lived frame of 3,000 passes on two queues aliases each heap within 2% of
/// its own bound (seeds 2 and 3 were 3.8% and 4.2% over before the window repair).
#[test]
fn long_lived_frames_of_3000_passes_alias_each_heap_within_two_percent_of_its_bound() {
    for seed in 1..=3 {
        let graph = validate(
            &long_lived(&RandomSpec::new(3_000, seed)),
            &Default::default(),
        )
        .expect("long-lived frames validate");
        let schedule = compile(&graph, &Options::default()).expect("compiles");
        let bounds =
            fg_graph::stages::alias::heap_lower_bounds(&schedule.instances, &schedule.heaps);
        for (heap, &bound) in schedule.heaps.iter().zip(&bounds) {
            assert!(
                heap.bytes as f64 <= 1.02 * bound as f64,
                "seed {seed}: {heap:?} is {:.4} of its bound {bound}",
                heap.bytes as f64 / bound as f64
            );
        }
    }
}

#[test]
fn random_frames_use_every_lifetime_both_queues_and_sub_resources() {
    let desc = random(&RandomSpec::new(200, 7));
    let text = format!("{desc:?}");
    for needle in [
        "Transient",
        "Persistent",
        "History",
        "Imported",
        "AsyncCompute",
        "Graphics",
        "previous: true",
        "mips: Some",
    ] {
        assert!(
            text.contains(needle),
            "random frames should contain {needle}"
        );
    }
}

#[test]
fn ten_thousand_random_passes_verify() {
    check(RandomSpec::new(10_000, 3), Options::default()).unwrap();
}
