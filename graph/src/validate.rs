//! [`FrameDesc`] to [`Graph`]: resolve names, check every rule of the format, derive dependencies.
//!
//! All errors are collected, not just the first, each at the span the [`SourceMap`] gives it.
//! Dependency derivation (and so the cycle check) runs only once names and ranges are sound.

use std::collections::HashMap;
use std::collections::hash_map::Entry;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use crate::desc::{AccessDesc, FrameDesc, Lifetime, Queue, ResourceDesc, SizeDesc, Usage};
use crate::error::{ErrorKind as K, GraphError};
use crate::graph::{
    Access, Graph, Name, Params, Pass, Resource, ResourceId, ResourceKind, Texture, Touch,
    TouchKind, per_subresource, queue_name, touches, usage_name, usage_writes,
};
use crate::parse::SourceMap;
use crate::texel;

mod dependencies;
use dependencies::{check_acyclic, derive_deps};

pub const MAX_FRAMES_IN_FLIGHT: u32 = 4;
pub const MAX_TEXTURE_SIZE: u32 = 16384;
pub const MAX_LAYERS: u32 = 2048;

/// Validates a description. `map` gives spans (use `SourceMap::default()` for a description built in code).
pub fn validate(desc: &FrameDesc, map: &SourceMap) -> Result<Graph, Vec<GraphError>> {
    let mut errors = Vec::new();
    check_frame(desc, map, &mut errors);
    // The graph's tables are allocated before the name index, which validation frees: a
    // block freed below them stays a hole in the heap, and the compile's larger peak then
    // reaches further into fresh pages.
    let tables = Tables::for_desc(desc);
    let by_name = NameIndex::new(desc.resources.iter().map(ResourceDesc::name));
    for (first, again) in by_name.duplicates() {
        let name = desc.resources[again].name();
        errors.push(duplicate(
            "resource",
            name,
            map.resource(first).field("name"),
            map.resource(again).field("name"),
        ));
    }
    let resources = resolve_resources(desc, map, tables.resources, &mut errors);
    let (passes, accesses) = resolve_passes(
        desc,
        map,
        &resources,
        &by_name,
        (tables.passes, tables.accesses),
        &mut errors,
    );
    let outputs = resolve_outputs(desc, map, &by_name, &mut errors);
    if !errors.is_empty() {
        return Err(errors);
    }
    let (touches, touch_start) = touches(&resources, &passes, &accesses);
    check_reads_have_writers(&resources, (&passes, &accesses), &touches, &mut errors);
    check_outputs_written(
        desc,
        map,
        &resources,
        (&touches, &touch_start),
        &outputs,
        &mut errors,
    );
    let deps = derive_deps(&resources, &touches);
    check_acyclic(&resources, (&passes, &accesses), &deps, &mut errors);
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(Graph {
        name: desc.name.clone(),
        resolution: desc.resolution,
        frames_in_flight: desc.frames_in_flight,
        resources,
        passes,
        accesses,
        outputs,
        deps,
        touches,
        touch_start,
    })
}

/// The graph's per-item tables, empty, sized for a description.
struct Tables {
    resources: Vec<Resource>,
    passes: Vec<Pass>,
    accesses: Vec<Access>,
}

impl Tables {
    fn for_desc(desc: &FrameDesc) -> Tables {
        let listed_accesses = desc
            .passes
            .iter()
            .map(|p| p.reads.len() + p.writes.len())
            .sum();
        Tables {
            resources: Vec::with_capacity(desc.resources.len()),
            passes: Vec::with_capacity(desc.passes.len()),
            accesses: Vec::with_capacity(listed_accesses),
        }
    }
}

fn check_frame(desc: &FrameDesc, map: &SourceMap, errors: &mut Vec<GraphError>) {
    if desc.frames_in_flight == 0 || desc.frames_in_flight > MAX_FRAMES_IN_FLIGHT {
        errors.push(
            GraphError::new(K::BadFrame, format!("frames_in_flight is {}", desc.frames_in_flight))
                .at(map.field("frames_in_flight"), "out of range")
                .help(format!("use 1 (frames run back to back) up to {MAX_FRAMES_IN_FLIGHT}; 2 lets async post overlap the next frame")),
        );
    }
    let (w, h) = desc.resolution;
    if w == 0 || h == 0 || w > MAX_TEXTURE_SIZE || h > MAX_TEXTURE_SIZE {
        errors.push(
            GraphError::new(K::BadFrame, format!("resolution {w}x{h} is out of range"))
                .at(map.field("resolution"), "here")
                .help(format!("width and height must be 1..={MAX_TEXTURE_SIZE}")),
        );
    }
}

