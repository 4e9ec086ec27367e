//! `bloom` (async compute): a bright-pass pyramid, as Jimenez's "Next Generation Post Processing
//! in Call of Duty: Advanced Warfare" (SIGGRAPH 2014) and most engines since build it
//! (shaders/bloom.wgsl). The target is level 0, half the source's size (doom.ron: `bloom` at
//! `Relative(0.5)`); levels 1 .. `levels` - 1 each halve the one above. Down: level 0 is the
//! 13-tap filter (the `downsample` kind's) over the source's bright pass, taken texel by texel;
//! each next level is the same filter over the level above. Up: from the smallest level back to
//! level 0, each level becomes the running mean of its own downsample and a 3x3 tent of the
//! level below, so the target holds the mean of all levels: a wide glow made of narrow ones,
//! `2 levels - 1` dispatches at a cost the size of the first level's.
//!
//! The levels are the kind's own textures, not mip ranges of a frame resource: a frame author
//! writes one pass with one knob (`levels`), and the sweep can vary it by editing one param,
//! which a chain of passes in the frame (one per level, as glass's) would not allow. Their
//! memory (level 0's downsample the target's size, the smaller levels and their up means about
//! two thirds of it more) is outside the graph's aliasing. rgba16float has no read-write
//! storage in WebGPU, so a frame-level chain would need a second texture for the up levels.
//!
//! `mode: "reference"` is what the pyramid approximates: the mean over its levels of the
//! Gaussian of each level's width ([`level_sigmas`]) over every source pixel's own bright pass,
//! outside the source black, evaluated at the target's texel centres. At the source's size
//! (`size: Relative(1.0)`, which tonemap_upsample then reads 1:1) it is the full-resolution
//! reference, since the widths include tonemap_upsample's bilinear fetch of level 0. It is summed
//! separably in two dispatches (rows into the kind's array texture, one layer per level, then
//! columns), accepts a target of any size and is exact for the Gaussians' 4-sigma windows.
//!
//! Reads: the anti-aliased image (sampled); writes bloom (storage).

use fg_graph::desc::Usage;
use wgpu::util::DeviceExt;

use super::OwnGroup;
use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

choices! {
    enum Mode { Pyramid = "pyramid", Reference = "reference" }
}

params! {
    struct Params {
        /// Luminance above which light blooms (only the excess does).
        threshold: f32 = 1.0, in [0.0, 1e4];
        /// Levels of the pyramid: each doubles the widest glow's width.
        levels: u32 = 6, in [1, MAX_LEVELS];
        /// The pyramid, or the mean of the levels' Gaussians at the target's size (the reference).
        mode: Mode = Mode::Pyramid;
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<BloomSettings>("BloomSettings")),
    signature: &[
        slot("source", Usage::Sampled),
        slot("bloom", Usage::StorageWrite),
    ],
};

pub const MAX_LEVELS: u32 = 8;

/// The 13-tap filter's variance per axis, in the texels it reads, its taps at texel corners:
/// marginal weights 1/16, 3/16, 1/4, 1/4, 3/16, 1/16 at 2.5, 1.5, 0.5 texels either side.
const DOWN_VARIANCE: f64 = 1.75;
/// The up step's, in the lower level's texels: the tent (1 2 1)/4 one texel apart (1/2) and the
/// bilinear fetch a quarter texel off a texel centre (3/16).
const UP_VARIANCE: f64 = 0.6875;
/// tonemap_upsample's bilinear fetch of level 0 at the source's pixel centres, a quarter of a
/// level-0 texel off its centres, in level-0 texels.
const FETCH_VARIANCE: f64 = 0.1875;

/// The width (standard deviation per axis, in source pixels) each level of a `levels`-level
/// pyramid contributes, as tonemap_upsample reads it: the variances of every filter on the way
/// down to the level and back up, added. Level j's texel is 2^(j+1) source pixels.
pub fn level_sigmas(levels: u32) -> Vec<f32> {
    let texel = |j: i32| 2f64.powi(j + 1);
    (0..levels as i32)
        .map(|k| {
            let down: f64 = (0..=k).map(|j| DOWN_VARIANCE * texel(j - 1).powi(2)).sum();
            let up: f64 = (1..=k).map(|j| UP_VARIANCE * texel(j).powi(2)).sum();
            (down + up + FETCH_VARIANCE * texel(0).powi(2)).sqrt() as f32
        })
        .collect()
}

