//! Synthetic frame descriptions for benchmarks and property tests.
//!
//! - [`fan_chain`]: the fan/chain family the benchmarks compare peers on: a G-buffer, six fan
//!   passes (three on async compute), a combine, a chain of `L` passes with half-resolution
//!   scratch, a dead pass, and the final output. L = 10 gives 20 passes and 30 textures.
//! - [`random`]: random valid frames (acyclic by construction) with both queues, every
//!   lifetime, mip and layer ranges, chains of writers, last-frame History reads, side effects and
//!   dead passes; up to tens of thousands of passes.
//! - [`long_lived`]: random frames whose transients live long: each output is read by passes
//!   up to a dozen passes later, mip chains are built one mip per pass and read whole, and a
//!   History resource is written at the end, where the next frame reads it. The shape where heaps
//!   hold many instances at once.

use crate::desc::{
    AccessDesc, BufferDesc, FrameDesc, Lifetime, PassDesc, Queue, ResourceDesc, SizeDesc,
    TextureDesc, Usage,
};

fn texture(name: &str, format: &str, size: SizeDesc, lifetime: Lifetime) -> ResourceDesc {
    ResourceDesc::Texture(TextureDesc {
        name: name.into(),
        format: format.into(),
        size,
        mips: 1,
        layers: 1,
        lifetime,
    })
}

fn access(resource: &str, usage: Usage) -> AccessDesc {
    AccessDesc {
        resource: resource.into(),
        usage,
        mips: None,
        layers: None,
        previous: false,
    }
}

fn pass(name: &str, queue: Queue, reads: Vec<AccessDesc>, writes: Vec<AccessDesc>) -> PassDesc {
    PassDesc {
        name: name.into(),
        kind: name.into(),
        queue,
        reads,
        writes,
        params: None,
        side_effect: false,
    }
}

/// The fan/chain graph with a chain of `chain` passes (see the module docs).
pub fn fan_chain(chain: usize) -> FrameDesc {
    let full = SizeDesc::Absolute(1920, 1080);
    let half = SizeDesc::Absolute(960, 540);
    let mut resources = vec![
        texture("albedo", "rgba8unorm", full, Lifetime::Transient),
        texture("normal", "rgba16float", full, Lifetime::Transient),
        texture("depth", "depth32float", full, Lifetime::Transient),
    ];
    let mut passes = vec![pass(
        "gbuffer",
        Queue::Graphics,
        vec![],
        vec![
            access("albedo", Usage::ColorAttachment),
            access("normal", Usage::ColorAttachment),
            access("depth", Usage::DepthWrite),
        ],
    )];
    let fan_inputs: [&[&str]; 6] = [
        &["depth"],
        &["normal", "depth"],
        &["albedo", "normal"],
        &["albedo"],
        &["normal"],
        &["albedo", "depth"],
    ];
    for (i, inputs) in fan_inputs.iter().enumerate() {
        let out = format!("fan{i}_out");
        resources.push(texture(&out, "rgba16float", full, Lifetime::Transient));
        let (queue, write) = if i < 3 {
            (Queue::AsyncCompute, Usage::StorageWrite)
        } else {
            (Queue::Graphics, Usage::ColorAttachment)
        };
        let reads = inputs.iter().map(|r| access(r, Usage::Sampled)).collect();
        passes.push(pass(
            &format!("fan{i}"),
            queue,
            reads,
            vec![access(&out, write)],
        ));
    }
    resources.push(texture(
        "combined",
        "rgba16float",
        full,
        Lifetime::Transient,
    ));
    passes.push(pass(
        "combine",
        Queue::Graphics,
        (0..6)
            .map(|i| access(&format!("fan{i}_out"), Usage::Sampled))
            .collect(),
        vec![access("combined", Usage::ColorAttachment)],
    ));
    let mut previous = "combined".to_string();
    let mut scratch: Option<String> = None;
    for i in 0..chain {
        let out = format!("chain{i}");
        resources.push(texture(&out, "rgba16float", full, Lifetime::Transient));
        let mut reads = vec![access(&previous, Usage::Sampled)];
        if let Some(s) = &scratch {
            reads.push(access(s, Usage::Sampled));
        }
        let mut writes = vec![access(&out, Usage::ColorAttachment)];
        scratch = None;
        if i + 1 < chain {
            let s = format!("scratch{i}");
            resources.push(texture(&s, "r32float", half, Lifetime::Transient));
            writes.push(access(&s, Usage::ColorAttachment));
            scratch = Some(s);
        }
        passes.push(pass(&format!("chain{i}"), Queue::Graphics, reads, writes));
        previous = out;
    }
    passes.push(pass(
        "dead",
        Queue::Graphics,
        vec![access("combined", Usage::Sampled)],
        vec![],
    ));
    resources.push(texture("final", "rgba8unorm", full, Lifetime::Transient));
    passes.push(pass(
        "final",
        Queue::Graphics,
        vec![
            access(&previous, Usage::Sampled),
            access("albedo", Usage::Sampled),
        ],
        vec![access("final", Usage::ColorAttachment)],
    ));
    FrameDesc {
        name: format!("fan_chain_{chain}"),
        resolution: (1920, 1080),
        frames_in_flight: 1,
        outputs: vec!["final".into()],
        resources,
        passes,
        inputs: Default::default(),
    }
}

