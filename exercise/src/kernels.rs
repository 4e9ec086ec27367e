//! The generic kernels, one per (usage, shape, format class), as WGSL compiled to SPIR-V by
//! naga. Each computes `pattern.rs`'s functions with the same u32 arithmetic: writes store
//! the pattern of the submission's seed, reads fold every texel or word into one checksum
//! slot (a workgroup sum, then one atomic add per workgroup).
//!
//! Written buffers are declared as an explicit struct (`Words`): the installed validation
//! layer (1.3.239) tells a written storage buffer from a read one by following stores back to
//! the variable, and misses stores into the struct naga wraps around a bare runtime array,
//! so it would take a writing dispatch for a read and miss its hazards. (The checksum buffer
//! keeps the bare form: its atomic adds, one slot per read, are then not tracked, so they
//! raise no hazard between kernels that share the buffer but never a slot.)
//!
//! Every kernel takes the same 32 bytes of push constants ([`Params`]) and the checksum
//! buffer at binding 1; binding 0 is the resource.

use crate::plan::Class;

/// The push constants of every kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[repr(C)]
pub struct Params {
    pub seed: u32,
    pub mip: u32,
    pub layer: u32,
    /// Texels per row, or words of a buffer.
    pub width: u32,
    pub height: u32,
    pub slot: u32,
    /// The level a depth-read draw tests for.
    pub level: u32,
    /// The first word of a uniform chunk.
    pub base: u32,
}

impl Params {
    pub fn bytes(&self) -> [u8; 32] {
        let words = [
            self.seed,
            self.mip,
            self.layer,
            self.width,
            self.height,
            self.slot,
            self.level,
            self.base,
        ];
        let mut out = [0u8; 32];
        for (chunk, w) in out.chunks_exact_mut(4).zip(words) {
            chunk.copy_from_slice(&w.to_le_bytes());
        }
        out
    }
}