settings! {
    struct BloomSettings {
        /// x: luminance threshold; y: levels.
        threshold: [f32; 4],
        /// The reference's sigma of level k in source pixels.
        sigma: [f32; 8],
    }
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let (threshold, levels) = (params.threshold, params.levels);
    let reference = params.mode == Mode::Reference;
    let (source, _) = super::texture_access(ctx, Usage::Sampled, 0)?;
    let (target, _) = super::texture_access(ctx, Usage::StorageWrite, 0)?;
    let mut sigma = [1.0f32; 8];
    sigma[..levels as usize].copy_from_slice(&level_sigmas(levels));
    let settings = BloomSettings {
        threshold: [threshold, levels as f32, 0.0, 0.0],
        sigma,
    };
    let own = OwnGroup::new(ctx, bytemuck::bytes_of(&settings), None);
    if reference {
        return Ok(Box::new(Reference::new(ctx, own, source, target, levels)?));
    }
    if (2 * target.0).abs_diff(source.0) > 1 || (2 * target.1).abs_diff(source.1) > 1 {
        return Err(ctx.error(format!(
            "the pyramid's first level is half its source: the target is {}x{} for a {}x{} \
             source (declare it at `size: Relative(0.5)` of the source; the reference accepts \
             any size)",
            target.0, target.1, source.0, source.1
        )));
    }
    Ok(Box::new(Pyramid::new(ctx, own, target, levels)?))
}

fn texture(
    ctx: &SetupContext<'_>,
    label: &str,
    (width, height): (u32, u32),
    layers: u32,
    format: wgpu::TextureFormat,
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(&format!("{} {label}", ctx.name())),
        size: wgpu::Extent3d {
            width: width.max(1),
            height: height.max(1),
            depth_or_array_layers: layers,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
        view_formats: &[],
    })
}

fn layout_entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

fn sampled(filterable: bool, dimension: wgpu::TextureViewDimension) -> wgpu::BindingType {
    wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Float { filterable },
        view_dimension: dimension,
        multisampled: false,
    }
}

fn storage(
    format: wgpu::TextureFormat,
    dimension: wgpu::TextureViewDimension,
) -> wgpu::BindingType {
    wgpu::BindingType::StorageTexture {
        access: wgpu::StorageTextureAccess::WriteOnly,
        format,
        view_dimension: dimension,
    }
}

fn pipeline(
    ctx: &SetupContext<'_>,
    own: &OwnGroup,
    group: &wgpu::BindGroupLayout,
    entry: &str,
) -> Result<wgpu::ComputePipeline, SetupError> {
    let label = format!("{} {entry}", ctx.name());
    let layout = super::super::pipeline_layout(
        ctx.device,
        &label,
        ctx.resource_layout,
        &[&own.layout, group],
    );
    Ok(ctx
        .device
        .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&label),
            layout: Some(&layout),
            module: ctx.shader_module()?,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        }))
}

/// One dispatch of a recorded sequence: the pipeline, its `@group(2)` and its workgroups.
struct Step {
    pipeline: usize,
    group: wgpu::BindGroup,
    groups: (u32, u32, u32),
}

/// Records `steps` in one compute pass (wgpu orders each dispatch after the writes it reads).
fn record_steps(
    encoder: &mut wgpu::CommandEncoder,
    inputs: &PassInputs<'_>,
    own: &OwnGroup,
    pipelines: &[wgpu::ComputePipeline],
    steps: &[Step],
) {
    let offset = own.tick_at(inputs, 0.0);
    let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some(inputs.label),
        timestamp_writes: None,
    });
    pass.set_bind_group(0, inputs.bind_group, &[]);
    pass.set_bind_group(1, &own.group, &[offset]);
    for step in steps {
        pass.set_pipeline(&pipelines[step.pipeline]);
        pass.set_bind_group(2, &step.group, &[]);
        pass.dispatch_workgroups(step.groups.0, step.groups.1, step.groups.2);
    }
}

fn workgroups((width, height): (u32, u32), depth: u32) -> (u32, u32, u32) {
    (width.div_ceil(8), height.div_ceil(8), depth)
}

/// The pyramid: `down_first`, `down` per further level, `up` per level between, `up_final`.
struct Pyramid {
    own: OwnGroup,
    pipelines: Vec<wgpu::ComputePipeline>,
    steps: Vec<Step>,
}

const DOWN_FIRST: usize = 0;
const DOWN: usize = 1;
const UP: usize = 2;
const UP_FINAL: usize = 3;