/// SplitMix64: small, fast, and good enough to shape graphs.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `0..n` (n > 0).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    pub fn chance(&mut self, p: f64) -> bool {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
}

/// Shape of a random frame.
#[derive(Clone, Copy, Debug)]
pub struct RandomSpec {
    pub passes: usize,
    pub seed: u64,
    pub frames_in_flight: u32,
    /// Probability that a pass runs on async compute.
    pub async_compute: f64,
    /// How many recent resources a pass picks its inputs from (locality of the DAG).
    pub window: usize,
}

impl RandomSpec {
    pub fn new(passes: usize, seed: u64) -> RandomSpec {
        RandomSpec {
            passes,
            seed,
            frames_in_flight: 2,
            async_compute: 0.3,
            window: 24,
        }
    }
}

struct Made {
    name: String,
    buffer: bool,
    depth: bool,
    mips: u32,
    layers: u32,
    lifetime: Lifetime,
    /// Per mip: written yet, and read yet (a read mip takes no more writers: see the IR rules).
    written: Vec<bool>,
    read: Vec<bool>,
}

/// A random buffer (256 bytes to 1 MiB) or texture (depth where `depth`, else one of three
/// colour formats; full, half or a fixed 256-tall size) of both random shapes.
fn random_resource(
    rng: &mut Rng,
    name: &str,
    buffer: bool,
    depth: bool,
    mips: u32,
    layers: u32,
    lifetime: Lifetime,
) -> ResourceDesc {
    let size = match rng.below(3) {
        0 => SizeDesc::Relative(1.0),
        1 => SizeDesc::Relative(0.5),
        _ => SizeDesc::Absolute(256 << rng.below(3), 256),
    };
    if buffer {
        ResourceDesc::Buffer(BufferDesc {
            name: name.into(),
            bytes: 256 * (1 + rng.below(4096) as u64),
            lifetime,
        })
    } else {
        ResourceDesc::Texture(TextureDesc {
            name: name.into(),
            format: if depth {
                "depth32float"
            } else {
                ["rgba8unorm", "rgba16float", "r32float"][rng.below(3)]
            }
            .into(),
            size,
            mips,
            layers,
            lifetime,
        })
    }
}

