//! The validated frame graph: the IR every compile stage reads.
//!
//! A [`Graph`] is built once by [`crate::validate`] and never changes; later stages index it
//! without checks (every id in it is in range, every name resolved, every range in bounds).
//!
//! # The rules the IR states
//!
//! **Sub-resources.** A texture has `mips x layers` sub-resources, indexed `mip * layers + layer`;
//! a buffer has one. Hazards, states and dependencies are tracked per sub-resource, so a pass may
//! read mip 2 and write mip 3 of one texture. A pass touches each sub-resource at most once.
//!
//! **Versions and dependencies within a frame** (held in [`Graph::deps`]), per sub-resource,
//! by declaration order, as in Unreal's RDG and Frostbite's frame graph: every write makes a
//! new version, and a read sees the version its place in the file gives it.
//! - the passes that write it run in declaration order (each writer after the previous one: an
//!   attachment may load, a storage write may cover part of it);
//! - a pass that only reads it sees the last writer declared before it, and runs after that
//!   writer; the next writer runs after it (a write-after-read dependency), so the read gets
//!   that version even where both share memory;
//! - a read declared before every writer sees what the sub-resource held before the frame's
//!   writes: last frame's contents for a Persistent, Imported or History resource (the next
//!   writer again runs after it). A transient holds nothing before its first write, so such a
//!   read sees the frame's last writer, as if it were declared after it: files may list
//!   passes in any order;
//! - a `previous` read sees last frame's last writer of its History copy.
//!
//! A file whose readers all come after their writers therefore means what it did when every
//! read saw its sub-resource's final contents; [`crate::versions::changed_reads`] names the
//! reads that differ. Everything else follows from the data, and a cycle is an error that
//! names every pass on it.
//!
//! **Lifetimes and instances.** A `Transient` resource has one instance per frame; it starts
//! undefined, must be written before it is read, and may share memory with other transients.
//! `Persistent` and `Imported` resources have one instance shared by every frame: frame f+1's
//! first writer runs after frame f's last access, and its reads declared before every writer
//! after frame f's last writer. A Persistent resource holds only what its writers wrote, so
//! one that is read must have a writer (an Imported one need not). A `History` resource has two instances:
//! frame f writes copy `f % 2` and may read (with `previous: true`) last frame's copy
//! `(f + 1) % 2`. History, Persistent and Imported memory never aliases.
//!
//! **Queues.** A pass runs on the queue it names. Async-compute passes may not use graphics-only
//! usages (attachments, vertex and index buffers); they may present. Each queue runs frame f's
//! passes before frame f+1's.

use std::ops::Range;

use crate::desc::{Lifetime, Queue, Usage};
pub use crate::name::Name;
use crate::texel::TexelFormat;

/// Index of a pass in [`Graph::passes`] (declaration order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct PassId(pub u32);

/// Index of a resource in [`Graph::resources`] (declaration order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ResourceId(pub u32);

impl PassId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

impl ResourceId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Byte range in the source text, for error reports.
pub type Span = Range<usize>;

#[derive(Clone, Debug)]
pub struct Graph {
    pub name: String,
    pub resolution: (u32, u32),
    pub frames_in_flight: u32,
    pub resources: Vec<Resource>,
    pub passes: Vec<Pass>,
    /// Every pass's accesses, pass after pass ([`Pass::access_range`] says where each pass's
    /// lie; [`Graph::accesses_of`] reads them): one list, not one allocation per pass.
    pub accesses: Vec<Access>,
    pub outputs: Vec<ResourceId>,
    /// Dependencies between passes, deduplicated, sorted by `(to, from)`.
    pub deps: Vec<Dep>,
    /// Every sub-resource each pass touches, sorted by (resource, sub-resource, pass; a pass's
    /// own touches of one sub-resource in its access order): the
    /// index cull and unroll walk instead of re-expanding access ranges.
    pub touches: Vec<Touch>,
    /// Where each resource's touches start in `touches` (one more entry than resources), so
    /// that [`Graph::touches_of`] is a slice, not a search.
    pub touch_start: Vec<u32>,
    /// The frame's shared inputs, with the spans of their fields (for errors the pass library
    /// reports about them).
    pub inputs: Inputs,
}

