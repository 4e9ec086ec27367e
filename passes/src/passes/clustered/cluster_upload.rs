//! `cluster_upload`: every frame, the CPU cluster build (fg-scene) for the frame's camera, and the
//! upload of the view, the offset list, the item list and the light, decal and probe data into
//! the pass's six CopyDst buffers (in that order: [`DECL`]'s slots).
//!
//! `jitter: true` is sub-pixel camera jitter for TAA: every frame's projection moves by the
//! frame's Halton (2, 3) offset (`jitter_period` positions, within half a pixel). The previous
//! view-projection moves by the same offset, so prez's velocity stays the motion alone. The
//! cluster grid moves with it: the build lists the cells of the jittered image, so the cell a
//! pixel looks up from its screen position holds the point it sees (an unjittered grid lists,
//! for a pixel within the offset of a cell border, the neighbouring cell's lights).
//!
//! The executor records a whole repetition (several frames) into one encoder and submits once,
//! so a `queue.write_buffer` straight into the graph buffers would let the last frame's data win.
//! Instead each frame of a repetition writes its own staging buffer (a ring as long as the
//! schedule's unrolled frames), and the pass records copies from it: the upload happens in the
//! encoder, at the pass's place in the schedule, exactly as its CopyDst accesses declare.

use std::sync::Arc;

use fg_graph::desc::Usage;
use fg_graph::graph::ResourceKind;
use fg_scene::{ClusterItems, ClusterStats, GridConfig};

use super::gpu::{self, ClusterDecal, ClusterLight, ClusterProbe, View};
use super::room::{self, Room};
use crate::decl::{KindDecl, params, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

params! {
    struct Params {
        /// Cells in x, y and depth slices: each at least 1, at most 16,777,215 (`u32::MAX / 256`) in all.
        grid: (u32, u32, u32) = (16, 8, 24);
        /// Metres: where slice 0 ends, below `far_extended`.
        near_extended: f32 = 2.0, in [1e-6, 1e6];
        /// Metres: where the log slices end.
        far_extended: f32 = 100.0, in [1e-6, 1e6];
        /// Sub-pixel camera jitter for TAA: each frame the projection moves by its Halton (2, 3) offset, one of `jitter_period`.
        jitter: bool = false;
        /// Halton positions before the jitter repeats (8 for TAA's filter; TAA's `accumulate` reference wants at least as many as the frames it averages).
        jitter_period: u32 = 8, in [1, 1 << 20];
    }
}

/// The six buffers, in the order they are uploaded (`cluster_upload` has no shader: the names
/// are the WGSL variables the readers bind them as).
pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: None,
    signature: &[
        slot("view", Usage::CopyDst),
        slot("cluster_offsets", Usage::CopyDst),
        slot("cluster_items", Usage::CopyDst),
        slot("light_data", Usage::CopyDst),
        slot("decal_data", Usage::CopyDst),
        slot("probe_data", Usage::CopyDst),
    ],
};

struct Upload {
    room: Arc<Room>,
    items: ClusterItems,
    grid: GridConfig,
    resolution: (u32, u32),
    queue: wgpu::Queue,
    ring: Vec<wgpu::Buffer>,
    /// Byte offsets of the six parts inside a staging buffer.
    parts: [u64; 6],
    scratch: Vec<u8>,
    jitter: bool,
    jitter_period: u32,
    /// Frames whose cluster build left something out, and the first such frame's stats.
    drops: Option<Drops>,
}

