//! A target's memory model: the bytes and alignment a driver needs for each resource
//! descriptor, so that heaps and offsets are planned with the target's sizes instead of the
//! contract's formula (`width x height x bytes per texel` per mip; a buffer's size).
//!
//! A driver may need more than the formula: lavapipe pads every mip level to a height
//! multiple of 4, and real GPUs add tiling and compression metadata that depend on the usages
//! too. So a descriptor is what `vkGetDeviceImageMemoryRequirements` /
//! `vkGetDeviceBufferMemoryRequirements` take: a texture's format, extent, mips, layers and
//! usages; a buffer's size and usages. The usages are those of the resource's accesses by
//! live passes, the same union an executor creates the resource with.
//!
//! The file form is JSON (`fgc exercise --write-memory-model` writes it from the driver,
//! `fgc compile --memory-model` reads it):
//!
//! ```json
//! { "format": "fgc-memory-model/1", "target": "llvmpipe (LLVM 15.0.7, 256 bits)",
//!   "textures": [ { "format": "rgba16float", "width": 960, "height": 540, "mips": 5,
//!                   "layers": 1, "usages": ["sampled", "storage_write"],
//!                   "bytes": 5570560, "alignment": 4096 } ],
//!   "buffers": [ { "size": 65536, "usages": ["storage_read"], "bytes": 65536,
//!                  "alignment": 64 } ] }
//! ```
//!
//! A compile with a model needs an entry for every descriptor the frame uses (a missing one
//! is an error naming it: no silent fall-back to the formula).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::desc::Usage;
use crate::error::{ErrorKind, GraphError};
use crate::graph::{ALL_USAGES, Graph, ResourceKind, usage_name};

pub const FORMAT: &str = "fgc-memory-model/1";

/// The alignment every placement keeps at least (the contract's 256-byte offsets).
pub const BASE_ALIGNMENT: u64 = 256;

/// The largest alignment (4 GiB) and bytes (1 PiB) a model may give: far above any driver's,
/// and low enough that heap arithmetic never overflows.
pub const MAX_ALIGNMENT: u64 = 1 << 32;
pub const MAX_BYTES: u64 = 1 << 50;

/// A set of usages, one bit per [`ALL_USAGES`] entry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Usages(u16);

impl Usages {
    pub fn insert(&mut self, usage: Usage) {
        self.0 |= 1 << ALL_USAGES.iter().position(|&u| u == usage).unwrap_or(0);
    }

    pub fn iter(self) -> impl Iterator<Item = Usage> {
        ALL_USAGES
            .into_iter()
            .enumerate()
            .filter(move |(k, _)| self.0 & (1 << k) != 0)
            .map(|(_, u)| u)
    }

    fn names(self) -> Vec<String> {
        self.iter().map(|u| usage_name(u).to_string()).collect()
    }

    fn from_names(names: &[String]) -> Result<Usages, String> {
        let mut set = Usages::default();
        for name in names {
            let usage = ALL_USAGES
                .into_iter()
                .find(|&u| usage_name(u) == name)
                .ok_or_else(|| format!("unknown usage \"{name}\""))?;
            set.insert(usage);
        }
        Ok(set)
    }
}

/// What a target's size depends on: what the driver's requirement queries take.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Descriptor {
    Texture {
        /// The wgpu name, as in the frame description.
        format: String,
        width: u32,
        height: u32,
        mips: u32,
        layers: u32,
        usages: Usages,
    },
    Buffer {
        size: u64,
        usages: Usages,
    },
}

impl Descriptor {
    /// A resource's descriptor, created with `usages`.
    pub fn of(kind: &ResourceKind, usages: Usages) -> Descriptor {
        match kind {
            ResourceKind::Texture(t) => Descriptor::Texture {
                format: t.format.name.to_string(),
                width: t.width,
                height: t.height,
                mips: t.mips,
                layers: t.layers,
                usages,
            },
            ResourceKind::Buffer { bytes } => Descriptor::Buffer {
                size: *bytes,
                usages,
            },
        }
    }
}

impl std::fmt::Display for Descriptor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Descriptor::Texture {
                format,
                width,
                height,
                mips,
                layers,
                usages,
            } => write!(
                f,
                "texture {format} {width}x{height}, {mips} mip(s), {layers} layer(s), usages [{}]",
                usages.names().join(", ")
            ),
            Descriptor::Buffer { size, usages } => write!(
                f,
                "buffer of {size} bytes, usages [{}]",
                usages.names().join(", ")
            ),
        }
    }
}