/// The `inputs` section as written, and where: the pass library reads it, the stages never do.
#[derive(Clone, Debug, Default)]
pub struct Inputs {
    pub values: crate::desc::InputsDesc,
    pub spans: crate::parse::ItemSpans,
}

impl Inputs {
    /// The span of field `name`'s value, of the whole section when the field is not written,
    /// or `0..0` when the frame has no `inputs`.
    pub fn span(&self, name: &str) -> Span {
        self.spans.field(name)
    }

    /// The files the frame reads besides itself, as written (the scene): what a tool that
    /// rebuilds on a change watches.
    pub fn files(&self) -> impl Iterator<Item = &str> {
        self.values.scene.as_deref().into_iter()
    }
}

/// One pass touching one sub-resource.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Touch {
    pub resource: ResourceId,
    pub sub: u32,
    pub pass: PassId,
    pub kind: TouchKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TouchKind {
    Write,
    Read,
    /// A read of last frame's History copy.
    Previous,
}

/// Builds [`Graph::touches`]: generated pass by pass, then bucketed by resource (counting
/// sort) and, within a resource of several sub-resources, stably sorted by sub-resource, so
/// passes stay in declaration order. Returns the touches and where each resource's start.
/// O(touches), three allocations.
pub fn touches(
    resources: &[Resource],
    passes: &[Pass],
    accesses: &[Access],
) -> (Vec<Touch>, Vec<u32>) {
    let mut start = vec![0u32; resources.len() + 1];
    for access in accesses {
        start[access.resource.index() + 1] += access.mips.1 * access.layers.1;
    }
    for r in 0..resources.len() {
        start[r + 1] += start[r];
    }
    let filler = Touch {
        resource: ResourceId(0),
        sub: 0,
        pass: PassId(0),
        kind: TouchKind::Read,
    };
    let mut touches = vec![filler; start[resources.len()] as usize];
    // Each resource's start serves as its cursor while filling (no second array); the
    // advanced cursors are the next resources' starts, shifted back after.
    for (index, pass) in passes.iter().enumerate() {
        for access in &accesses[pass.access_range()] {
            let kind = if access.previous {
                TouchKind::Previous
            } else if access.is_write() {
                TouchKind::Write
            } else {
                TouchKind::Read
            };
            let r = access.resource.index();
            for sub in access.subresources(resources[r].layers()) {
                touches[start[r] as usize] = Touch {
                    resource: access.resource,
                    sub: sub as u32,
                    pass: PassId(index as u32),
                    kind,
                };
                start[r] += 1;
            }
        }
    }
    start.copy_within(..resources.len(), 1);
    start[0] = 0;
    for (r, resource) in resources.iter().enumerate() {
        if resource.subresource_count() > 1 {
            touches[start[r] as usize..start[r + 1] as usize].sort_by_key(|t| t.sub);
        }
    }
    (touches, start)
}

/// Runs of `touches` with one (resource, sub-resource), in order.
pub fn per_subresource(touches: &[Touch]) -> impl Iterator<Item = &[Touch]> {
    touches.chunk_by(|a, b| a.resource == b.resource && a.sub == b.sub)
}