impl Pyramid {
    fn new(
        ctx: &SetupContext<'_>,
        own: OwnGroup,
        target: (u32, u32),
        levels: u32,
    ) -> Result<Pyramid, SetupError> {
        use wgpu::TextureViewDimension::D2;
        let format = wgpu::TextureFormat::Rgba16Float;
        let layout = ctx
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(&format!("{} pyramid", ctx.name())),
                entries: &[
                    layout_entry(0, sampled(true, D2)),
                    layout_entry(1, sampled(true, D2)),
                    layout_entry(2, storage(format, D2)),
                    layout_entry(
                        3,
                        wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: None,
                        },
                    ),
                ],
            });
        let pipelines = ["down_first", "down", "up", "up_final"]
            .iter()
            .map(|entry| pipeline(ctx, &own, &layout, entry))
            .collect::<Result<Vec<_>, _>>()?;
        // Level k's size: each level half the one above, rounded up (its last texel may reach
        // past the level above, where that level is black).
        let sizes: Vec<(u32, u32)> = (0..levels)
            .map(|k| (target.0.div_ceil(1 << k), target.1.div_ceil(1 << k)))
            .collect();
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        let downs: Vec<wgpu::TextureView> = sizes
            .iter()
            .enumerate()
            .map(|(k, &size)| view(&texture(ctx, &format!("down {k}"), size, 1, format)))
            .collect();
        // ups[k]: the mean of levels k.. ; the smallest level's is its own downsample.
        let mut ups: Vec<Option<wgpu::TextureView>> = (0..levels).map(|_| None).collect();
        for k in 1..levels.saturating_sub(1) as usize {
            ups[k] = Some(view(&texture(ctx, &format!("up {k}"), sizes[k], 1, format)));
        }
        let up_of = |k: usize| ups[k].as_ref().unwrap_or(&downs[k]);
        // What a dispatch binds where its entry point reads or writes nothing.
        let blank = view(&texture(ctx, "blank", (1, 1), 1, format));
        let blank_storage = view(&texture(ctx, "blank storage", (1, 1), 1, format));
        let group = |lower: &wgpu::TextureView,
                     same: &wgpu::TextureView,
                     out: &wgpu::TextureView,
                     below: u32| {
            let step = ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&format!("{} step", ctx.name())),
                    contents: bytemuck::bytes_of(&[below as f32, 0.0, 0.0, 0.0]),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("{} step", ctx.name())),
                layout: &layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(lower),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(same),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::TextureView(out),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: step.as_entire_binding(),
                    },
                ],
            })
        };
        let mut steps = vec![Step {
            pipeline: DOWN_FIRST,
            group: group(&blank, &blank, &downs[0], 0),
            groups: workgroups(sizes[0], 1),
        }];
        for k in 1..levels as usize {
            steps.push(Step {
                pipeline: DOWN,
                group: group(&downs[k - 1], &blank, &downs[k], 0),
                groups: workgroups(sizes[k], 1),
            });
        }
        let last = levels as usize - 1;
        for k in (1..last).rev() {
            steps.push(Step {
                pipeline: UP,
                group: group(up_of(k + 1), &downs[k], up_of(k), (last - k) as u32),
                groups: workgroups(sizes[k], 1),
            });
        }
        let lower = if last > 0 { up_of(1) } else { &blank };
        steps.push(Step {
            pipeline: UP_FINAL,
            group: group(lower, &downs[0], &blank_storage, last as u32),
            groups: workgroups(sizes[0], 1),
        });
        Ok(Pyramid {
            own,
            pipelines,
            steps,
        })
    }
}

impl Pass for Pyramid {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        record_steps(encoder, inputs, &self.own, &self.pipelines, &self.steps);
    }
}

/// The reference: `rows_reference` into the rows texture, then `columns_reference`.
struct Reference {
    own: OwnGroup,
    pipelines: Vec<wgpu::ComputePipeline>,
    steps: Vec<Step>,
}

impl Reference {
    fn new(
        ctx: &SetupContext<'_>,
        own: OwnGroup,
        source: (u32, u32),
        target: (u32, u32),
        levels: u32,
    ) -> Result<Reference, SetupError> {
        use wgpu::TextureViewDimension::D2Array;
        let format = wgpu::TextureFormat::Rgba32Float;
        let layout = |binding, ty| {
            ctx.device
                .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(&format!("{} reference", ctx.name())),
                    entries: &[layout_entry(binding, ty)],
                })
        };
        let write = layout(4, storage(format, D2Array));
        let read = layout(5, sampled(false, D2Array));
        let pipelines = vec![
            pipeline(ctx, &own, &write, "rows_reference")?,
            pipeline(ctx, &own, &read, "columns_reference")?,
        ];
        let rows_size = (target.0, source.1);
        // A spare layer where GL would make the texture a cube map array (resources.rs).
        let spare = crate::resources::gl_makes_it_a_cube(rows_size.0, rows_size.1, levels);
        let rows = texture(ctx, "rows", rows_size, levels + u32::from(spare), format).create_view(
            &wgpu::TextureViewDescriptor {
                dimension: Some(D2Array),
                ..Default::default()
            },
        );
        let group = |layout: &wgpu::BindGroupLayout, binding| {
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&format!("{} reference", ctx.name())),
                layout,
                entries: &[wgpu::BindGroupEntry {
                    binding,
                    resource: wgpu::BindingResource::TextureView(&rows),
                }],
            })
        };
        let steps = vec![
            Step {
                pipeline: 0,
                group: group(&write, 4),
                groups: workgroups(rows_size, levels),
            },
            Step {
                pipeline: 1,
                group: group(&read, 5),
                groups: workgroups(target, 1),
            },
        ];
        Ok(Reference {
            own,
            pipelines,
            steps,
        })
    }
}

impl Pass for Reference {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        record_steps(encoder, inputs, &self.own, &self.pipelines, &self.steps);
    }
}