/// Names to indices, hashed with [`NameHasher`] (names are short; SipHash's strength buys nothing here).
struct NameIndex<'a> {
    map: HashMap<&'a str, u32, BuildHasherDefault<NameHasher>>,
    /// Each later definition of a name with the index of its first: `(first, again)`.
    duplicates: Vec<(usize, usize)>,
}

impl<'a> NameIndex<'a> {
    fn new(names: impl ExactSizeIterator<Item = &'a str>) -> Self {
        let mut map = HashMap::with_capacity_and_hasher(names.len(), BuildHasherDefault::default());
        let mut duplicates = Vec::new();
        for (index, name) in names.enumerate() {
            // One hash per name: the entry both finds a duplicate and inserts a new name.
            match map.entry(name) {
                Entry::Occupied(first) => duplicates.push((*first.get() as usize, index)),
                Entry::Vacant(slot) => {
                    slot.insert(index as u32);
                }
            }
        }
        NameIndex { map, duplicates }
    }

    fn get(&self, name: &str) -> Option<ResourceId> {
        self.map.get(name).map(|&id| ResourceId(id))
    }

    fn duplicates(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.duplicates.iter().copied()
    }

    fn names(&self) -> impl Iterator<Item = &'a str> + '_ {
        self.map.keys().copied()
    }
}

/// Each later definition of a name with the index of its first, `(first, again)`, in order of
/// `again`. For names that are only checked, never looked up (pass names): sorting their
/// hashes, and comparing names only where hashes agree, costs less than filling a hash map.
fn duplicate_names<T>(items: &[T], name: impl Fn(&T) -> &str) -> Vec<(usize, usize)> {
    // Each name's hash with its index in the low bits: sorted, equal names are neighbours,
    // in index order. Bits of the hash shifted out only make more neighbours to compare.
    let index_bits = usize::BITS - items.len().leading_zeros();
    let mut packed: Vec<u64> = items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let mut hasher = NameHasher::default();
            name(item).hash(&mut hasher);
            hasher.finish().checked_shl(index_bits).unwrap_or(0) | i as u64
        })
        .collect();
    packed.sort_unstable();
    let index = |p: u64| (p & ((1u64 << index_bits) - 1)) as usize;
    let mut duplicates = Vec::new();
    for group in packed.chunk_by(|a, b| a >> index_bits == b >> index_bits) {
        for (k, &again) in group.iter().enumerate().skip(1) {
            let again = index(again);
            if let Some(&first) = group[..k]
                .iter()
                .find(|&&p| name(&items[index(p)]) == name(&items[again]))
            {
                duplicates.push((index(first), again));
            }
        }
    }
    duplicates.sort_unstable_by_key(|&(_, again)| again);
    duplicates
}

/// Hashes a name eight bytes at a time (FxHash's step: rotate, xor, multiply): byte-at-a-time
/// FNV was most of the cost of resolving every access's resource name.
#[derive(Default)]
struct NameHasher(u64);

impl NameHasher {
    fn add(&mut self, word: u64) {
        self.0 = (self.0.rotate_left(5) ^ word).wrapping_mul(0x517c_c1b7_2722_0a95);
    }
}

impl Hasher for NameHasher {
    /// The multiply leaves the low bits weak for short, similar names (`r1`, `r2`, ...), and
    /// hashbrown takes its bucket from the low bits and its tag from the high: mix them all
    /// (SplitMix64's finaliser).
    fn finish(&self) -> u64 {
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for chunk in &mut chunks {
            self.add(u64::from_le_bytes(chunk.try_into().expect("eight bytes")));
        }
        // The tail in one word, read with (overlapping) loads only: copying it byte by byte
        // into a zeroed word stalls the load that reads the word back.
        let tail = chunks.remainder();
        let n = tail.len();
        let u32_at = |i: usize| u32::from_le_bytes(tail[i..i + 4].try_into().expect("four bytes"));
        let word = match n {
            0 => return,
            4.. => u32_at(0) as u64 | (u32_at(n - 4) as u64) << 32,
            _ => tail[0] as u64 | (tail[n / 2] as u64) << 8 | (tail[n - 1] as u64) << 16,
        };
        self.add(word ^ (n as u64) << 56);
    }