#[derive(Clone, Debug)]
pub struct Resource {
    pub name: Name,
    pub kind: ResourceKind,
    pub lifetime: Lifetime,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ResourceKind {
    Texture(Texture),
    Buffer { bytes: u64 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    /// One of [`crate::texel::FORMATS`], by reference: a texture is a row of every
    /// resource table, and the format's copy was a quarter of it.
    pub format: &'static TexelFormat,
    pub width: u32,
    pub height: u32,
    pub mips: u32,
    pub layers: u32,
}

impl Texture {
    /// Sum over mips of width x height x bytes per texel x layers.
    pub fn bytes(&self) -> u64 {
        (0..self.mips)
            .map(|mip| {
                let w = (self.width >> mip).max(1) as u64;
                let h = (self.height >> mip).max(1) as u64;
                w * h * self.format.bytes_per_texel as u64 * self.layers as u64
            })
            .sum()
    }
}

impl Resource {
    pub fn bytes(&self) -> u64 {
        match &self.kind {
            ResourceKind::Texture(t) => t.bytes(),
            ResourceKind::Buffer { bytes } => *bytes,
        }
    }

    pub fn mips(&self) -> u32 {
        match &self.kind {
            ResourceKind::Texture(t) => t.mips,
            ResourceKind::Buffer { .. } => 1,
        }
    }

    pub fn layers(&self) -> u32 {
        match &self.kind {
            ResourceKind::Texture(t) => t.layers,
            ResourceKind::Buffer { .. } => 1,
        }
    }

    pub fn subresource_count(&self) -> usize {
        (self.mips() * self.layers()) as usize
    }

    pub fn is_texture(&self) -> bool {
        matches!(self.kind, ResourceKind::Texture(_))
    }

    /// Instances per unrolled schedule that do not depend on the frame count.
    pub fn is_transient(&self) -> bool {
        self.lifetime == Lifetime::Transient
    }
}

#[derive(Clone, Debug)]
pub struct Pass {
    pub name: Name,
    pub kind: Name,
    pub queue: Queue,
    /// `(start, end)` of this pass's accesses in [`Graph::accesses`] (reads then writes, in
    /// the order the description lists them); [`Graph::accesses_of`] reads them.
    pub access_bounds: (u32, u32),
    /// Boxed: most passes have none, and the pass table stays a quarter smaller.
    pub params: Option<Box<Params>>,
    pub side_effect: bool,
    pub span: Span,
}

impl Pass {
    /// The indices of this pass's accesses in [`Graph::accesses`].
    pub fn access_range(&self) -> Range<usize> {
        self.access_bounds.0 as usize..self.access_bounds.1 as usize
    }
}

/// A pass's `params`, kept as the RON text the user wrote so that the pass implementation can
/// deserialise its own typed parameters and report errors at the file's line and column.
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    pub text: String,
    /// Byte offset of `text` in the source file.
    pub offset: usize,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Access {
    pub resource: ResourceId,
    pub usage: Usage,
    /// Mips accessed, resolved: `(base, count)`.
    pub mips: (u32, u32),
    /// Layers accessed, resolved: `(base, count)`.
    pub layers: (u32, u32),
    /// Reads last frame's copy of a History resource.
    pub previous: bool,
    pub span: Span,
}

impl Access {
    pub fn is_write(&self) -> bool {
        usage_writes(self.usage)
    }

    /// Sub-resource indices covered, for a resource with `layer_count` layers, mip-major.
    pub fn subresources(&self, layer_count: u32) -> impl Iterator<Item = usize> + use<> {
        subresource_rectangle(self.mips, self.layers, layer_count)
    }
}

/// Sub-resource indices `mip * layer_count + layer` of a `(base, count)` mips x layers
/// rectangle, mip-major. One counter over the rectangle, so the usual single sub-resource is
/// one step (a nested `flat_map` is not).
pub fn subresource_rectangle(
    (mip_base, mip_count): (u32, u32),
    (layer_base, layers): (u32, u32),
    layer_count: u32,
) -> impl Iterator<Item = usize> {
    let start = (mip_base * layer_count + layer_base) as usize;
    let (layers, stride) = (layers as usize, layer_count as usize);
    (0..mip_count as usize * layers).map(move |k| {
        if layers == 1 {
            start + k * stride
        } else {
            start + (k / layers) * stride + k % layers
        }
    })
}

/// `to` runs after `from`. `previous` dependencies cross a frame (a read of last frame's History
/// copy); they order nothing within a frame, only across frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Dep {
    pub to: PassId,
    pub from: PassId,
    pub previous: bool,
}

/// Whether a usage writes: `storage_write storage_read_write color_attachment depth_write copy_dst`.
pub fn usage_writes(usage: Usage) -> bool {
    matches!(
        usage,
        Usage::StorageWrite
            | Usage::StorageReadWrite
            | Usage::ColorAttachment
            | Usage::DepthWrite
            | Usage::CopyDst
    )
}

/// The schedule's snake_case name of a usage.
pub fn usage_name(usage: Usage) -> &'static str {
    match usage {
        Usage::Sampled => "sampled",
        Usage::StorageRead => "storage_read",
        Usage::StorageWrite => "storage_write",
        Usage::StorageReadWrite => "storage_read_write",
        Usage::ColorAttachment => "color_attachment",
        Usage::DepthWrite => "depth_write",
        Usage::DepthRead => "depth_read",
        Usage::Uniform => "uniform",
        Usage::Vertex => "vertex",
        Usage::Index => "index",
        Usage::Indirect => "indirect",
        Usage::CopySrc => "copy_src",
        Usage::CopyDst => "copy_dst",
        Usage::Present => "present",
    }
}

