//! Property: in random frames with readers between writers (both queues, mip ranges, transient
//! and Persistent resources, aliasing on and off), every read gets the value of the writer
//! before it in the file. Each write leaves a token (its pass and frame) in the sub-resources it
//! covers, and a write to aliased memory spoils every instance it overlaps; the schedule is then
//! run on the CPU in random orders its queues and waits allow, and each read's token is compared
//! with the version declaration order gives it, derived here from the description alone.

use std::collections::HashMap;

use fg_graph::contract::{self, Schedule};
use fg_graph::desc::{
    AccessDesc, FrameDesc, Lifetime, PassDesc, Queue, ResourceDesc, SizeDesc, TextureDesc, Usage,
};
use fg_graph::{Options, compile, validate::validate};
use proptest::prelude::*;

/// SplitMix64: the frame and the interleavings from one seed.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }

    fn chance(&mut self, percent: u64) -> bool {
        self.next() % 100 < percent
    }
}

const MIPS: u32 = 3;

fn access(resource: &str, usage: Usage, mips: (u32, u32)) -> AccessDesc {
    AccessDesc {
        resource: resource.to_string(),
        usage,
        mips: Some(mips),
        layers: None,
        previous: false,
    }
}

fn mip_range(rng: &mut Rng) -> (u32, u32) {
    let base = rng.below(MIPS as usize) as u32;
    (base, 1 + rng.below((MIPS - base) as usize) as u32)
}

/// A frame of `passes` passes over a few 3-mip textures, each pass reading and writing random
/// mip ranges of them, so most sub-resources have readers between their writers.
fn random_frame(rng: &mut Rng, passes: usize) -> FrameDesc {
    let count = 2 + rng.below(4);
    let names: Vec<String> = (0..count).map(|r| format!("t{r}")).collect();
    let mut resources: Vec<ResourceDesc> = names
        .iter()
        .map(|name| {
            ResourceDesc::Texture(TextureDesc {
                name: name.clone(),
                format: "rgba16float".to_string(),
                size: SizeDesc::Absolute(64, 64),
                mips: MIPS,
                layers: 1,
                lifetime: if rng.chance(30) {
                    Lifetime::Persistent
                } else {
                    Lifetime::Transient
                },
            })
        })
        .collect();
    resources.push(ResourceDesc::Texture(TextureDesc {
        name: "out".to_string(),
        format: "rgba8unorm".to_string(),
        size: SizeDesc::Absolute(64, 64),
        mips: 1,
        layers: 1,
        lifetime: Lifetime::Transient,
    }));
    let mut list = Vec::new();
    for p in 0..passes {
        let queue = if rng.chance(40) {
            Queue::AsyncCompute
        } else {
            Queue::Graphics
        };
        let (mut reads, mut writes) = (Vec::new(), Vec::new());
        let mut touched: Vec<usize> = Vec::new();
        for _ in 0..1 + rng.below(3) {
            let r = rng.below(count);
            if touched.contains(&r) {
                continue;
            }
            touched.push(r);
            let name = &names[r];
            if rng.chance(25) {
                // A step of a mip chain: read one mip, write the next.
                let m = rng.below(MIPS as usize - 1) as u32;
                reads.push(access(name, Usage::Sampled, (m, 1)));
                writes.push(access(name, Usage::StorageWrite, (m + 1, 1)));
            } else if rng.chance(50) {
                let usage = [Usage::Sampled, Usage::StorageRead][rng.below(2)];
                reads.push(access(name, usage, mip_range(rng)));
            } else {
                let usage = match (queue, rng.below(3)) {
                    (Queue::Graphics, 0) => Usage::ColorAttachment,
                    (_, 1) => Usage::StorageReadWrite,
                    _ => Usage::StorageWrite,
                };
                writes.push(access(name, usage, mip_range(rng)));
            }
        }
        list.push(PassDesc {
            name: format!("p{p}"),
            kind: "k".to_string(),
            queue,
            reads,
            writes,
            params: None,
            side_effect: rng.chance(70),
        });
    }
    let last = rng.below(count);
    // Every resource read somewhere gets a writer of all its mips: first, or (less often, as
    // a transient read before every writer makes cycles likely) at a random place.
    for (r, name) in names.iter().enumerate() {
        let read = list
            .iter()
            .any(|p| p.reads.iter().any(|a| a.resource == *name));
        if read || r == last {
            let at = if rng.chance(30) {
                rng.below(list.len() + 1)
            } else {
                0
            };
            list.insert(
                at,
                PassDesc {
                    name: format!("fill{r}"),
                    kind: "k".to_string(),
                    queue: Queue::Graphics,
                    reads: Vec::new(),
                    writes: vec![access(name, Usage::StorageWrite, (0, MIPS))],
                    params: None,
                    side_effect: false,
                },
            );
        }
    }
    let last = names[last].clone();
    list.push(PassDesc {
        name: "final".to_string(),
        kind: "k".to_string(),
        queue: Queue::Graphics,
        reads: vec![access(&last, Usage::Sampled, (0, MIPS))],
        writes: vec![AccessDesc {
            mips: None,
            ..access("out", Usage::ColorAttachment, (0, 1))
        }],
        params: None,
        side_effect: false,
    });
    FrameDesc {
        name: "versions".to_string(),
        resolution: (64, 64),
        frames_in_flight: 1 + rng.below(2) as u32,
        outputs: vec!["out".to_string()],
        resources,
        passes: list,
        inputs: Default::default(),
    }
}