/// What the cluster build had to leave out (limits, invalid volumes), for the run's warnings.
struct Drops {
    frames: u64,
    first_frame: u64,
    first: ClusterStats,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let room = room::load(ctx)?;
    let scene = &room.scene;
    let sizes: Vec<u64> = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .filter(|a| a.usage == Usage::CopyDst)
        .map(|a| match &ctx.graph.resource(a.resource).kind {
            ResourceKind::Buffer { bytes } => Ok(*bytes),
            _ => Err(ctx.error("cluster_upload writes six buffers")),
        })
        .collect::<Result<_, _>>()?;
    let (x, y, z) = params.grid;
    // The grid is checked first: its cell count may not even fit a u32.
    let grid =
        GridConfig::new([x, y, z], params.near_extended, params.far_extended).map_err(|e| {
            let param = match e {
                fg_scene::GridError::ExtendedPlanes { .. } => "near_extended",
                _ => "grid",
            };
            ctx.param_error(param, format!("grid: {e}"))
        })?;
    let cells = grid.cell_count() as u64;
    let needed = [
        std::mem::size_of::<View>() as u64,
        cells * 8,
        4,
        (scene.lights.len() * std::mem::size_of::<ClusterLight>()) as u64,
        (scene.decals.len() * std::mem::size_of::<ClusterDecal>()) as u64,
        (scene.probes.len() * std::mem::size_of::<ClusterProbe>()) as u64,
    ];
    let names = DECL.signature.iter().map(|s| s.name);
    for ((name, need), have) in names.zip(needed).zip(&sizes) {
        if *have < need {
            return Err(ctx.error(format!(
                "the {name} buffer has {have} bytes, the scene needs {need}"
            )));
        }
    }
    let capacity = (sizes[2] / 4).min(u64::from(grid.item_list_capacity())) as u32;
    let grid = grid.with_item_list_capacity(capacity);
    let mut parts = [0u64; 6];
    let mut end = 0u64;
    for (part, size) in parts.iter_mut().zip(&sizes) {
        *part = end;
        end += size.div_ceil(256) * 256;
    }
    let ring = (0..ctx.schedule.frames.max(1) + 1)
        .map(|slot| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("{} staging {slot}", ctx.name())),
                size: end,
                usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        })
        .collect();
    Ok(Box::new(Upload {
        items: scene.cluster_items(),
        room,
        grid,
        resolution: ctx.graph.resolution,
        queue: ctx.queue.clone(),
        ring,
        parts,
        scratch: Vec::new(),
        jitter: params.jitter,
        jitter_period: params.jitter_period,
        drops: None,
    }))
}

impl Pass for Upload {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let camera = self.room.camera(inputs.scene_frame, self.resolution);
        let previous = self
            .room
            .camera(inputs.previous_scene_frame, self.resolution);
        // The cameras keep the output's aspect; the view's pixels are the rendered rectangle's.
        let render = gpu::RenderSize::new(self.resolution, inputs.render_scale);
        let shift = self
            .jitter
            .then(|| jitter_ndc(inputs.frame, self.jitter_period, render.size));
        let grid = self
            .grid
            .with_ndc_offset(shift.map_or([0.0; 2], |s| [s.x, s.y]));
        let clusters = fg_scene::build_clusters(&camera, &self.items, &grid);
        let scene = &self.room.scene;
        let (lights, decals, probes) = gpu::items(scene, &clusters);
        let mut view = gpu::view(
            &camera,
            &previous,
            render,
            &clusters,
            [
                lights.len() as u32,
                decals.len() as u32,
                probes.len() as u32,
            ],
        );
        if let Some(shift) = shift {
            jitter_view(&mut view, shift);
        }
        let offsets: Vec<u32> = clusters
            .offsets
            .iter()
            .flat_map(|entry| [*entry as u32, (*entry >> 32) as u32])
            .collect();
        let parts: [&[u8]; 6] = [
            bytemuck::bytes_of(&view),
            bytemuck::cast_slice(&offsets),
            bytemuck::cast_slice(&clusters.items),
            bytemuck::cast_slice(&lights),
            bytemuck::cast_slice(&decals),
            bytemuck::cast_slice(&probes),
        ];
        let staging = &self.ring[(inputs.frame % self.ring.len() as u64) as usize];
        let total = self.parts[5] + parts[5].len() as u64;
        self.scratch.clear();
        self.scratch.resize(total as usize, 0);
        for (k, bytes) in parts.iter().enumerate() {
            let start = self.parts[k] as usize;
            self.scratch[start..start + bytes.len()].copy_from_slice(bytes);
        }
        self.queue.write_buffer(staging, 0, &self.scratch);
        for (k, bytes) in parts.iter().enumerate() {
            let Some((buffer, offset, size)) =
                inputs.nth(Usage::CopyDst, k).and_then(|b| b.buffer())
            else {
                continue;
            };
            let length = (bytes.len() as u64).min(size) / 4 * 4;
            if length > 0 {
                encoder.copy_buffer_to_buffer(staging, self.parts[k], buffer, offset, length);
            }
        }
        if clusters.stats.anything_dropped() {
            let drops = self.drops.get_or_insert(Drops {
                frames: 0,
                first_frame: inputs.frame,
                first: clusters.stats,
            });
            drops.frames += 1;
        }
    }

    fn warnings(&self) -> Vec<String> {
        let Some(drops) = &self.drops else {
            return Vec::new();
        };
        let kinds = drops.first.kinds();
        let sum = |field: fn(&fg_scene::KindStats) -> usize| kinds.iter().map(field).sum::<usize>();
        let [lights, decals, probes] = kinds.map(|kind| kind.cell_references_dropped);
        vec![format!(
            "the cluster build left items out on {} frame(s); on frame {}: {lights} light, {decals} \
             decal and {probes} probe references past the per-cell limit or the item list's \
             capacity, {} items past the 4096 / 4096 / 256 index limits, {} items with a NaN or \
             infinite volume. Give `cluster_items` more bytes or use a finer grid",
            drops.frames,
            drops.first_frame,
            sum(|kind| kind.dropped_over_limit),
            sum(|kind| kind.invalid),
        )]
    }
}