/// What the target needs for one descriptor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Need {
    pub bytes: u64,
    /// A power of two.
    pub alignment: u64,
}

impl Need {
    /// The alignment a placement keeps: the target's, and at least [`BASE_ALIGNMENT`].
    pub fn placement_alignment(self) -> u64 {
        self.alignment.max(BASE_ALIGNMENT)
    }
}

/// A target's model: its name and what it needs per descriptor.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MemoryModel {
    /// The device (and driver) the sizes came from.
    pub target: String,
    pub needs: BTreeMap<Descriptor, Need>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    format: String,
    target: String,
    #[serde(default)]
    textures: Vec<TextureEntry>,
    #[serde(default)]
    buffers: Vec<BufferEntry>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TextureEntry {
    format: String,
    width: u32,
    height: u32,
    mips: u32,
    layers: u32,
    usages: Vec<String>,
    bytes: u64,
    alignment: u64,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct BufferEntry {
    size: u64,
    usages: Vec<String>,
    bytes: u64,
    alignment: u64,
}

impl MemoryModel {
    pub fn new(target: impl Into<String>) -> MemoryModel {
        MemoryModel {
            target: target.into(),
            needs: BTreeMap::new(),
        }
    }

    /// Reads the JSON form; every entry checked (a known usage and format, bytes above zero,
    /// a power-of-two alignment, no descriptor twice). Errors name the entry.
    pub fn from_json(text: &str) -> Result<MemoryModel, String> {
        let file: File = serde_json::from_str(text)
            .map_err(|e| format!("line {}, column {}: {e}", e.line(), e.column()))?;
        if file.format != FORMAT {
            return Err(format!(
                "format \"{}\" is not \"{FORMAT}\", the memory model this fgc reads",
                file.format
            ));
        }
        let mut model = MemoryModel::new(file.target);
        let entries = file.textures.into_iter().enumerate().map(|(k, t)| {
            let at = format!("textures[{k}]");
            let descriptor = match crate::texel::lookup(&t.format) {
                None => Err(format!("unknown format \"{}\"", t.format)),
                Some(_) if t.width == 0 || t.height == 0 || t.mips == 0 || t.layers == 0 => {
                    Err("width, height, mips and layers must be at least 1".to_string())
                }
                Some(f) => Usages::from_names(&t.usages).map(|usages| Descriptor::Texture {
                    format: f.name.to_string(),
                    width: t.width,
                    height: t.height,
                    mips: t.mips,
                    layers: t.layers,
                    usages,
                }),
            };
            (at, descriptor, t.bytes, t.alignment)
        });
        let buffers = file.buffers.into_iter().enumerate().map(|(k, b)| {
            let descriptor = Usages::from_names(&b.usages).map(|usages| Descriptor::Buffer {
                size: b.size,
                usages,
            });
            (format!("buffers[{k}]"), descriptor, b.bytes, b.alignment)
        });
        for (at, descriptor, bytes, alignment) in entries.chain(buffers) {
            let descriptor = descriptor.map_err(|e| format!("{at}: {e}"))?;
            model
                .insert(descriptor, Need { bytes, alignment })
                .map_err(|e| format!("{at}: {e}"))?;
        }
        Ok(model)
    }

    /// Adds one descriptor's need, checked as [`MemoryModel::from_json`] checks entries.
    pub fn insert(&mut self, descriptor: Descriptor, need: Need) -> Result<(), String> {
        if need.bytes == 0 || need.bytes > MAX_BYTES {
            return Err(format!(
                "{descriptor}: bytes {} must be from 1 to 2^50",
                need.bytes
            ));
        }
        if !need.alignment.is_power_of_two() || need.alignment > MAX_ALIGNMENT {
            return Err(format!(
                "{descriptor}: alignment {} is not a power of two up to 2^32",
                need.alignment
            ));
        }
        if self.needs.insert(descriptor.clone(), need).is_some() {
            return Err(format!("{descriptor} is listed twice"));
        }
        Ok(())
    }

    /// The JSON form, entries in descriptor order.
    pub fn to_json(&self) -> String {
        let mut file = File {
            format: FORMAT.to_string(),
            target: self.target.clone(),
            textures: Vec::new(),
            buffers: Vec::new(),
        };
        for (descriptor, need) in &self.needs {
            match descriptor {
                Descriptor::Texture {
                    format,
                    width,
                    height,
                    mips,
                    layers,
                    usages,
                } => file.textures.push(TextureEntry {
                    format: format.clone(),
                    width: *width,
                    height: *height,
                    mips: *mips,
                    layers: *layers,
                    usages: usages.names(),
                    bytes: need.bytes,
                    alignment: need.alignment,
                }),
                Descriptor::Buffer { size, usages } => file.buffers.push(BufferEntry {
                    size: *size,
                    usages: usages.names(),
                    bytes: need.bytes,
                    alignment: need.alignment,
                }),
            }
        }
        serde_json::to_string_pretty(&file).expect("a memory model serialises") + "\n"
    }

    /// Per resource of `graph`, what the target needs (None for a resource no live pass
    /// accesses); an error lists every descriptor the model lacks.
    pub fn needs_of(&self, graph: &Graph, live: &[bool]) -> Result<Vec<Option<Need>>, GraphError> {
        let descriptors = descriptors(graph, live);
        let mut missing = Vec::new();
        let needs = descriptors
            .iter()
            .enumerate()
            .map(|(r, d)| {
                let d = d.as_ref()?;
                let need = self.needs.get(d).copied();
                if need.is_none() {
                    missing.push(format!("'{}': {d}", graph.resources[r].name));
                }
                need
            })
            .collect();
        if missing.is_empty() {
            return Ok(needs);
        }
        Err(GraphError::new(
            ErrorKind::MemoryModel,
            format!(
                "the memory model of '{}' has no entry for {} resource(s): {}",
                self.target,
                missing.len(),
                missing.join("; ")
            ),
        )
        .help(
            "query the target's model for this frame: fgc exercise FRAME --write-memory-model FILE",
        ))
    }
}

/// Per resource of `graph`, its descriptor: the usages are those of its accesses by live
/// passes (None where no live pass accesses it).
pub fn descriptors(graph: &Graph, live: &[bool]) -> Vec<Option<Descriptor>> {
    let mut usages: Vec<Option<Usages>> = vec![None; graph.resources.len()];
    for (p, pass) in graph.passes.iter().enumerate() {
        if !live[p] {
            continue;
        }
        for a in &graph.accesses[pass.access_range()] {
            usages[a.resource.index()]
                .get_or_insert_default()
                .insert(a.usage);
        }
    }
    graph
        .resources
        .iter()
        .zip(usages)
        .map(|(r, usages)| Some(Descriptor::of(&r.kind, usages?)))
        .collect()
}

/// The distinct descriptors of a frame's scheduled resources: what a model for it must list.
pub fn frame_descriptors(graph: &Graph) -> Vec<Descriptor> {
    let live = crate::stages::cull::cull(graph);
    let mut all: Vec<Descriptor> = descriptors(graph, &live).into_iter().flatten().collect();
    all.sort();
    all.dedup();
    all
}

/// A model for the frame's descriptors from `need` per descriptor (a target described by a
/// rule rather than queried; tests), each need checked as [`MemoryModel::insert`] does.
pub fn model_from_rule(
    target: &str,
    graph: &Graph,
    need: impl Fn(&Descriptor) -> Need,
) -> Result<MemoryModel, String> {
    let mut model = MemoryModel::new(target);
    for d in frame_descriptors(graph) {
        let n = need(&d);
        model.insert(d, n)?;
    }
    Ok(model)
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: &str = r#"{ "format": "fgc-memory-model/1", "target": "test gpu",
        "textures": [ { "format": "Rgba16Float", "width": 8, "height": 6, "mips": 2,
                        "layers": 1, "usages": ["storage_write", "sampled"],
                        "bytes": 1024, "alignment": 4096 } ],
        "buffers": [ { "size": 64, "usages": ["uniform"], "bytes": 256, "alignment": 64 } ] }"#;

    #[test]
    fn a_model_reads_its_entries_and_writes_them_back_the_same() {
        let model = MemoryModel::from_json(MODEL).unwrap();
        assert_eq!(model.target, "test gpu");
        let mut usages = Usages::default();
        usages.insert(Usage::Sampled);
        usages.insert(Usage::StorageWrite);
        let texture = Descriptor::Texture {
            format: "rgba16float".to_string(),
            width: 8,
            height: 6,
            mips: 2,
            layers: 1,
            usages,
        };
        let need = model.needs[&texture];
        assert_eq!((need.bytes, need.alignment), (1024, 4096));
        assert_eq!(need.placement_alignment(), 4096);
        let buffer = model.needs.values().find(|n| n.alignment == 64).unwrap();
        assert_eq!(buffer.placement_alignment(), 256);
        let again = MemoryModel::from_json(&model.to_json()).unwrap();
        assert_eq!(again, model);
        // Usages are written in the table's order, whatever order they were read in.
        assert!(
            model
                .to_json()
                .contains("\"sampled\",\n        \"storage_write\"")
        );
    }

    #[test]
    fn a_bad_model_is_refused_with_the_entry_named() {
        let bad = |from: &str, to: &str| {
            assert!(MODEL.contains(from), "{from}");
            MemoryModel::from_json(&MODEL.replace(from, to)).unwrap_err()
        };
        assert!(bad("fgc-memory-model/1", "fgc-memory-model/9").contains("format"));
        assert!(bad("Rgba16Float", "rgba99").contains("textures[0]: unknown format"));
        assert!(bad("\"sampled\"", "\"sampeld\"").contains("unknown usage \"sampeld\""));
        assert!(bad("\"alignment\": 4096", "\"alignment\": 3000").contains("power of two"));
        assert!(bad("\"bytes\": 256", "\"bytes\": 0").contains("buffers[0]"));
        assert!(bad("\"alignment\": 64", "\"alignment\": 8589934592").contains("up to 2^32"));
        assert!(bad("\"mips\": 2", "\"mips\": 0").contains("at least 1"));
        assert!(bad("\"layers\": 1,", "\"layers\": 1, \"tiling\": 1,").contains("unknown field"));
        let twice = MODEL.replace(
            "\"buffers\": [ {",
            "\"buffers\": [ { \"size\": 64, \"usages\": [\"uniform\"], \"bytes\": 256, \"alignment\": 64 }, {",
        );
        assert!(
            MemoryModel::from_json(&twice)
                .unwrap_err()
                .contains("listed twice")
        );
    }

    fn graph() -> Graph {
        let source = r#"Frame(
            name: "m", resolution: (8, 6),
            resources: [
                Texture(name: "chain", format: "rgba16float", size: Relative(1.0), mips: 2),
                Texture(name: "out", format: "rgba8unorm", size: Relative(1.0)),
                Buffer(name: "unused", bytes: 64),
            ],
            passes: [
                Pass(name: "a", kind: "k", writes: [(resource: "chain", usage: StorageWrite)]),
                Pass(name: "b", kind: "k", reads: [(resource: "chain", usage: Sampled)],
                     writes: [(resource: "out", usage: ColorAttachment)]),
                Pass(name: "culled", kind: "k",
                     writes: [(resource: "unused", usage: StorageWrite)]),
            ],
            outputs: ["out"],
        )"#;
        let (desc, map) = crate::parse::parse(source).unwrap();
        crate::validate::validate(&desc, &map).unwrap()
    }

    #[test]
    fn descriptors_carry_the_live_usages_and_a_missing_one_is_named() {
        let graph = graph();
        let all = frame_descriptors(&graph);
        // The culled pass's buffer is not among them; the chain's usages are both passes'.
        assert_eq!(all.len(), 2, "{all:?}");
        assert!(all.iter().any(|d| d.to_string()
            == "texture rgba16float 8x6, 2 mip(s), 1 layer(s), usages [sampled, storage_write]"));
        let mut model = MemoryModel::from_json(MODEL).unwrap();
        let live = crate::stages::cull::cull(&graph);
        let needs = model.needs_of(&graph, &live);
        let error = needs.unwrap_err();
        assert_eq!(error.kind, ErrorKind::MemoryModel);
        assert!(
            error
                .message
                .contains("1 resource(s): 'out': texture rgba8unorm 8x6"),
            "{}",
            error.message
        );
        let out = all
            .iter()
            .find(|d| d.to_string().contains("rgba8unorm"))
            .unwrap();
        model
            .insert(
                out.clone(),
                Need {
                    bytes: 300,
                    alignment: 1,
                },
            )
            .unwrap();
        let needs = model.needs_of(&graph, &live).unwrap();
        assert_eq!(needs[0].map(|n| n.bytes), Some(1024));
        assert_eq!(needs[1].map(|n| n.bytes), Some(300));
        assert_eq!(needs[2], None);
    }
}