/// What a sub-resource holds: the write of (pass, frame), what was there before the schedule,
/// or nothing usable (a transient not yet written, or memory another instance wrote).
#[derive(Clone, Debug, PartialEq)]
enum Token {
    Write(String, u32),
    Initial,
    Spoiled,
}

/// The version declaration order gives `pass`'s read of `resource` mip `mip` in `frame`.
fn expected(desc: &FrameDesc, pass: usize, frame: u32, resource: &str, mip: u32) -> Token {
    let writers: Vec<usize> = (0..desc.passes.len())
        .filter(|&p| {
            desc.passes[p].writes.iter().any(|a| {
                let (base, count) = a.mips.unwrap_or((0, 1));
                a.resource == resource && base <= mip && mip < base + count
            })
        })
        .collect();
    let name = |p: usize| desc.passes[p].name.clone();
    if let Some(&w) = writers.iter().rev().find(|&&w| w < pass) {
        return Token::Write(name(w), frame);
    }
    let transient = desc.resources.iter().any(|r| match r {
        ResourceDesc::Texture(t) => t.name == resource && t.lifetime == Lifetime::Transient,
        ResourceDesc::Buffer(_) => false,
    });
    let last = *writers
        .last()
        .expect("every read sub-resource has a writer");
    match (transient, frame) {
        (true, _) => Token::Write(name(last), frame),
        (false, 0) => Token::Initial,
        (false, f) => Token::Write(name(last), f - 1),
    }
}