    /// `str` hashing ends with one `0xff` byte: one step, not a call to `write`.
    fn write_u8(&mut self, byte: u8) {
        self.add(byte as u64);
    }
}

/// The format names, alphabetically, for the unknown-format help.
fn format_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = texel::FORMATS.iter().map(|f| f.name).collect();
    names.sort_unstable();
    names
}

fn duplicate(
    what: &str,
    name: &str,
    first: std::ops::Range<usize>,
    again: std::ops::Range<usize>,
) -> GraphError {
    GraphError::new(
        K::DuplicateName,
        format!("{what} '{name}' is defined twice"),
    )
    .at(again, "defined again here")
    .at(first, "first defined here")
    .help(format!("{what} names must be unique; rename one of them"))
}

/// Fills `resources` (empty, sized) from the description.
fn resolve_resources(
    desc: &FrameDesc,
    map: &SourceMap,
    mut resources: Vec<Resource>,
    errors: &mut Vec<GraphError>,
) -> Vec<Resource> {
    for (index, res) in desc.resources.iter().enumerate() {
        let spans = map.resource(index);
        let name = res.name();
        let (kind, lifetime) = match res {
            ResourceDesc::Texture(t) => {
                let format = texel::lookup(&t.format).unwrap_or_else(|| {
                    errors.push(
                        GraphError::new(
                            K::UnknownFormat,
                            format!("texture '{name}' has unknown format \"{}\"", t.format),
                        )
                        .at(spans.field("format"), "not a texture format")
                        .help(format!(
                            "use a wgpu format name: {}",
                            format_names().join(", ")
                        )),
                    );
                    // Any format does once the error is reported; the alphabetically first
                    // keeps any later message about this texture as it always read.
                    texel::FORMATS
                        .iter()
                        .min_by_key(|f| f.name)
                        .expect("formats exist")
                });
                let (width, height) = match t.size {
                    SizeDesc::Absolute(w, h) => (w, h),
                    SizeDesc::Relative(s) if s.is_finite() && s > 0.0 && s <= 16.0 => {
                        let scale = |v: u32| ((v as f64 * s as f64).ceil() as u32).max(1);
                        (scale(desc.resolution.0), scale(desc.resolution.1))
                    }
                    SizeDesc::Relative(s) => {
                        errors.push(
                            GraphError::new(K::BadSize, format!("texture '{name}' has scale {s}"))
                                .at(spans.field("size"), "not a usable scale")
                                .help("Relative(scale) needs a finite scale in (0, 16]; 0.5 is half resolution"),
                        );
                        (1, 1)
                    }
                };
                if width == 0
                    || height == 0
                    || width > MAX_TEXTURE_SIZE
                    || height > MAX_TEXTURE_SIZE
                {
                    errors.push(
                        GraphError::new(
                            K::BadSize,
                            format!("texture '{name}' is {width}x{height}"),
                        )
                        .at(spans.field("size"), "out of range")
                        .help(format!("width and height must be 1..={MAX_TEXTURE_SIZE}")),
                    );
                }
                let max_mips = 32 - width.max(height).max(1).leading_zeros();
                if t.mips == 0 || t.mips > max_mips {
                    errors.push(
                        GraphError::new(
                            K::BadSize,
                            format!("texture '{name}' has {} mips", t.mips),
                        )
                        .at(spans.field("mips"), "out of range")
                        .help(format!(
                            "a {width}x{height} texture has 1..={max_mips} mips"
                        )),
                    );
                }
                if t.layers == 0 || t.layers > MAX_LAYERS {
                    errors.push(
                        GraphError::new(
                            K::BadSize,
                            format!("texture '{name}' has {} layers", t.layers),
                        )
                        .at(spans.field("layers"), "out of range")
                        .help(format!("use 1..={MAX_LAYERS} layers")),
                    );
                }
                let texture = Texture {
                    format,
                    width,
                    height,
                    mips: t.mips.clamp(1, 32),
                    layers: t.layers.max(1),
                };
                (ResourceKind::Texture(texture), t.lifetime)
            }
            ResourceDesc::Buffer(b) => {
                if b.bytes == 0 {
                    errors.push(
                        GraphError::new(K::BadSize, format!("buffer '{name}' has 0 bytes"))
                            .at(spans.field("bytes"), "empty")
                            .help("give the buffer's size in bytes"),
                    );
                }
                (ResourceKind::Buffer { bytes: b.bytes }, b.lifetime)
            }
        };
        // The name is set in place (see `Name::set`).
        resources.push(Resource {
            name: Name::EMPTY,
            kind,
            lifetime,
            span: spans.field("name"),
        });
        resources.last_mut().expect("just pushed").name.set(name);
    }
    resources
}

