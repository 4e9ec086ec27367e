//! Resources: each texture's format, size, mips and layers, and each buffer's bytes, checked.

use crate::desc::{FrameDesc, ResourceDesc, SizeDesc};
use crate::error::{ErrorKind as K, GraphError};
use crate::graph::{Name, Resource, ResourceKind, Texture};
use crate::parse::SourceMap;
use crate::texel;

use super::{MAX_LAYERS, MAX_TEXTURE_SIZE};

/// The format names, alphabetically, for the unknown-format help.
fn format_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = texel::FORMATS.iter().map(|f| f.name).collect();
    names.sort_unstable();
    names
}

/// Fills `resources` (empty, sized) from the description.
pub(super) fn resolve_resources(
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
        resources.push(Resource {
            name: Name::new(name),
            kind,
            lifetime,
            span: spans.field("name"),
        });
    }
    resources
}
