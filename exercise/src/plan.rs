//! What the exercise will create and record, from a frame's graph and a schedule in contract
//! form, with no device: each instance's shape, format and memory placement; each
//! submission's barriers (through the usage table) and kernels; every read's checksum slot and
//! the checksum the CPU expects from the last writer of each sub-resource it reads.
//!
//! The schedule is read as given (possibly edited by hand or by a tool): barriers, waits and
//! offsets are taken from it, never recomputed, so a broken schedule runs broken.

use std::collections::HashMap;

use ash::vk;
use fg_graph::Graph;
use fg_graph::contract;
use fg_graph::desc::{Lifetime, Usage};
use fg_graph::graph::{ResourceKind, usage_from_name};

use crate::pattern::{self, Codec};
use crate::usage::{self, Scope};

/// A texture format the exercise models.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Format {
    pub name: &'static str,
    pub vk: vk::Format,
    pub class: Class,
    pub codec: Codec,
    pub texel_bytes: u32,
}

/// How shaders see a format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Class {
    Float,
    Uint,
    Depth,
}

/// The formats the exercise models (wgpu names). Others are refused with a clear error.
pub fn format(name: &str) -> Option<Format> {
    use Class::*;
    use vk::Format as F;
    let (vk, class, codec, texel_bytes) = match name {
        "r8unorm" => (F::R8_UNORM, Float, Codec::Unorm8 { red: 0 }, 1),
        "rg8unorm" => (F::R8G8_UNORM, Float, Codec::Unorm8 { red: 0 }, 2),
        "rgba8unorm" => (F::R8G8B8A8_UNORM, Float, Codec::Unorm8 { red: 0 }, 4),
        "bgra8unorm" => (F::B8G8R8A8_UNORM, Float, Codec::Unorm8 { red: 2 }, 4),
        "r16float" => (F::R16_SFLOAT, Float, Codec::Float16, 2),
        "rg16float" => (F::R16G16_SFLOAT, Float, Codec::Float16, 4),
        "rgba16float" => (F::R16G16B16A16_SFLOAT, Float, Codec::Float16, 8),
        "r32float" => (F::R32_SFLOAT, Float, Codec::Float32, 4),
        "rg32float" => (F::R32G32_SFLOAT, Float, Codec::Float32, 8),
        "rgba32float" => (F::R32G32B32A32_SFLOAT, Float, Codec::Float32, 16),
        "r8uint" => (F::R8_UINT, Uint, Codec::Uint8, 1),
        "r16uint" => (F::R16_UINT, Uint, Codec::Uint16, 2),
        "r32uint" => (F::R32_UINT, Uint, Codec::Uint32, 4),
        "rg32uint" => (F::R32G32_UINT, Uint, Codec::Uint32, 8),
        "rgba32uint" => (F::R32G32B32A32_UINT, Uint, Codec::Uint32, 16),
        "depth16unorm" => (F::D16_UNORM, Depth, Codec::Unorm16, 2),
        "depth32float" => (F::D32_SFLOAT, Depth, Codec::Float32, 4),
        _ => return None,
    };
    let name = fg_graph::texel::lookup(name)?.name;
    Some(Format {
        name,
        vk,
        class,
        codec,
        texel_bytes,
    })
}

#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Texture {
        format: Format,
        width: u32,
        height: u32,
        mips: u32,
        layers: u32,
    },
    Buffer {
        bytes: u64,
    },
}

impl Shape {
    /// Mips and layers (1 and 1 for a buffer).
    pub fn subresources(&self) -> (u32, u32) {
        match self {
            Shape::Texture { mips, layers, .. } => (*mips, *layers),
            Shape::Buffer { .. } => (1, 1),
        }
    }