/// The `index`-th element of the Halton sequence in `base` (in [0, 1)).
fn halton(mut index: u64, base: u64) -> f32 {
    let (mut result, mut fraction) = (0.0f32, 1.0f32);
    while index > 0 {
        fraction /= base as f32;
        result += fraction * (index % base) as f32;
        index /= base;
    }
    result
}

/// The sub-pixel offset of `frame` in pixels, each axis in [-0.5, 0.5), repeating every `period`
/// frames.
pub fn jitter_pixels(frame: u64, period: u32) -> (f32, f32) {
    let index = frame % u64::from(period.max(1)) + 1;
    (halton(index, 2) - 0.5, halton(index, 3) - 0.5)
}

/// `frame`'s jitter as an NDC offset of an image of `resolution` pixels (y up, so a pixel offset
/// down is an NDC offset down).
fn jitter_ndc(frame: u64, period: u32, resolution: (u32, u32)) -> glam::Vec2 {
    let (x, y) = jitter_pixels(frame, period);
    glam::Vec2::new(
        2.0 * x / resolution.0.max(1) as f32,
        -2.0 * y / resolution.1.max(1) as f32,
    )
}

/// Moves both view-projections by the jitter `ndc` (clip xy += ndc * w): the rasteriser samples
/// off the pixel centre, and current minus previous (prez's velocity) is unchanged. The inverse
/// moves with them, so the deferred passes rebuild from depth the points the jittered rasteriser
/// drew.
fn jitter_view(view: &mut View, ndc: glam::Vec2) {
    let shift = glam::Mat4::from_translation(ndc.extend(0.0));
    for matrix in [&mut view.view_proj, &mut view.prev_view_proj] {
        *matrix = (shift * glam::Mat4::from_cols_array_2d(matrix)).to_cols_array_2d();
    }
    view.inv_view_proj = glam::Mat4::from_cols_array_2d(&view.view_proj)
        .inverse()
        .to_cols_array_2d();
}

#[cfg(test)]
mod tests {
    use super::{View, jitter_ndc, jitter_pixels, jitter_view};

    #[test]
    fn a_jittered_view_rebuilds_positions_with_the_jittered_inverse() {
        let projection = glam::camera::rh::proj::directx::perspective(1.2, 16.0 / 9.0, 0.1, 100.0)
            * glam::camera::rh::view::look_at_mat4(
                glam::Vec3::new(1.0, 2.0, 3.0),
                glam::Vec3::ZERO,
                glam::Vec3::Y,
            );
        let mut view: View = bytemuck::Zeroable::zeroed();
        view.view_proj = projection.to_cols_array_2d();
        view.prev_view_proj = projection.to_cols_array_2d();
        view.inv_view_proj = projection.inverse().to_cols_array_2d();
        jitter_view(&mut view, jitter_ndc(1, 8, (320, 180)));
        let jittered = glam::Mat4::from_cols_array_2d(&view.view_proj);
        assert_ne!(jittered, projection);
        let point = glam::Vec3::new(0.3, -0.2, 0.5);
        let clip = jittered * point.extend(1.0);
        let rebuilt = glam::Mat4::from_cols_array_2d(&view.inv_view_proj) * (clip / clip.w);
        assert!(
            (rebuilt.truncate() / rebuilt.w - point).length() < 1e-4,
            "{rebuilt}"
        );
    }

    #[test]
    fn jitter_stays_within_half_a_pixel_and_averages_near_zero() {
        let offsets: Vec<(f32, f32)> = (0..8).map(|f| jitter_pixels(f, 8)).collect();
        assert!(
            offsets
                .iter()
                .all(|(x, y)| x.abs() <= 0.5 && y.abs() <= 0.5)
        );
        let mean = offsets
            .iter()
            .fold((0.0, 0.0), |m, o| (m.0 + o.0 / 8.0, m.1 + o.1 / 8.0));
        assert!(mean.0.abs() < 0.07 && mean.1.abs() < 0.07, "{mean:?}");
        assert_ne!(offsets[0], offsets[1]);
        assert_eq!(jitter_pixels(3, 8), jitter_pixels(11, 8));
        assert_ne!(jitter_pixels(3, 16), jitter_pixels(11, 16));
    }
}