/// Runs `schedule` once in a random order its queues and waits allow, checking every read.
fn run(desc: &FrameDesc, schedule: &Schedule, rng: &mut Rng) -> Result<usize, String> {
    let index: HashMap<&str, usize> = schedule
        .resources
        .iter()
        .enumerate()
        .map(|(i, r)| (r.id.as_str(), i))
        .collect();
    let mut memory: Vec<Vec<Token>> = schedule
        .resources
        .iter()
        .map(|r| {
            let start = if r.lifetime == "transient" {
                Token::Spoiled
            } else {
                Token::Initial
            };
            vec![start; r.mips.unwrap_or(1) as usize]
        })
        .collect();
    let pass_index: HashMap<&str, usize> = desc
        .passes
        .iter()
        .enumerate()
        .map(|(i, p)| (p.name.as_str(), i))
        .collect();
    let queues: [Vec<usize>; 2] = [
        (0..schedule.submissions.len())
            .filter(|&s| schedule.submissions[s].queue == "graphics")
            .collect(),
        (0..schedule.submissions.len())
            .filter(|&s| schedule.submissions[s].queue == "compute")
            .collect(),
    ];
    let mut next = [0usize; 2];
    let mut signalled = [0u32; 2];
    let mut reads = 0;
    while next[0] < queues[0].len() || next[1] < queues[1].len() {
        let ready: Vec<usize> = (0..2)
            .filter(|&q| {
                queues[q].get(next[q]).is_some_and(|&s| {
                    schedule.submissions[s].waits.iter().all(|w| {
                        let wq = usize::from(w.queue == "compute");
                        signalled[wq] >= w.signal
                    })
                })
            })
            .collect();
        let Some(&q) = ready.get(rng.below(ready.len().max(1))) else {
            return Err("the queues wait on each other".to_string());
        };
        let s = queues[q][next[q]];
        next[q] += 1;
        let sub = &schedule.submissions[s];
        let pass = pass_index[sub.pass.as_str()];
        for a in &sub.accesses {
            let i = index[a.instance.as_str()];
            let resource = schedule.resources[i].resource.as_str();
            let [base, count] = a
                .mips
                .unwrap_or([0, schedule.resources[i].mips.unwrap_or(1)]);
            // Only reads: the compiler keeps no earlier writer alive for a storage_read_write
            // alone (as before versions), so what one reads is not this property's subject.
            if a.write {
                continue;
            }
            for mip in base..base + count {
                let want = expected(desc, pass, sub.frame, resource, mip);
                reads += 1;
                let got = &memory[i][mip as usize];
                if *got != want {
                    return Err(format!(
                        "submission {s} ('{}' frame {}) reads {} mip {mip}: got {got:?}, the file gives {want:?}",
                        sub.pass, sub.frame, a.instance
                    ));
                }
            }
        }
        for a in sub.accesses.iter().filter(|a| a.write) {
            let i = index[a.instance.as_str()];
            let [base, count] = a
                .mips
                .unwrap_or([0, schedule.resources[i].mips.unwrap_or(1)]);
            // Aliased memory: a write spoils every other instance it overlaps.
            let r = &schedule.resources[i];
            if let (Some(heap), Some(offset)) = (r.heap, r.offset) {
                for (j, other) in schedule.resources.iter().enumerate() {
                    if j != i
                        && other.heap == Some(heap)
                        && other
                            .offset
                            .is_some_and(|o| o < offset + r.bytes && offset < o + other.bytes)
                    {
                        memory[j].fill(Token::Spoiled);
                    }
                }
            }
            for mip in base..base + count {
                memory[i][mip as usize] = Token::Write(sub.pass.clone(), sub.frame);
            }
        }
        if let Some(n) = sub.signal {
            signalled[q] = n;
        }
    }
    Ok(reads)
}

fn check(seed: u64, passes: usize, no_alias: bool) -> Result<(), TestCaseError> {
    let mut rng = Rng(seed);
    let desc = random_frame(&mut rng, passes);
    // Random accesses can make a true cycle; those frames are not this test's subject.
    let Ok(graph) = validate(&desc, &Default::default()) else {
        return Err(TestCaseError::reject("cyclic"));
    };
    let options = Options {
        no_alias,
        ..Options::default()
    };
    let schedule = compile(&graph, &options).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let schedule = contract::from_schedule(&graph, &schedule);
    for _ in 0..4 {
        run(&desc, &schedule, &mut rng).map_err(|e| {
            if std::env::var("FG_DUMP").is_ok() {
                let text = ron::ser::to_string_pretty(&desc, Default::default()).unwrap();
                std::fs::write(
                    "/tmp/vs_dump.txt",
                    format!("{e}\n{text}\n{}", contract::to_json(&schedule)),
                )
                .unwrap();
            }
            TestCaseError::fail(format!("{e}\n{desc:#?}"))
        })?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn every_read_gets_the_writer_before_it_in_the_file(seed in any::<u64>(), passes in 2usize..=14, no_alias in any::<bool>()) {
        check(seed, passes, no_alias)?;
    }
}

/// The generator makes what the property is about: reads between writers, on both queues,
/// of mip ranges, of Persistent resources before their first writer.
#[test]
fn random_frames_have_reads_between_writers_on_both_queues() {
    let (mut between, mut compute, mut persistent_early, mut valid) = (0, 0, 0, 0);
    for seed in 0..200 {
        let desc = random_frame(&mut Rng(seed), 10);
        let Ok(graph) = validate(&desc, &Default::default()) else {
            continue;
        };
        valid += 1;
        for note in fg_graph::versions::changed_reads(&graph) {
            if note.message.contains("last frame's") {
                persistent_early += 1;
            } else {
                between += 1;
            }
        }
        compute += desc
            .passes
            .iter()
            .filter(|p| p.queue == Queue::AsyncCompute)
            .count();
    }
    assert!(valid > 120, "{valid} of 200 frames validate");
    eprintln!(
        "{valid} valid; notes: {between} between writers, {persistent_early} before a Persistent writer; {compute} compute passes"
    );
    assert!(
        between > 100 && persistent_early > 20 && compute > 300,
        "{between} {persistent_early} {compute}"
    );
}