/// One kernel. Storage-image kernels carry their WGSL texel format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kernel {
    /// `textureLoad` of a sampled texture.
    SampledRead(Class),
    StorageRead(&'static str, Class),
    StorageWrite(&'static str, Class),
    StorageReadWrite(&'static str, Class),
    ColorWrite(Class),
    DepthWrite,
    /// Draws at depth `level / 15` with compare `equal`, counting the fragments that pass.
    DepthRead,
    BufferRead,
    BufferWrite,
    BufferReadWrite,
    /// A uniform block of this many vec4<u32>.
    UniformRead(u32),
}

/// What binding 0 is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Binding {
    SampledImage,
    StorageImage,
    StorageBuffer,
    UniformBuffer,
    /// Graphics kernels: nothing at binding 0.
    None,
}

impl Kernel {
    pub fn is_compute(self) -> bool {
        !matches!(
            self,
            Kernel::ColorWrite(_) | Kernel::DepthWrite | Kernel::DepthRead
        )
    }

    pub fn binding(self) -> Binding {
        match self {
            Kernel::SampledRead(_) => Binding::SampledImage,
            Kernel::StorageRead(..) | Kernel::StorageWrite(..) | Kernel::StorageReadWrite(..) => {
                Binding::StorageImage
            }
            Kernel::BufferRead | Kernel::BufferWrite | Kernel::BufferReadWrite => {
                Binding::StorageBuffer
            }
            Kernel::UniformRead(_) => Binding::UniformBuffer,
            Kernel::ColorWrite(_) | Kernel::DepthWrite | Kernel::DepthRead => Binding::None,
        }
    }

    /// The kernel's WGSL.
    pub fn wgsl(self) -> String {
        let value = |class| match class {
            Class::Uint => "vec4<u32>(level_at(key))",
            _ => "vec4<f32>(f32(level_at(key)) / 15.0)",
        };
        let load_level = |class| match class {
            Class::Uint => "v.r",
            _ => "unit(v.r)",
        };
        let sampled_type = |class| match class {
            Class::Float => "texture_2d<f32>",
            Class::Uint => "texture_2d<u32>",
            Class::Depth => "texture_depth_2d",
        };
        let body = match self {
            Kernel::SampledRead(class) => texel_compute(
                &format!("@group(0) @binding(0) var src: {};", sampled_type(class)),
                &format!(
                    "let v = textureLoad(src, vec2<i32>(id.xy), 0); {}",
                    match class {
                        Class::Depth => "let level = unit(v);",
                        Class::Uint => "let level = v.r;",
                        Class::Float => "let level = unit(v.r);",
                    }
                ),
                true,
            ),
            Kernel::StorageRead(format, class) => texel_compute(
                &format!("@group(0) @binding(0) var src: texture_storage_2d<{format}, read>;"),
                &format!(
                    "let v = textureLoad(src, vec2<i32>(id.xy)); let level = {};",
                    load_level(class)
                ),
                true,
            ),
            Kernel::StorageWrite(format, class) => texel_compute(
                &format!("@group(0) @binding(0) var dst: texture_storage_2d<{format}, write>;"),
                &format!("textureStore(dst, vec2<i32>(id.xy), {});", value(class)),
                false,
            ),
            Kernel::StorageReadWrite(format, class) => texel_compute(
                &format!(
                    "@group(0) @binding(0) var dst: texture_storage_2d<{format}, read_write>;"
                ),
                &format!(
                    "let v = textureLoad(dst, vec2<i32>(id.xy)); let level = {}; textureStore(dst, vec2<i32>(id.xy), {});",
                    load_level(class),
                    value(class)
                ),
                true,
            ),
            Kernel::ColorWrite(class) => draw(
                "0.0",
                "",
                &format!(
                    "-> @location(0) {} {{ let key = texel_key(u32(p.x), u32(p.y)); return {}; }}",
                    if class == Class::Uint {
                        "vec4<u32>"
                    } else {
                        "vec4<f32>"
                    },
                    value(class)
                ),
            ),
            Kernel::DepthWrite => draw(
                "0.0",
                "",
                "-> @builtin(frag_depth) f32 { let key = texel_key(u32(p.x), u32(p.y)); return f32(level_at(key)) / 15.0; }",
            ),
            Kernel::DepthRead => draw(
                "f32(pc.level) / 15.0",
                "@early_depth_test(force)",
                "{ let key = texel_key(u32(p.x), u32(p.y)); atomicAdd(&sums[pc.slot], term(pc.level, key)); }",
            ),
            Kernel::BufferRead => word_compute(
                "@group(0) @binding(0) var<storage, read> src: array<u32>;",
                "atomicAdd(&partial, word_term(src[i], i));",
                true,
            ),
            Kernel::BufferWrite => word_compute(
                "struct Words { w: array<u32> }\n@group(0) @binding(0) var<storage, read_write> dst: Words;",
                "dst.w[i] = mix(pc.seed) ^ i;",
                false,
            ),
            Kernel::BufferReadWrite => word_compute(
                "struct Words { w: array<u32> }\n@group(0) @binding(0) var<storage, read_write> dst: Words;",
                "atomicAdd(&partial, word_term(dst.w[i], i)); dst.w[i] = mix(pc.seed) ^ i;",
                true,
            ),
            Kernel::UniformRead(vec4s) => word_compute(
                &format!(
                    "struct Block {{ v: array<vec4<u32>, {vec4s}> }}\n@group(0) @binding(0) var<uniform> src: Block;"
                ),
                "let local = i - pc.base; atomicAdd(&partial, word_term(src.v[local / 4u][local % 4u], i));",
                true,
            ),
        };
        format!("{PRELUDE}\n{body}")
    }
}

const PRELUDE: &str = r#"
struct Params { seed: u32, mip: u32, layer: u32, width: u32, height: u32, slot: u32, level: u32, base: u32 }
var<immediate> pc: Params;
@group(0) @binding(1) var<storage, read_write> sums: array<atomic<u32>>;
var<workgroup> partial: atomic<u32>;

fn mix(x: u32) -> u32 {
    var h = x;
    h ^= h >> 16u; h *= 0x7feb352du; h ^= h >> 15u; h *= 0x846ca68bu; h ^= h >> 16u;
    return h;
}
fn texel_key(x: u32, y: u32) -> u32 { return mix((mix(mix(pc.mip * 4096u + pc.layer) ^ x)) + y); }
fn level_at(key: u32) -> u32 { return mix(pc.seed ^ key) & 15u; }
fn term(level: u32, key: u32) -> u32 { return (level + 1u) * (key | 1u); }
fn word_term(value: u32, index: u32) -> u32 { return mix(value ^ mix(index)); }
fn unit(v: f32) -> u32 { return u32(clamp(round(v * 15.0), 0.0, 15.0)); }
"#;

/// A compute kernel over the texels of one mip-and-layer view, 8 x 8 per workgroup.
fn texel_compute(binding: &str, work: &str, folds: bool) -> String {
    let fold = if folds {
        "atomicAdd(&partial, term(level, key));"
    } else {
        ""
    };
    format!(
        r#"{binding}
@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32) {{
    if li == 0u {{ atomicStore(&partial, 0u); }}
    workgroupBarrier();
    if id.x < pc.width && id.y < pc.height {{
        let key = texel_key(id.x, id.y);
        {work}
        {fold}
    }}
    workgroupBarrier();
    if {folds} && li == 0u {{ atomicAdd(&sums[pc.slot], atomicLoad(&partial)); }}
}}"#
    )
}