fn resolve_passes(
    desc: &FrameDesc,
    map: &SourceMap,
    resources: &[Resource],
    by_name: &NameIndex,
    (mut passes, mut accesses): (Vec<Pass>, Vec<Access>),
    errors: &mut Vec<GraphError>,
) -> (Vec<Pass>, Vec<Access>) {
    for (first, again) in duplicate_names(&desc.passes, |p| p.name.as_str()) {
        let name = &desc.passes[again].name;
        errors.push(duplicate(
            "pass",
            name,
            map.pass(first).spans.field("name"),
            map.pass(again).spans.field("name"),
        ));
    }
    for (index, pass) in desc.passes.iter().enumerate() {
        let spans = map.pass(index);
        let start = accesses.len();
        let listed = pass
            .reads
            .iter()
            .enumerate()
            .map(|(i, a)| (a, false, spans.access(false, i)));
        let listed = listed.chain(
            pass.writes
                .iter()
                .enumerate()
                .map(|(i, a)| (a, true, spans.access(true, i))),
        );
        for (access, in_writes, access_spans) in listed {
            let Some(id) = by_name.get(access.resource.as_str()) else {
                let mut err = GraphError::new(
                    K::UnknownResource,
                    format!(
                        "pass '{}' uses unknown resource '{}'",
                        pass.name, access.resource
                    ),
                )
                .at(access_spans.field("resource"), "no resource has this name");
                err = match closest(&access.resource, resources.iter().map(|r| r.name.as_str())) {
                    Some(near) => err.help(format!("did you mean '{near}'?")),
                    None => err.help("declare it under `resources`"),
                };
                errors.push(err);
                continue;
            };
            if let Some(resolved) = check_access(
                &pass.name,
                pass.queue,
                access,
                in_writes,
                &resources[id.index()],
                access_spans,
                errors,
            ) {
                accesses.push(Access {
                    resource: id,
                    span: access_spans.item.clone(),
                    ..resolved
                });
            }
        }
        check_overlaps(&pass.name, resources, &accesses[start..], errors);
        let params = spans
            .params
            .clone()
            .map(|(text, offset)| Params { text, offset })
            .or_else(|| {
                pass.params.as_ref().map(|v| Params {
                    text: ron::to_string(v).unwrap_or_default(),
                    offset: 0,
                })
            })
            .map(Box::new);
        // The names are set in place (see `Name::set`).
        passes.push(Pass {
            name: Name::EMPTY,
            kind: Name::EMPTY,
            queue: pass.queue,
            access_bounds: (start as u32, accesses.len() as u32),
            params,
            side_effect: pass.side_effect,
            span: spans.spans.field("name"),
        });
        let pushed = passes.last_mut().expect("just pushed");
        pushed.name.set(&pass.name);
        pushed.kind.set(&pass.kind);
    }
    (passes, accesses)
}