pub const ALL_USAGES: [Usage; 14] = [
    Usage::Sampled,
    Usage::StorageRead,
    Usage::StorageWrite,
    Usage::StorageReadWrite,
    Usage::ColorAttachment,
    Usage::DepthWrite,
    Usage::DepthRead,
    Usage::Uniform,
    Usage::Vertex,
    Usage::Index,
    Usage::Indirect,
    Usage::CopySrc,
    Usage::CopyDst,
    Usage::Present,
];

/// Parses a snake_case usage name (the schedule's spelling).
pub fn usage_from_name(name: &str) -> Option<Usage> {
    ALL_USAGES.iter().copied().find(|u| usage_name(*u) == name)
}

pub fn queue_name(queue: Queue) -> &'static str {
    match queue {
        Queue::Graphics => "graphics",
        Queue::AsyncCompute => "compute",
    }
}

pub fn lifetime_name(lifetime: Lifetime) -> &'static str {
    match lifetime {
        Lifetime::Transient => "transient",
        Lifetime::Persistent => "persistent",
        Lifetime::History => "history",
        Lifetime::Imported => "imported",
    }
}

/// Queue index in the schedule's `queues` list.
pub fn queue_index(queue: Queue) -> usize {
    match queue {
        Queue::Graphics => 0,
        Queue::AsyncCompute => 1,
    }
}

impl Graph {
    pub fn pass(&self, id: PassId) -> &Pass {
        &self.passes[id.index()]
    }

    /// A pass's accesses: reads then writes, in the order the description lists them.
    pub fn accesses_of(&self, id: PassId) -> &[Access] {
        &self.accesses[self.pass(id).access_range()]
    }

    pub fn resource(&self, id: ResourceId) -> &Resource {
        &self.resources[id.index()]
    }

    pub fn pass_by_name(&self, name: &str) -> Option<PassId> {
        self.passes
            .iter()
            .position(|p| p.name == name)
            .map(|i| PassId(i as u32))
    }

    /// The touches of one resource, sorted by (sub-resource, pass).
    pub fn touches_of(&self, resource: ResourceId) -> &[Touch] {
        let r = resource.index();
        &self.touches[self.touch_start[r] as usize..self.touch_start[r + 1] as usize]
    }

    pub fn resource_by_name(&self, name: &str) -> Option<ResourceId> {
        self.resources
            .iter()
            .position(|r| r.name == name)
            .map(|i| ResourceId(i as u32))
    }
}