/// A compute kernel over words `base..width` of a buffer, 64 per workgroup, rows of at most
/// 65535 workgroups.
fn word_compute(binding: &str, work: &str, folds: bool) -> String {
    format!(
        r#"{binding}
@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>, @builtin(local_invocation_index) li: u32, @builtin(num_workgroups) groups: vec3<u32>) {{
    if li == 0u {{ atomicStore(&partial, 0u); }}
    workgroupBarrier();
    let i = pc.base + id.x + id.y * groups.x * 64u;
    if i < pc.width {{
        {work}
    }}
    workgroupBarrier();
    if {folds} && li == 0u {{ atomicAdd(&sums[pc.slot], atomicLoad(&partial)); }}
}}"#
    )
}

/// A full-screen triangle at depth `depth`, and a fragment shader `fragment` (its signature's
/// tail and body) at pixel `p`.
fn draw(depth: &str, attributes: &str, fragment: &str) -> String {
    format!(
        r#"
@vertex
fn vs(@builtin(vertex_index) v: u32) -> @builtin(position) vec4<f32> {{
    let uv = vec2<f32>(f32((v << 1u) & 2u), f32(v & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, {depth}, 1.0);
}}
@fragment {attributes}
fn fs(@builtin(position) p: vec4<f32>) {fragment}"#
    )
}

/// SPIR-V of a kernel; an error is naga's message with the source.
pub fn spirv(kernel: Kernel) -> Result<Vec<u32>, String> {
    let source = kernel.wgsl();
    let module = naga::front::wgsl::parse_str(&source)
        .map_err(|e| format!("{kernel:?}: {}\n{source}", e.emit_to_string(&source)))?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| format!("{kernel:?}: {e:?}\n{source}"))?;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        ..Default::default()
    };
    naga::back::spv::write_vec(&module, &info, &options, None)
        .map_err(|e| format!("{kernel:?}: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel the exercise can ask for, over the modelled formats.
    fn all() -> Vec<Kernel> {
        let mut kernels = vec![
            Kernel::DepthWrite,
            Kernel::DepthRead,
            Kernel::BufferRead,
            Kernel::BufferWrite,
            Kernel::BufferReadWrite,
            Kernel::UniformRead(32),
        ];
        for class in [Class::Float, Class::Uint, Class::Depth] {
            kernels.push(Kernel::SampledRead(class));
        }
        for class in [Class::Float, Class::Uint] {
            kernels.push(Kernel::ColorWrite(class));
        }
        for (format, class) in [
            ("rgba8unorm", Class::Float),
            ("rgba16float", Class::Float),
            ("r32float", Class::Float),
            ("r32uint", Class::Uint),
        ] {
            kernels.push(Kernel::StorageRead(format, class));
            kernels.push(Kernel::StorageWrite(format, class));
            kernels.push(Kernel::StorageReadWrite(format, class));
        }
        kernels
    }

    #[test]
    fn every_kernel_compiles_to_spirv() {
        for kernel in all() {
            let words = spirv(kernel).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(words[0], 0x0723_0203, "{kernel:?}: SPIR-V magic");
        }
    }
}