/// Checks one access against its resource; returns it with ranges resolved (resource id unset).
fn check_access(
    pass: &str,
    queue: Queue,
    access: &AccessDesc,
    in_writes: bool,
    resource: &Resource,
    spans: &crate::parse::ItemSpans,
    errors: &mut Vec<GraphError>,
) -> Option<Access> {
    let usage = access.usage;
    let name = &resource.name;
    let before = errors.len();
    if usage_writes(usage) != in_writes {
        let (listed, belongs) = if in_writes {
            ("writes", "reads")
        } else {
            ("reads", "writes")
        };
        errors.push(
            GraphError::new(
                K::WrongDirection,
                format!(
                    "pass '{pass}' lists '{name}' as {} under `{listed}`",
                    usage_name(usage)
                ),
            )
            .at(
                spans.field("usage"),
                format!(
                    "{} {}",
                    usage_name(usage),
                    if in_writes { "only reads" } else { "writes" }
                ),
            )
            .help(format!("move this access to `{belongs}`")),
        );
    }
    let fits = match (&resource.kind, usage) {
        (ResourceKind::Texture(t), Usage::DepthWrite | Usage::DepthRead) if !t.format.depth => {
            Err(format!(
                "{} needs a depth format, and '{name}' is {}",
                usage_name(usage),
                t.format.name
            ))
        }
        (
            ResourceKind::Texture(t),
            Usage::ColorAttachment
            | Usage::StorageRead
            | Usage::StorageWrite
            | Usage::StorageReadWrite
            | Usage::Present,
        ) if t.format.depth => Err(format!(
            "{} needs a colour format, and '{name}' is {}",
            usage_name(usage),
            t.format.name
        )),
        (
            ResourceKind::Texture(_),
            Usage::Uniform | Usage::Vertex | Usage::Index | Usage::Indirect,
        ) => Err(format!(
            "{} is a buffer usage, and '{name}' is a texture",
            usage_name(usage)
        )),
        (
            ResourceKind::Buffer { .. },
            Usage::Sampled
            | Usage::ColorAttachment
            | Usage::DepthWrite
            | Usage::DepthRead
            | Usage::Present,
        ) => Err(format!(
            "{} is a texture usage, and '{name}' is a buffer",
            usage_name(usage)
        )),
        _ => Ok(()),
    };
    if let Err(why) = fits {
        errors.push(
            GraphError::new(
                K::UsageMismatch,
                format!(
                    "pass '{pass}' uses '{name}' as {}: {why}",
                    usage_name(usage)
                ),
            )
            .at(spans.field("usage"), "does not fit the resource")
            .at(resource.span.clone(), "declared here")
            .help("pick a usage that fits the resource, or a resource that fits the usage"),
        );
    }
    // Present stays allowed on async compute: presenting from a compute queue family is how
    // async post avoids stalling the next frame's graphics work behind this frame's present.
    let graphics_only = matches!(
        usage,
        Usage::ColorAttachment
            | Usage::DepthWrite
            | Usage::DepthRead
            | Usage::Vertex
            | Usage::Index
    );
    if queue == Queue::AsyncCompute && graphics_only {
        errors.push(
            GraphError::new(
                K::QueueMismatch,
                format!(
                    "pass '{pass}' runs on the {} queue but uses '{name}' as {}",
                    queue_name(queue),
                    usage_name(usage)
                ),
            )
            .at(spans.field("usage"), "needs the graphics queue")
            .help("use a storage usage on async compute, or move the pass to `queue: Graphics`"),
        );
    }
    if access.previous && resource.lifetime != Lifetime::History {
        errors.push(
            GraphError::new(K::PreviousOfNonHistory, format!("pass '{pass}' reads last frame's copy of '{name}', which is not a History resource"))
                .at(spans.field("previous"), "previous: true")
                .at(resource.span.clone(), "declared here")
                .help("declare the resource with `lifetime: History` to keep last frame's copy"),
        );
    }
    if access.previous && in_writes {
        errors.push(
            GraphError::new(
                K::PreviousOfNonHistory,
                format!("pass '{pass}' writes last frame's copy of '{name}'"),
            )
            .at(spans.field("previous"), "previous: true")
            .help("last frame's copy is read-only; write the current copy (drop `previous`)"),
        );
    }
    let mips = resolve_range(
        pass,
        name,
        "mips",
        access.mips,
        resource.mips(),
        spans,
        errors,
    );
    let layers = resolve_range(
        pass,
        name,
        "layers",
        access.layers,
        resource.layers(),
        spans,
        errors,
    );
    (errors.len() == before).then(|| Access {
        resource: ResourceId(0),
        usage,
        mips,
        layers,
        previous: access.previous,
        span: spans.item.clone(),
    })
}