/// A random valid frame. Each pass reads a few mips or whole resources written by earlier
/// passes (or last frame's History copy), and writes new resources or extends a writer chain
/// on a mip nobody has read yet, so the graph is acyclic by construction.
pub fn random(spec: &RandomSpec) -> FrameDesc {
    let mut rng = Rng::new(spec.seed);
    let mut made: Vec<Made> = Vec::new();
    let mut passes = Vec::with_capacity(spec.passes);
    let mut resources = Vec::new();
    for index in 0..spec.passes {
        let queue = if rng.chance(spec.async_compute) {
            Queue::AsyncCompute
        } else {
            Queue::Graphics
        };
        let compute = queue == Queue::AsyncCompute;
        let mut reads: Vec<AccessDesc> = Vec::new();
        let mut writes: Vec<AccessDesc> = Vec::new();
        let mut touched: Vec<(usize, u32)> = Vec::new();
        let lo = made.len().saturating_sub(spec.window);
        for _ in 0..rng.below(4) {
            if made.len() == lo {
                break;
            }
            let r = lo + rng.below(made.len() - lo);
            let m = &made[r];
            let previous = m.lifetime == Lifetime::History && rng.chance(0.4);
            let written: Vec<u32> = (0..m.mips).filter(|&k| m.written[k as usize]).collect();
            if written.is_empty() && !previous {
                continue;
            }
            let mip = if m.mips > 1 && !written.is_empty() {
                Some(written[rng.below(written.len())])
            } else {
                None
            };
            let key = (r, mip.unwrap_or(u32::MAX));
            if touched.iter().any(|&(tr, _)| tr == r) {
                continue;
            }
            let usage = read_usage(&mut rng, m.buffer, m.depth, compute);
            touched.push(key);
            if !previous {
                match mip {
                    Some(k) => made[r].read[k as usize] = true,
                    None => made[r].read.iter_mut().for_each(|x| *x = true),
                }
            }
            let layers = (made[r].layers > 1 && rng.chance(0.5))
                .then(|| (rng.below(made[r].layers as usize) as u32, 1));
            reads.push(AccessDesc {
                resource: made[r].name.clone(),
                usage,
                mips: mip.map(|k| (k, 1)),
                layers,
                previous,
            });
        }
        // Extend a writer chain: an earlier resource's mip that nobody has read yet.
        if rng.chance(0.25) && made.len() > lo {
            let r = lo + rng.below(made.len() - lo);
            let free: Vec<u32> = (0..made[r].mips)
                .filter(|&k| !made[r].read[k as usize])
                .collect();
            if !free.is_empty()
                && !touched.iter().any(|&(tr, _)| tr == r)
                && (!made[r].depth || !compute)
            {
                let k = free[rng.below(free.len())];
                let usage = write_usage(&mut rng, made[r].buffer, made[r].depth, compute);
                made[r].written[k as usize] = true;
                touched.push((r, k));
                writes.push(AccessDesc {
                    resource: made[r].name.clone(),
                    usage,
                    mips: (made[r].mips > 1).then_some((k, 1)),
                    layers: None,
                    previous: false,
                });
            }
        }
        for _ in 0..1 + rng.below(2) {
            let name = format!("r{}", made.len());
            let buffer = rng.chance(0.15);
            let depth = !buffer && !compute && rng.chance(0.1);
            let lifetime = match rng.below(20) {
                0 => Lifetime::Persistent,
                1 | 2 => Lifetime::History,
                3 => Lifetime::Imported,
                _ => Lifetime::Transient,
            };
            let (mips, layers) = if !buffer && rng.chance(0.2) {
                (3, 1 + rng.below(3) as u32)
            } else {
                (1, 1)
            };
            resources.push(random_resource(
                &mut rng, &name, buffer, depth, mips, layers, lifetime,
            ));
            writes.push(AccessDesc {
                resource: name.clone(),
                usage: write_usage(&mut rng, buffer, depth, compute),
                mips: None,
                layers: None,
                previous: false,
            });
            made.push(Made {
                name,
                buffer,
                depth,
                mips,
                layers,
                lifetime,
                written: vec![true; mips as usize],
                read: vec![false; mips as usize],
            });
        }
        passes.push(PassDesc {
            name: format!("p{index}"),
            kind: "synthetic".into(),
            queue,
            reads,
            writes,
            params: None,
            side_effect: rng.chance(0.02),
        });
    }
    // Outputs: a few of the last resources, so the tail is live and earlier dead ends are culled.
    let outputs = made.iter().rev().take(3).map(|m| m.name.clone()).collect();
    FrameDesc {
        name: format!("random_{}_{}", spec.passes, spec.seed),
        resolution: (1280, 720),
        frames_in_flight: spec.frames_in_flight,
        outputs,
        resources,
        passes,
        inputs: Default::default(),
    }
}

/// Passes after its writer within which an output of [`long_lived`] is read.
pub const LONG_LIVED_REACH: usize = 12;

/// A read of a [`long_lived`] output, due at a later pass.
#[derive(Clone, Copy)]
enum Due {
    /// The whole resource (every mip written).
    Whole(usize),
    /// The next step of a mip chain: read mip k - 1, write mip k.
    ChainStep(usize, u32),
}

