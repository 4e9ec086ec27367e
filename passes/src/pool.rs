//! Texture pooling: which physical texture each texture instance of a schedule uses.
//!
//! wgpu cannot place two textures in one allocation, so the best a pooled backend can do is share
//! whole textures of one descriptor between transient instances whose lifetimes (first to last
//! submission, on the serial queue) do not overlap. Sorting by first use and reusing the texture
//! that was freed first colours the interval graph optimally: per descriptor, exactly as many
//! textures as are ever live at once. History, Persistent and Imported instances keep their own.

use std::cmp::Reverse;
use std::collections::{BTreeMap, BinaryHeap};

use fg_graph::desc::Usage;
use fg_graph::graph::{Graph, ResourceKind, Texture};
use fg_graph::schedule::{InstanceId, Schedule};

/// What pooling keys on: textures with equal descriptors are interchangeable.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TextureKey {
    pub format: &'static str,
    pub width: u32,
    pub height: u32,
    pub mips: u32,
    pub layers: u32,
}

impl TextureKey {
    pub fn of(texture: &Texture) -> TextureKey {
        TextureKey {
            format: texture.format.name,
            width: texture.width,
            height: texture.height,
            mips: texture.mips,
            layers: texture.layers,
        }
    }
}

/// One physical texture of the plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedTexture {
    pub key: TextureKey,
    pub bytes: u64,
    /// Every usage of every instance that uses it.
    pub usages: Vec<Usage>,
    /// The instances that use it, in first-use order.
    pub instances: Vec<InstanceId>,
    pub transient: bool,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct TexturePlan {
    /// Index into `textures` per schedule instance; `None` for buffers.
    pub texture_of: Vec<Option<usize>>,
    pub textures: Vec<PlannedTexture>,
}

impl TexturePlan {
    /// Bytes of the pooled transient textures.
    pub fn transient_bytes(&self) -> u64 {
        self.textures
            .iter()
            .filter(|t| t.transient)
            .map(|t| t.bytes)
            .sum()
    }

    pub fn total_bytes(&self) -> u64 {
        self.textures.iter().map(|t| t.bytes).sum()
    }
}

/// Plans the physical textures of `schedule`. With `no_alias`, every instance gets its own.
pub fn plan_textures(graph: &Graph, schedule: &Schedule, no_alias: bool) -> TexturePlan {
    let mut plan = TexturePlan {
        texture_of: vec![None; schedule.instances.len()],
        textures: Vec::new(),
    };
    let mut by_key: BTreeMap<TextureKey, Vec<InstanceId>> = BTreeMap::new();
    for (index, instance) in schedule.instances.iter().enumerate() {
        let resource = graph.resource(instance.resource);
        let ResourceKind::Texture(texture) = &resource.kind else {
            continue;
        };
        let id = InstanceId(index as u32);
        if resource.is_transient() && !no_alias {
            by_key.entry(TextureKey::of(texture)).or_default().push(id);
        } else {
            plan.texture_of[index] = Some(plan.textures.len());
            plan.textures.push(PlannedTexture {
                key: TextureKey::of(texture),
                bytes: instance.bytes,
                usages: Vec::new(),
                instances: vec![id],
                transient: resource.is_transient(),
            });
        }
    }
    for (key, mut instances) in by_key {
        instances.sort_by_key(|id| (schedule.instance(*id).first, id.0));
        // (last submission, texture index) of the textures in use, soonest free on top.
        let mut busy: BinaryHeap<Reverse<(usize, usize)>> = BinaryHeap::new();
        let mut free: Vec<usize> = Vec::new();
        for id in instances {
            let instance = schedule.instance(id);
            while let Some(Reverse((last, texture))) = busy.peek().copied() {
                if last >= instance.first {
                    break;
                }
                busy.pop();
                free.push(texture);
            }
            let texture = free.pop().unwrap_or_else(|| {
                plan.textures.push(PlannedTexture {
                    key: key.clone(),
                    bytes: instance.bytes,
                    usages: Vec::new(),
                    instances: Vec::new(),
                    transient: true,
                });
                plan.textures.len() - 1
            });
            plan.textures[texture].instances.push(id);
            plan.texture_of[id.index()] = Some(texture);
            busy.push(Reverse((instance.last, texture)));
        }
    }
    for access in schedule.accesses.items() {
        if let Some(texture) = plan.texture_of[access.instance.index()] {
            let usages = &mut plan.textures[texture].usages;
            if !usages.contains(&access.usage) {
                usages.push(access.usage);
            }
        }
    }
    plan
}