/// A `(base, count)` range checked against `total`; absent means all of it. Inlined: the
/// usual access names no range, and only a bad one pays for building the error.
#[inline]
fn resolve_range(
    pass: &str,
    name: &Name,
    what: &str,
    range: Option<(u32, u32)>,
    total: u32,
    spans: &crate::parse::ItemSpans,
    errors: &mut Vec<GraphError>,
) -> (u32, u32) {
    let Some((base, count)) = range else {
        return (0, total);
    };
    if count == 0 || base.checked_add(count).is_none_or(|end| end > total) {
        errors.push(bad_range(pass, name, what, (base, count), total, spans));
        return (0, total);
    }
    (base, count)
}

#[cold]
fn bad_range(
    pass: &str,
    name: &Name,
    what: &str,
    (base, count): (u32, u32),
    total: u32,
    spans: &crate::parse::ItemSpans,
) -> GraphError {
    GraphError::new(
        K::BadRange,
        format!("pass '{pass}' accesses {what} ({base}, {count}) of '{name}', which has {total}"),
    )
    .at(spans.field(what), "out of range")
    .help(format!(
        "a range is (base, count) with count >= 1 and base + count <= {total}"
    ))
}

fn check_overlaps(
    pass: &str,
    resources: &[Resource],
    accesses: &[Access],
    errors: &mut Vec<GraphError>,
) {
    for (i, a) in accesses.iter().enumerate() {
        for b in &accesses[..i] {
            if a.resource != b.resource || a.previous != b.previous {
                continue;
            }
            let mip_overlap = a.mips.0 < b.mips.0 + b.mips.1 && b.mips.0 < a.mips.0 + a.mips.1;
            let layer_overlap =
                a.layers.0 < b.layers.0 + b.layers.1 && b.layers.0 < a.layers.0 + a.layers.1;
            if mip_overlap && layer_overlap {
                let name = &resources[a.resource.index()].name;
                errors.push(
                    GraphError::new(K::OverlappingAccess, format!("pass '{pass}' accesses '{name}' twice ({} and {})", usage_name(b.usage), usage_name(a.usage)))
                        .at(a.span.clone(), "second access")
                        .at(b.span.clone(), "first access")
                        .help("a pass touches each sub-resource once: use one read-write usage (storage_read_write), or disjoint mips/layers"),
                );
            }
        }
    }
}

fn check_reads_have_writers(
    resources: &[Resource],
    (passes, accesses): (&[Pass], &[Access]),
    touches: &[Touch],
    errors: &mut Vec<GraphError>,
) {
    // One report per resource: its runs are consecutive (touches are sorted by resource), so
    // the last resource reported is the only one to remember.
    let mut reported: Option<usize> = None;
    for run in per_subresource(touches) {
        let (r, sub) = (run[0].resource.index(), run[0].sub as usize);
        let resource = &resources[r];
        let written = run.iter().any(|t| t.kind == TouchKind::Write);
        let unfed = matches!(
            resource.lifetime,
            Lifetime::Transient | Lifetime::Persistent
        );
        if written || reported == Some(r) || !unfed {
            continue;
        }
        if let Some(read) = run.iter().find(|t| t.kind == TouchKind::Read) {
            reported = Some(r);
            let pass = &passes[read.pass.index()];
            let what = subresource_name(resource, sub);
            let read_here = access_span(pass, accesses, ResourceId(r as u32));
            let message = format!("pass '{}' reads {what}, which no pass writes", pass.name);
            errors.push(if resource.lifetime == Lifetime::Transient {
                GraphError::new(K::ReadBeforeWrite, message)
                    .at(read_here, "read here")
                    .at(resource.span.clone(), "transient: undefined at the start of every frame")
                    .help("add a pass that writes it, or declare it Persistent or Imported if its contents come from elsewhere")
            } else {
                // A Persistent resource's contents come from the graph's own earlier frames.
                GraphError::new(K::PersistentNeverWritten, message)
                    .at(read_here, "read here")
                    .at(resource.span.clone(), "persistent: holds only what passes of this graph wrote")
                    .help("add a pass that writes it (a cached or first-frame bake), or declare it Imported if its contents come from outside the graph")
            });
        }
    }
    for (r, resource) in resources.iter().enumerate() {
        if resource.lifetime != Lifetime::History {
            continue;
        }
        let mine = &touches[touches.partition_point(|t| t.resource.index() < r)
            ..touches.partition_point(|t| t.resource.index() <= r)];
        if !mine.iter().any(|t| t.kind == TouchKind::Write)
            && let Some(reader) = mine
                .iter()
                .find(|t| t.kind == TouchKind::Previous)
                .map(|t| t.pass)
        {
            let pass = &passes[reader.index()];
            errors.push(
                GraphError::new(
                    K::HistoryNeverWritten,
                    format!(
                        "pass '{}' reads last frame's '{}', which no pass writes",
                        pass.name, resource.name
                    ),
                )
                .at(
                    access_span(pass, accesses, ResourceId(r as u32)),
                    "read here",
                )
                .help("a History resource needs a pass that writes this frame's copy"),
            );
        }
    }
}