    /// Width and height of a mip.
    pub fn extent(&self, mip: u32) -> (u32, u32) {
        match self {
            Shape::Texture { width, height, .. } => ((width >> mip).max(1), (height >> mip).max(1)),
            Shape::Buffer { bytes } => ((*bytes / 4) as u32, 1),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    pub id: String,
    pub shape: Shape,
    pub lifetime: Lifetime,
    /// The compiler's bytes and, for transients, its (heap, offset).
    pub bytes: u64,
    pub placement: Option<(u32, u64)>,
    /// Every usage the schedule accesses it with (its Vulkan usage flags follow).
    pub usages: Vec<Usage>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Barrier {
    pub instance: usize,
    pub src: Scope,
    pub dst: Scope,
    pub mips: (u32, u32),
    pub layers: (u32, u32),
}

/// One declared access, done by the usage's kernel.
#[derive(Clone, Debug, PartialEq)]
pub struct Op {
    pub instance: usize,
    pub usage: Usage,
    pub mips: (u32, u32),
    pub layers: (u32, u32),
    /// The checksum slot of a reading usage.
    pub read: Option<usize>,
    pub write: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Submission {
    pub index: usize,
    pub pass: String,
    pub frame: u32,
    pub queue: String,
    pub waits: Vec<contract::Wait>,
    pub signal: Option<u32>,
    pub seed: u32,
    pub barriers: Vec<Barrier>,
    pub ops: Vec<Op>,
}

/// A read whose checksum is compared after the run.
#[derive(Clone, Debug, PartialEq)]
pub struct Read {
    pub submission: usize,
    pub instance: usize,
    pub usage: Usage,
    /// None where a sub-resource read has no writer in the run (frame 0's read of a History
    /// copy, which `undefined` leaves undefined in Vulkan).
    pub expected: Option<u32>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub name: String,
    pub format: String,
    pub instances: Vec<Instance>,
    pub heaps: Vec<contract::Heap>,
    pub submissions: Vec<Submission>,
    pub reads: Vec<Read>,
}

/// The plan of `schedule` over `graph`; an error says which name or value cannot be run.
pub fn plan(graph: &Graph, schedule: &contract::Schedule) -> Result<Plan, String> {
    let by_id: HashMap<&str, usize> = schedule
        .resources
        .iter()
        .enumerate()
        .map(|(i, r)| (r.id.as_str(), i))
        .collect();
    let mut instances = schedule
        .resources
        .iter()
        .map(|r| instance(graph, r))
        .collect::<Result<Vec<_>, _>>()?;
    let find = |name: &str, submission: usize| {
        by_id.get(name).copied().ok_or_else(|| {
            format!(
                "submission {submission} names instance '{name}', which the schedule's resources do not list"
            )
        })
    };
    let parse_usage = |name: &str, submission: usize| {
        usage_from_name(name).ok_or_else(|| {
            format!("submission {submission}: '{name}' is not a usage of the contract")
        })
    };
    let whole = |range: Option<[u32; 2]>, count: u32| range.map_or((0, count), |[b, c]| (b, c));
    // First and last submission of each instance, for memory predecessors.
    let mut span = vec![(usize::MAX, 0usize); instances.len()];
    let mut accesses = Vec::with_capacity(schedule.submissions.len());
    for (s, submission) in schedule.submissions.iter().enumerate() {
        let mut list = Vec::with_capacity(submission.accesses.len());
        for a in &submission.accesses {
            let i = find(&a.instance, s)?;
            let usage = parse_usage(&a.usage, s)?;
            if !usage::exercised(usage) {
                return Err(format!(
                    "submission {s} ({}): usage {} has no exercise kernel (vertex, index and indirect reads are not modelled)",
                    submission.pass, a.usage
                ));
            }
            if !instances[i].usages.contains(&usage) {
                instances[i].usages.push(usage);
            }
            span[i] = (span[i].0.min(s), span[i].1.max(s));
            let (mips, layers) = instances[i].shape.subresources();
            list.push((i, usage, whole(a.mips, mips), whole(a.layers, layers)));
        }
        accesses.push(list);
    }
    for inst in &instances {
        if let Shape::Buffer { bytes } = inst.shape {
            let unit = if inst.usages.contains(&Usage::Uniform) {
                16
            } else {
                4
            };
            if bytes % unit != 0 {
                return Err(format!(
                    "buffer {} has {bytes} bytes; the exercise's kernels need a multiple of {unit}",
                    inst.id
                ));
            }
        }
    }
    let predecessors = memory_predecessors(&instances, &span);

    let mut last_writer: HashMap<(usize, u32, u32), u32> = HashMap::new();
    let mut memo: HashMap<(u32, usize, u32, u32), u32> = HashMap::new();
    let mut reads = Vec::new();
    let mut submissions = Vec::with_capacity(schedule.submissions.len());
    for (s, submission) in schedule.submissions.iter().enumerate() {
        let seed = pattern::seed(&submission.pass, submission.frame);
        let mut barriers = Vec::with_capacity(submission.barriers.len());
        for b in &submission.barriers {
            let i = find(&b.instance, s)?;
            let to = parse_usage(&b.to, s)?;
            let src = if b.from == "undefined" {
                usage::undefined_scope(
                    predecessors[i]
                        .iter()
                        .flat_map(|&p| instances[p].usages.iter().copied()),
                )
            } else {
                usage::scope(parse_usage(&b.from, s)?)
            };
            let (mips, layers) = instances[i].shape.subresources();
            barriers.push(Barrier {
                instance: i,
                src,
                dst: usage::scope(to),
                mips: whole(b.mips, mips),
                layers: whole(b.layers, layers),
            });
        }
        let mut ops = Vec::new();
        let mut written = Vec::new();
        for &(i, usage, mips, layers) in &accesses[s] {
            let subs = (mips.0..mips.0 + mips.1)
                .flat_map(|m| (layers.0..layers.0 + layers.1).map(move |l| (m, l)));
            let write = fg_graph::graph::usage_writes(usage);
            let read =
                reads_data(usage).then(|| {
                    let expected =
                        subs.clone()
                            .map(|(m, l)| {
                                let writer = last_writer.get(&(i, m, l))?;
                                Some(*memo.entry((*writer, i, m, l)).or_insert_with(|| {
                                    checksum(&instances[i].shape, *writer, m, l)
                                }))
                            })
                            .try_fold(0u32, |sum, c| c.map(|c| sum.wrapping_add(c)));
                    reads.push(Read {
                        submission: s,
                        instance: i,
                        usage,
                        expected,
                    });
                    reads.len() - 1
                });
            if write {
                written.extend(subs.map(|(m, l)| (i, m, l)));
            }
            ops.push(Op {
                instance: i,
                usage,
                mips,
                layers,
                read,
                write,
            });
        }
        for key in written {
            last_writer.insert(key, seed);
        }
        submissions.push(Submission {
            index: s,
            pass: submission.pass.clone(),
            frame: submission.frame,
            queue: submission.queue.clone(),
            waits: submission.waits.clone(),
            signal: submission.signal,
            seed,
            barriers,
            ops,
        });
    }
    Ok(Plan {
        name: schedule.name.clone(),
        format: schedule.format.clone(),
        instances,
        heaps: schedule.heaps.clone(),
        submissions,
        reads,
    })
}

/// Whether a usage's kernel reads the data (and so has a checksum).
pub fn reads_data(usage: Usage) -> bool {
    matches!(
        usage,
        Usage::Sampled
            | Usage::StorageRead
            | Usage::StorageReadWrite
            | Usage::DepthRead
            | Usage::Uniform
            | Usage::CopySrc
            | Usage::Present
    )
}

fn checksum(shape: &Shape, seed: u32, mip: u32, layer: u32) -> u32 {
    let (w, h) = shape.extent(mip);
    match shape {
        Shape::Texture { .. } => pattern::texture_checksum(seed, mip, layer, w, h),
        Shape::Buffer { .. } => pattern::buffer_checksum(seed, w),
    }
}

fn instance(graph: &Graph, r: &contract::Resource) -> Result<Instance, String> {
    let id = graph.resource_by_name(&r.resource).ok_or_else(|| {
        format!(
            "instance {} is of resource '{}', which the frame does not declare (is the schedule of another frame?)",
            r.id, r.resource
        )
    })?;
    let resource = graph.resource(id);
    let shape = match &resource.kind {
        ResourceKind::Texture(t) => Shape::Texture {
            format: format(t.format.name).ok_or_else(|| {
                format!(
                    "{}: format {} is not modelled by the exercise (modelled: 8-bit unorm, 16/32-bit float, uint, depth16unorm, depth32float)",
                    r.id, t.format.name
                )
            })?,
            width: t.width,
            height: t.height,
            mips: t.mips,
            layers: t.layers,
        },
        ResourceKind::Buffer { bytes } => Shape::Buffer { bytes: *bytes },
    };
    Ok(Instance {
        id: r.id.clone(),
        shape,
        lifetime: resource.lifetime,
        bytes: r.bytes,
        placement: r.heap.zip(r.offset),
        usages: Vec::new(),
    })
}

/// Per instance, the placed instances whose bytes it takes over: same heap, overlapping
/// ranges, all accesses before its first. (Overlapping instances alive together are not
/// predecessors: that is the broken placement the run must catch.)
fn memory_predecessors(instances: &[Instance], span: &[(usize, usize)]) -> Vec<Vec<usize>> {
    instances
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let Some((heap, offset)) = a.placement else {
                return Vec::new();
            };
            instances
                .iter()
                .enumerate()
                .filter(|&(j, b)| {
                    j != i
                        && b.placement.is_some_and(|(h, o)| {
                            h == heap && o < offset + a.bytes && offset < o + b.bytes
                        })
                        && span[j].1 < span[i].0
                })
                .map(|(j, _)| j)
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use fg_graph::{Options, compile, synth, validate::validate};

    fn fan_chain() -> (Graph, contract::Schedule) {
        let mut desc = synth::fan_chain(3);
        for r in &mut desc.resources {
            if let fg_graph::desc::ResourceDesc::Texture(t) = r {
                t.size = fg_graph::desc::SizeDesc::Absolute(16, 8);
            }
        }
        let graph = validate(&desc, &Default::default()).unwrap();
        let schedule =
            contract::from_schedule(&graph, &compile(&graph, &Options::default()).unwrap());
        (graph, schedule)
    }

    #[test]
    fn every_barrier_and_access_of_the_schedule_is_planned_and_nothing_else() {
        let (graph, schedule) = fan_chain();
        let plan = plan(&graph, &schedule).unwrap();
        for (p, s) in plan.submissions.iter().zip(&schedule.submissions) {
            assert_eq!(p.barriers.len(), s.barriers.len());
            assert_eq!(p.ops.len(), s.accesses.len());
            assert_eq!(p.waits, s.waits);
        }
    }

    #[test]
    fn every_read_of_fan_chain_expects_the_checksum_of_its_last_writer() {
        let (graph, schedule) = fan_chain();
        let plan = plan(&graph, &schedule).unwrap();
        assert!(!plan.reads.is_empty());
        for read in &plan.reads {
            let inst = &plan.instances[read.instance];
            // The last writer of the instance before the read, found by a plain scan.
            let writer = schedule.submissions[..read.submission]
                .iter()
                .rev()
                .find(|s| s.accesses.iter().any(|a| a.instance == inst.id && a.write))
                .expect("fan/chain writes before it reads");
            let (w, h) = inst.shape.extent(0);
            let seed = pattern::seed(&writer.pass, writer.frame);
            assert_eq!(
                read.expected,
                Some(pattern::texture_checksum(seed, 0, 0, w, h))
            );
        }
    }

    #[test]
    fn an_aliased_instance_waits_for_the_stages_of_the_one_it_replaces() {
        let (graph, schedule) = fan_chain();
        let plan = plan(&graph, &schedule).unwrap();
        // Some transient takes over another's bytes in fan/chain, so some undefined barrier
        // has a source scope, and every fresh one has none.
        let scoped = plan
            .submissions
            .iter()
            .flat_map(|s| &s.barriers)
            .filter(|b| b.src.layout == vk::ImageLayout::UNDEFINED)
            .filter(|b| !b.src.stages.is_empty())
            .count();
        assert!(scoped > 0);
        let frame0_first = &plan.submissions[0].barriers;
        assert!(frame0_first.iter().all(|b| b.src.stages.is_empty()));
    }

    #[test]
    fn a_schedule_naming_an_unknown_instance_is_refused_with_its_name() {
        let (graph, mut schedule) = fan_chain();
        schedule.submissions[0].accesses[0].instance = "nonesuch@0".into();
        let message = plan(&graph, &schedule).unwrap_err();
        assert!(message.contains("nonesuch@0"), "{message}");
    }

    #[test]
    fn formats_the_exercise_cannot_model_are_refused_not_guessed() {
        assert!(format("rgba16float").is_some());
        assert!(format("depth24plus").is_none());
        assert!(format("rg11b10ufloat").is_none());
    }
}