/// A random valid frame with long-lived transients (see the module docs). Every output is
/// read by one to three passes up to [`LONG_LIVED_REACH`] passes later (reads are scheduled
/// when it is made, so the graph is acyclic by construction); one pass in ten starts a mip
/// chain of 4 to 7 mips, one mip per later pass, read whole once complete; the last pass writes
/// `history`, which it and a few passes of the second half read as last frame's copy.
pub fn long_lived(spec: &RandomSpec) -> FrameDesc {
    struct Output {
        name: String,
        buffer: bool,
        depth: bool,
        mips: u32,
    }
    let mut rng = Rng::new(spec.seed);
    let mut outputs: Vec<Output> = Vec::new();
    let mut resources = Vec::new();
    let mut passes = Vec::with_capacity(spec.passes);
    let mut due: Vec<Vec<Due>> = vec![Vec::new(); spec.passes + 1];
    let schedule_reads = |rng: &mut Rng, due: &mut Vec<Vec<Due>>, from: usize, r: usize| {
        for _ in 0..1 + rng.below(3) {
            let at = (from + 1 + rng.below(LONG_LIVED_REACH)).min(spec.passes.saturating_sub(1));
            if at > from {
                due[at].push(Due::Whole(r));
            }
        }
    };
    resources.push(texture(
        "history",
        "rgba16float",
        SizeDesc::Relative(1.0),
        Lifetime::History,
    ));
    for index in 0..spec.passes {
        let last = index + 1 == spec.passes;
        let queue = if !last && rng.chance(spec.async_compute) {
            Queue::AsyncCompute
        } else {
            Queue::Graphics
        };
        let compute = queue == Queue::AsyncCompute;
        let mut reads: Vec<AccessDesc> = Vec::new();
        let mut writes: Vec<AccessDesc> = Vec::new();
        let mut touched: Vec<usize> = Vec::new();
        // Last frame's history is read at the end (as TAA does) and now and then in the
        // frame's second half, so the next frame's first half may overlap this one's end.
        if last || (2 * index >= spec.passes && rng.chance(0.01)) {
            reads.push(AccessDesc {
                previous: true,
                ..access("history", Usage::Sampled)
            });
        }
        for d in std::mem::take(&mut due[index]) {
            let r = match d {
                Due::Whole(r) | Due::ChainStep(r, _) => r,
            };
            let o = &outputs[r];
            // A pass touches a resource once.
            if touched.contains(&r) {
                continue;
            }
            touched.push(r);
            let usage = read_usage(&mut rng, o.buffer, o.depth, compute);
            match d {
                Due::Whole(_) => reads.push(access(&o.name, usage)),
                Due::ChainStep(_, k) => {
                    reads.push(AccessDesc {
                        mips: Some((k - 1, 1)),
                        ..access(&o.name, usage)
                    });
                    writes.push(AccessDesc {
                        mips: Some((k, 1)),
                        ..access(&o.name, write_usage(&mut rng, false, false, compute))
                    });
                    if k + 1 < o.mips {
                        due[index + 1 + rng.below(3).min(spec.passes - index - 1)]
                            .push(Due::ChainStep(r, k + 1));
                    } else {
                        schedule_reads(&mut rng, &mut due, index, r);
                    }
                }
            }
        }
        let made = if last { 0 } else { 1 + rng.below(2) };
        for _ in 0..made {
            let r = outputs.len();
            let name = format!("t{r}");
            let chain = !compute && rng.chance(0.1) && index + 2 < spec.passes;
            let buffer = !chain && rng.chance(0.15);
            let depth = !buffer && !chain && !compute && rng.chance(0.1);
            let mips = if chain { 4 + rng.below(4) as u32 } else { 1 };
            resources.push(random_resource(
                &mut rng,
                &name,
                buffer,
                depth,
                mips,
                1,
                Lifetime::Transient,
            ));
            writes.push(AccessDesc {
                mips: chain.then_some((0, 1)),
                ..access(&name, write_usage(&mut rng, buffer, depth, compute))
            });
            if chain {
                due[index + 1].push(Due::ChainStep(r, 1));
            } else {
                schedule_reads(&mut rng, &mut due, index, r);
            }
            outputs.push(Output {
                name,
                buffer,
                depth,
                mips,
            });
        }
        if last {
            writes.push(access("history", Usage::ColorAttachment));
            resources.push(texture(
                "final",
                "rgba8unorm",
                SizeDesc::Relative(1.0),
                Lifetime::Transient,
            ));
            writes.push(access("final", Usage::ColorAttachment));
        }
        passes.push(PassDesc {
            name: format!("p{index}"),
            kind: "synthetic".into(),
            queue,
            reads,
            writes,
            params: None,
            side_effect: false,
        });
    }
    FrameDesc {
        name: format!("long_lived_{}_{}", spec.passes, spec.seed),
        resolution: (1280, 720),
        frames_in_flight: spec.frames_in_flight,
        outputs: if spec.passes > 0 {
            vec!["final".into(), "history".into()]
        } else {
            Vec::new()
        },
        resources,
        passes,
        inputs: Default::default(),
    }
}

fn read_usage(rng: &mut Rng, buffer: bool, depth: bool, compute: bool) -> Usage {
    let options: &[Usage] = match (buffer, depth, compute) {
        (true, _, true) => &[Usage::StorageRead, Usage::Uniform, Usage::CopySrc],
        (true, _, false) => &[
            Usage::StorageRead,
            Usage::Uniform,
            Usage::Vertex,
            Usage::Index,
            Usage::Indirect,
        ],
        (false, true, true) => &[Usage::Sampled, Usage::CopySrc],
        (false, true, false) => &[Usage::Sampled, Usage::DepthRead],
        (false, false, _) => &[Usage::Sampled, Usage::StorageRead, Usage::CopySrc],
    };
    options[rng.below(options.len())]
}

fn write_usage(rng: &mut Rng, buffer: bool, depth: bool, compute: bool) -> Usage {
    let options: &[Usage] = match (buffer, depth, compute) {
        (true, _, _) => &[Usage::StorageWrite, Usage::StorageReadWrite, Usage::CopyDst],
        (false, true, _) => &[Usage::DepthWrite],
        (false, false, true) => &[Usage::StorageWrite, Usage::StorageReadWrite, Usage::CopyDst],
        (false, false, false) => &[Usage::ColorAttachment, Usage::StorageWrite, Usage::CopyDst],
    };
    options[rng.below(options.len())]
}