fn subresource_name(resource: &Resource, sub: usize) -> String {
    if resource.subresource_count() == 1 {
        return format!("'{}'", resource.name);
    }
    let layers = resource.layers() as usize;
    format!(
        "'{}' mip {} layer {}",
        resource.name,
        sub / layers,
        sub % layers
    )
}

fn access_span(pass: &Pass, accesses: &[Access], resource: ResourceId) -> std::ops::Range<usize> {
    accesses[pass.access_range()]
        .iter()
        .find(|a| a.resource == resource)
        .map_or(pass.span.clone(), |a| a.span.clone())
}

fn resolve_outputs(
    desc: &FrameDesc,
    map: &SourceMap,
    by_name: &NameIndex,
    errors: &mut Vec<GraphError>,
) -> Vec<ResourceId> {
    let mut outputs = Vec::new();
    for (i, name) in desc.outputs.iter().enumerate() {
        match by_name.get(name.as_str()) {
            Some(id) => outputs.push(id),
            None => errors.push(
                GraphError::new(
                    K::UnknownResource,
                    format!("output '{name}' is not a resource"),
                )
                .at(map.output(i), "no resource has this name")
                .help(match closest(name, by_name.names()) {
                    Some(near) => format!("did you mean '{near}'?"),
                    None => "outputs name resources declared under `resources`".to_string(),
                }),
            ),
        }
    }
    outputs
}

/// An output needs a writer: one of its touches (the index, not a walk over every pass).
fn check_outputs_written(
    desc: &FrameDesc,
    map: &SourceMap,
    resources: &[Resource],
    (touches, touch_start): (&[Touch], &[u32]),
    outputs: &[ResourceId],
    errors: &mut Vec<GraphError>,
) {
    for (i, &out) in outputs.iter().enumerate() {
        let r = out.index();
        let written = touches[touch_start[r] as usize..touch_start[r + 1] as usize]
            .iter()
            .any(|t| t.kind == TouchKind::Write);
        if !written {
            let name = &resources[out.index()].name;
            errors.push(
                GraphError::new(
                    K::OutputNeverWritten,
                    format!("output '{name}' is never written"),
                )
                .at(map.output(i), "nothing writes this")
                .at(resources[out.index()].span.clone(), "declared here")
                .help(format!(
                    "add a pass that writes '{name}', or remove it from `outputs` (frame '{}')",
                    desc.name
                )),
            );
        }
    }
}

/// The candidate with the smallest edit distance, if it is close enough to be a likely typo.
fn closest<'a>(name: &str, candidates: impl Iterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, c)| *d <= c.len().max(name.len()).div_ceil(3))
        .min()
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicate_names_pairs_each_repeat_with_the_first_definition_in_order() {
        let names = ["a", "b", "a", "c", "b", "a", "d"];
        assert_eq!(duplicate_names(&names, |n| n), [(0, 2), (1, 4), (0, 5)]);
        assert!(duplicate_names(&["x"], |n| n).is_empty());
        assert!(duplicate_names::<&str>(&[], |n| n).is_empty());
    }
}