/// The per-descriptor optimum: for each descriptor, the most transient instances live at one
/// submission, times the descriptor's size; summed.
pub fn pooled_optimum_bytes(graph: &Graph, schedule: &Schedule) -> u64 {
    let mut by_key: BTreeMap<TextureKey, (u64, Vec<(usize, usize)>)> = BTreeMap::new();
    for instance in &schedule.instances {
        let resource = graph.resource(instance.resource);
        if let (ResourceKind::Texture(texture), true) = (&resource.kind, resource.is_transient()) {
            let entry = by_key
                .entry(TextureKey::of(texture))
                .or_insert((instance.bytes, Vec::new()));
            entry.1.push((instance.first, instance.last));
        }
    }
    by_key
        .values()
        .map(|(bytes, intervals)| {
            let most_live = (0..schedule.submissions.len())
                .map(|s| {
                    intervals
                        .iter()
                        .filter(|(first, last)| *first <= s && s <= *last)
                        .count()
                })
                .max()
                .unwrap_or(0);
            bytes * most_live as u64
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn compile(src: &str, no_alias: bool) -> fg_graph::Compiled {
        let options = fg_graph::Options {
            no_alias,
            ..Default::default()
        };
        fg_graph::compile_source("t.ron", src, &options).unwrap()
    }

    /// a -> p1 -> t1 -> p2 -> t2 -> p3 -> t3 -> p4 -> out: t1 and t3 can share, t2 cannot.
    const CHAIN: &str = r#"Frame(name: "chain", resolution: (16, 16), outputs: ["out"],
        resources: [
            Texture(name: "t1", format: "rgba8unorm"), Texture(name: "t2", format: "rgba8unorm"),
            Texture(name: "t3", format: "rgba8unorm"), Texture(name: "d", format: "depth32float"),
            Texture(name: "out", format: "rgba8unorm", lifetime: Imported),
        ],
        passes: [
            Pass(name: "p1", kind: "k", writes: [(resource: "t1", usage: StorageWrite)]),
            Pass(name: "p2", kind: "k", reads: [(resource: "t1", usage: Sampled)], writes: [(resource: "t2", usage: StorageWrite)]),
            Pass(name: "p3", kind: "k", reads: [(resource: "t2", usage: Sampled)], writes: [(resource: "t3", usage: StorageWrite), (resource: "d", usage: DepthWrite)]),
            Pass(name: "p4", kind: "k", reads: [(resource: "t3", usage: Sampled), (resource: "d", usage: DepthRead)], writes: [(resource: "out", usage: CopyDst)]),
        ])"#;

    #[test]
    fn pooling_reaches_the_per_descriptor_optimum() {
        let c = compile(CHAIN, false);
        let plan = plan_textures(&c.graph, &c.schedule, false);
        assert_eq!(
            plan.transient_bytes(),
            pooled_optimum_bytes(&c.graph, &c.schedule)
        );
        let colour = plan
            .textures
            .iter()
            .filter(|t| t.transient && t.key.format == "rgba8unorm")
            .count();
        assert_eq!(
            colour, 2,
            "t1 and t3 share one texture, t2 has its own: {plan:#?}"
        );
        assert_eq!(
            plan.textures.iter().filter(|t| !t.transient).count(),
            1,
            "the imported output"
        );
    }

    #[test]
    fn no_two_instances_of_one_texture_are_live_at_once() {
        let c = compile(CHAIN, false);
        let plan = plan_textures(&c.graph, &c.schedule, false);
        for texture in &plan.textures {
            for pair in texture.instances.windows(2) {
                assert!(c.schedule.instance(pair[0]).last < c.schedule.instance(pair[1]).first);
            }
        }
    }

    #[test]
    fn no_alias_gives_every_instance_its_own_texture() {
        let c = compile(CHAIN, true);
        let plan = plan_textures(&c.graph, &c.schedule, true);
        let textures = c
            .schedule
            .instances
            .iter()
            .filter(|i| c.graph.resource(i.resource).is_texture())
            .count();
        assert_eq!(plan.textures.len(), textures);
    }
}
