//! The cluster grid: its configuration and its geometry for one camera.
//!
//! Depth slices follow the talk's logarithmic distribution
//! `ZSlice = Near * (Far / Near) ^ (slice / numSlices)` with its "extended near plane and far
//! plane". What that means here (the talk gives no more than those words; this is the common
//! reading from Persson13, which the talk cites):
//!
//! - Slice 0 is a special first slice from the camera near plane to `near_extended` (default
//!   2 m). Without it, a log distribution starting at a 5 cm near plane spends its first slices
//!   on the first few centimetres, where almost nothing is shaded (with 24 slices and 5 cm..200 m
//!   the first three slices would end before 15 cm).
//! - Slices 1..N-1 are logarithmic between `near_extended` and `far_extended` (default 100 m):
//!   boundary `k` (1 <= k <= N) is `near_extended * (far_extended / near_extended) ^ ((k-1)/(N-1))`.
//!   2 m..100 m over 23 slices makes each slice 18.5% deeper than the last, so a cell is about as
//!   deep as it is wide and tall (16.7% and 18.8% of its depth with the DOOM room's 74-degree,
//!   16:9 lens): on the room's camera walk that lists fewer lights that reach no pixel than the
//!   earlier 200 m, whose cells were 22% deep (lights evaluated per light reaching 1.85-1.89 at
//!   64/256/1024 lights against 1.90-1.97; `cargo run -p fg-scene --example light_ratio`).
//! - The last slice's far face is extended to the camera far plane, so nothing between
//!   `far_extended` and the far plane is left without a cell.
//!
//! A shader finds a fragment's slice with one log: `clamp(floor(log2(depth) * slice_log_scale +
//! slice_log_bias), 0, N - 1)` (see [`GridGeometry`]); the CPU uses the boundary table, which
//! agrees with it up to rounding at the boundaries.
//!
//! Cells: `x` left to right, `y` top to bottom (pixel order), `cell_index = x + dim_x * (y +
//! dim_y * slice)`. A cell is the exact frustum piece between two NDC x lines, two NDC y lines and
//! two depths; in the build's clip space (x_ndc, y_ndc, 1/depth) it is an axis-aligned box.
//!
//! The lines are regular in the NDC the rasteriser samples. Under TAA's sub-pixel jitter that is
//! the camera's NDC moved by the frame's offset ([`GridConfig::with_ndc_offset`]), so the cells
//! the build lists tile the jittered image and a pixel's cell (from its position on screen)
//! holds the point it sees; in the camera's own NDC the lines are moved back by the offset.

use crate::camera::Camera;
use crate::volume::FrustumPiece;
use thiserror::Error;

#[derive(Debug, Error, PartialEq)]
pub enum GridError {
    #[error("cluster grid dimensions must all be at least 1, got {dims:?}")]
    ZeroDimension { dims: [u32; 3] },
    #[error(
        "cluster grid dimensions {dims:?} give {cells} cells, more than the {max} a 32-bit offset can address"
    )]
    TooManyCells {
        dims: [u32; 3],
        cells: u64,
        max: u64,
    },
    #[error(
        "cluster grid near_extended and far_extended must be finite with 0 < near_extended < far_extended, got {near_extended} and {far_extended}"
    )]
    ExtendedPlanes {
        near_extended: f32,
        far_extended: f32,
    },
}

/// How the grid is cut. Fields are private so an invalid configuration cannot be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridConfig {
    dims: [u32; 3],
    near_extended: f32,
    far_extended: f32,
    max_rows_per_cell: u32,
    item_list_capacity: u32,
    ndc_offset: [f32; 2],
}

/// The talk's grid: 16 x 8 x 24.
pub const DEFAULT_GRID_DIMS: [u32; 3] = [16, 8, 24];
/// The talk's per-cell worst case in its item-list sizing ("32 bits x 256 x ...").
pub const DEFAULT_MAX_ROWS_PER_CELL: u32 = 256;

impl Default for GridConfig {
    fn default() -> GridConfig {
        GridConfig::new(DEFAULT_GRID_DIMS, 2.0, 100.0).expect("the default grid is valid")
    }
}

impl GridConfig {
    /// A grid with `dims` = [x, y, slices] and the extended planes described in the module doc.
    /// The item-list capacity defaults to the talk's sizing, `256 x dim_x x (dim_y / 2) x dim_z`
    /// rows: the worst case per cell over half the rows of the screen (our reading of its
    /// "Avg Grid Dim Y"). Change it with [`GridConfig::with_item_list_capacity`].
    pub fn new(
        dims: [u32; 3],
        near_extended: f32,
        far_extended: f32,
    ) -> Result<GridConfig, GridError> {
        if dims.contains(&0) {
            return Err(GridError::ZeroDimension { dims });
        }
        let cells = dims.iter().map(|dim| u64::from(*dim)).product::<u64>();
        let max = u64::from(u32::MAX / DEFAULT_MAX_ROWS_PER_CELL);
        if cells > max {
            return Err(GridError::TooManyCells { dims, cells, max });
        }
        if !(near_extended.is_finite()
            && far_extended.is_finite()
            && near_extended > 0.0
            && near_extended < far_extended)
        {
            return Err(GridError::ExtendedPlanes {
                near_extended,
                far_extended,
            });
        }
        let half_rows = dims[1].div_ceil(2);
        let item_list_capacity = DEFAULT_MAX_ROWS_PER_CELL * dims[0] * half_rows * dims[2];
        Ok(GridConfig {
            dims,
            near_extended,
            far_extended,
            max_rows_per_cell: DEFAULT_MAX_ROWS_PER_CELL,
            item_list_capacity,
            ndc_offset: [0.0; 2],
        })
    }

    /// Most lights (and, separately, decals and probes) one cell keeps; more are dropped, least
    /// important first. Clamped to what the count fields hold (4095 / 4095 / 255).
    pub fn with_max_rows_per_cell(mut self, max_rows_per_cell: u32) -> GridConfig {
        self.max_rows_per_cell = max_rows_per_cell;
        self
    }

    /// Rows the item list (the GPU buffer) holds; past it cells are truncated, far slices first.
    pub fn with_item_list_capacity(mut self, item_list_capacity: u32) -> GridConfig {
        self.item_list_capacity = item_list_capacity;
        self
    }

    /// The grid for a projection that moves the camera's NDC by `offset` (TAA's jitter: the
    /// rasterised image's NDC is the camera's plus `offset`), so its cells tile the image the
    /// rasteriser samples. Non-finite components count as 0.
    pub fn with_ndc_offset(mut self, offset: [f32; 2]) -> GridConfig {
        self.ndc_offset = offset.map(|o| if o.is_finite() { o } else { 0.0 });
        self
    }

    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }
    pub fn ndc_offset(&self) -> [f32; 2] {
        self.ndc_offset
    }
    pub fn near_extended(&self) -> f32 {
        self.near_extended
    }
    pub fn far_extended(&self) -> f32 {
        self.far_extended
    }
    pub fn max_rows_per_cell(&self) -> u32 {
        self.max_rows_per_cell
    }
    pub fn item_list_capacity(&self) -> u32 {
        self.item_list_capacity
    }
    pub fn cell_count(&self) -> usize {
        self.dims.iter().map(|dim| *dim as usize).product()
    }
}

/// The grid laid over one camera: slice depths and the projection scales.
#[derive(Clone, Debug, PartialEq)]
pub struct GridGeometry {
    pub dims: [u32; 3],
    /// `dims[2] + 1` view depths; slice `k` spans `slice_boundaries[k]..slice_boundaries[k + 1]`.
    pub slice_boundaries: Vec<f32>,
    /// `ndc_x = scale_x * x_view / depth`.
    pub scale_x: f32,
    /// `ndc_y = scale_y * y_view / depth`.
    pub scale_y: f32,
    /// Shader slice lookup: `clamp(floor(log2(depth) * slice_log_scale + slice_log_bias), 0, N-1)`.
    pub slice_log_scale: f32,
    pub slice_log_bias: f32,
    /// The rasterised image's NDC less the camera's ([`GridConfig::with_ndc_offset`]): the grid
    /// is regular in the former; column and row ranges are in the latter.
    pub ndc_offset: [f32; 2],
}

impl GridGeometry {
    pub fn new(camera: &Camera, grid: &GridConfig) -> GridGeometry {
        let slice_count = grid.dims[2] as usize;
        let (near, far) = (camera.near(), camera.far());
        // Extended planes are clamped into the camera's range so every slice stays non-empty.
        let near_extended = grid.near_extended.clamp(near, far);
        let far_extended = grid.far_extended.clamp(near_extended, far);
        let mut slice_boundaries = Vec::with_capacity(slice_count + 1);
        slice_boundaries.push(near);
        let log_slices = (slice_count - 1) as f32;
        let ratio = far_extended / near_extended;
        for boundary in 1..slice_count {
            slice_boundaries.push(near_extended * ratio.powf((boundary - 1) as f32 / log_slices));
        }
        slice_boundaries.push(far);
        let (slice_log_scale, slice_log_bias) = if slice_count > 1 && ratio > 1.0 {
            let scale = log_slices / ratio.log2();
            (scale, 1.0 - near_extended.log2() * scale)
        } else {
            (0.0, 0.0)
        };
        GridGeometry {
            dims: grid.dims,
            slice_boundaries,
            scale_x: camera.scale_x(),
            scale_y: camera.scale_y(),
            slice_log_scale,
            slice_log_bias,
            ndc_offset: grid.ndc_offset,
        }
    }

    pub fn cell_count(&self) -> usize {
        self.dims.iter().map(|dim| *dim as usize).product()
    }

    pub fn cell_index(&self, x: u32, y: u32, slice: u32) -> usize {
        (x + self.dims[0] * (y + self.dims[1] * slice)) as usize
    }

    /// (x, y, slice) of a cell index.
    pub fn cell_coords(&self, cell_index: usize) -> (u32, u32, u32) {
        let cell = cell_index as u32;
        let per_slice = self.dims[0] * self.dims[1];
        (
            cell % self.dims[0],
            (cell % per_slice) / self.dims[0],
            cell / per_slice,
        )
    }

    /// Camera NDC x range of column `x`.
    pub fn column_ndc(&self, x: u32) -> (f32, f32) {
        let width = 2.0 / self.dims[0] as f32;
        let shift = self.ndc_offset[0];
        (
            -1.0 + x as f32 * width - shift,
            -1.0 + (x + 1) as f32 * width - shift,
        )
    }

    /// Camera NDC y range of row `y` (row 0 is the top of the screen).
    pub fn row_ndc(&self, y: u32) -> (f32, f32) {
        let height = 2.0 / self.dims[1] as f32;
        let shift = self.ndc_offset[1];
        (
            1.0 - (y + 1) as f32 * height - shift,
            1.0 - y as f32 * height - shift,
        )
    }

    /// Depth range of slice `slice`.
    pub fn slice_depths(&self, slice: u32) -> (f32, f32) {
        (
            self.slice_boundaries[slice as usize],
            self.slice_boundaries[slice as usize + 1],
        )
    }

    /// The slice holding view depth `depth`, clamped into the grid.
    pub fn slice_of_depth(&self, depth: f32) -> u32 {
        let inner = &self.slice_boundaries[1..self.slice_boundaries.len() - 1];
        inner.partition_point(|boundary| *boundary <= depth) as u32
    }

    /// The exact view-space shape of one cell, for the reference test.
    pub fn frustum_piece(&self, cell_index: usize) -> FrustumPiece {
        let (x, y, slice) = self.cell_coords(cell_index);
        let (x_low, x_high) = self.column_ndc(x);
        let (y_low, y_high) = self.row_ndc(y);
        let (depth_near, depth_far) = self.slice_depths(slice);
        FrustumPiece {
            ndc_min: [f64::from(x_low), f64::from(y_low)],
            ndc_max: [f64::from(x_high), f64::from(y_high)],
            depth_near: f64::from(depth_near),
            depth_far: f64::from(depth_far),
            scale_x: f64::from(self.scale_x),
            scale_y: f64::from(self.scale_y),
        }
    }
}

/// [`GridGeometry::slice_of_depth`] in constant time, for the cluster build's per-item depth
/// bounds (two per item; the binary search cost ~45 instructions each).
///
/// A positive float's bits grow with its value, so `bits >> BUCKET_SHIFT` (sign, exponent and
/// top three mantissa bits) cuts every f32 into buckets of 1/8 octave. Per bucket the table
/// holds how many inner boundaries lie at or below the bucket's lowest depth: never more than
/// the answer for a depth in the bucket, so counting on from it through the boundary table (one
/// or two compares with the default grid, whose slices are 1/3 octave deep) ends exactly where
/// the binary search does. Negative depths, and the buckets holding NaNs (and +inf), start from 0,
/// which the count keeps for NaN, whose compares are false. The table covers all 4096 buckets, so
/// a depth needs no clamp and no check. Tables that are not sorted, not finite, start at a depth
/// <= 0 or have more than 65535 inner boundaries use the binary search.
pub(crate) struct SliceLookup<'a> {
    geometry: &'a GridGeometry,
    /// `slice_boundaries` without the first and last: the ones `slice_of_depth` searches.
    inner: &'a [f32],
    /// Inner boundaries at or below each bucket's lowest depth; `None`: use the binary search.
    start: Option<Box<[u16; SLICE_LOOKUP_BUCKETS]>>,
}

/// Mantissa bits dropped from a depth's bits to get its bucket (23 - 3: 8 buckets per octave).
const BUCKET_SHIFT: u32 = 20;
/// Buckets of every 32-bit pattern.
const SLICE_LOOKUP_BUCKETS: usize = 1 << (32 - BUCKET_SHIFT);
/// The first bucket of +inf and the NaNs.
const NON_FINITE_BUCKET: usize = (0x7f80_0000 >> BUCKET_SHIFT) as usize;

impl<'a> SliceLookup<'a> {
    pub(crate) fn new(geometry: &'a GridGeometry) -> SliceLookup<'a> {
        let boundaries = &geometry.slice_boundaries;
        let inner = &boundaries[1..boundaries.len().max(2) - 1];
        // `<=` is false for NaN, so a NaN boundary also falls back to the binary search.
        let usable = inner.first().is_some_and(|first| *first > 0.0)
            && inner.last().is_some_and(|last| last.is_finite())
            && inner.windows(2).all(|pair| pair[0] <= pair[1])
            && inner.len() <= usize::from(u16::MAX);
        let start = usable.then(|| {
            // Zero below the first boundary's bucket, for negative depths and for NaN.
            let mut start: Box<[u16; SLICE_LOOKUP_BUCKETS]> = vec![0; SLICE_LOOKUP_BUCKETS]
                .into_boxed_slice()
                .try_into()
                .expect("the length is the bucket count");
            let first = bucket_of(inner[0]);
            let last = bucket_of(inner[inner.len() - 1]);
            let mut below = 0;
            for (bucket, start) in start.iter_mut().enumerate().take(last + 1).skip(first + 1) {
                let lowest = f32::from_bits((bucket as u32) << BUCKET_SHIFT);
                while below < inner.len() && inner[below] <= lowest {
                    below += 1;
                }
                *start = below as u16;
            }
            // Past the last boundary's bucket every finite depth is above all of them.
            start[last + 1..NON_FINITE_BUCKET].fill(inner.len() as u16);
            start
        });
        SliceLookup {
            geometry,
            inner,
            start,
        }
    }

    /// Exactly [`GridGeometry::slice_of_depth`].
    #[inline(always)]
    pub(crate) fn slice_of_depth(&self, depth: f32) -> u32 {
        let Some(start) = &self.start else {
            return self.binary_search(depth);
        };
        let mut slice = usize::from(start[bucket_of(depth)]);
        // A bucket holds at most one boundary when there are under eight slices an octave (the
        // default grid has two): the first step is taken without a branch on the depth, whose
        // outcome is a coin toss.
        slice += usize::from(
            self.inner
                .get(slice)
                .is_some_and(|boundary| *boundary <= depth),
        );
        while let Some(boundary) = self.inner.get(slice)
            && *boundary <= depth
        {
            slice += 1;
        }
        slice as u32
    }

    /// The rare case, out of line so the table path keeps its registers.
    #[cold]
    #[inline(never)]
    fn binary_search(&self, depth: f32) -> u32 {
        self.geometry.slice_of_depth(depth)
    }
}

/// A float's bucket: the top 12 bits of its pattern (every pattern has one, NaN included).
#[inline(always)]
fn bucket_of(depth: f32) -> usize {
    (depth.to_bits() >> BUCKET_SHIFT) as usize
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn camera(near: f32, far: f32) -> Camera {
        Camera::new(
            Vec3::ZERO,
            Vec3::NEG_Z,
            Vec3::Y,
            60.0,
            16.0 / 9.0,
            near,
            far,
        )
        .unwrap()
    }

    #[test]
    fn slices_follow_the_extended_log_distribution() {
        let geometry = GridGeometry::new(&camera(0.05, 1000.0), &GridConfig::default());
        let boundaries = &geometry.slice_boundaries;
        assert_eq!(boundaries.len(), 25);
        assert_eq!(boundaries[0], 0.05);
        assert_eq!(boundaries[1], 2.0);
        assert_eq!(boundaries[24], 1000.0);
        // Slices 1..23 share one depth ratio, and boundary 24 of the pure formula would be 100 m.
        let ratio = (100.0f32 / 2.0).powf(1.0 / 23.0);
        for k in 1..23 {
            assert!((boundaries[k + 1] / boundaries[k] - ratio).abs() < 1e-4);
        }
        assert!((boundaries[23] * ratio - 100.0).abs() < 0.01);
    }

    #[test]
    fn shader_log_lookup_agrees_with_boundaries() {
        let geometry = GridGeometry::new(&camera(0.05, 1000.0), &GridConfig::default());
        for step in 0..2000 {
            let depth = 0.05 * 1.0057f32.powi(step);
            if depth > 1000.0 {
                break;
            }
            let shader = (depth.log2() * geometry.slice_log_scale + geometry.slice_log_bias)
                .floor()
                .clamp(0.0, 23.0) as u32;
            let cpu = geometry.slice_of_depth(depth);
            let (low, high) = geometry.slice_depths(cpu);
            assert!(low <= depth && depth <= high, "{depth} not in slice {cpu}");
            // Away from a boundary both lookups agree.
            if (depth / low - 1.0).abs() > 1e-4 && (high / depth - 1.0).abs() > 1e-4 {
                assert_eq!(shader, cpu, "depth {depth}");
            }
        }
    }

    #[test]
    fn slice_lookup_matches_the_binary_search() {
        let mut rng = crate::rng::SplitMix64::new(5);
        let grids = [
            GridConfig::default(),
            GridConfig::new([4, 4, 1], 2.0, 200.0).unwrap(),
            GridConfig::new([4, 4, 2], 2.0, 200.0).unwrap(),
            GridConfig::new([4, 4, 300], 0.01, 1e6).unwrap(),
            GridConfig::new([4, 4, 24], 2.0, 3.0).unwrap(),
        ];
        let cameras = [camera(0.05, 1000.0), camera(0.1, 1.0), camera(1e-3, 1e7)];
        for grid in &grids {
            for camera in &cameras {
                let geometry = GridGeometry::new(camera, grid);
                let lookup = SliceLookup::new(&geometry);
                let check = |depth: f32| {
                    assert_eq!(
                        lookup.slice_of_depth(depth),
                        geometry.slice_of_depth(depth),
                        "depth {depth} in {:?}",
                        geometry.slice_boundaries
                    );
                };
                for boundary in geometry.slice_boundaries.clone() {
                    for ulps in -2i32..=2 {
                        check(f32::from_bits(boundary.to_bits().wrapping_add_signed(ulps)));
                    }
                }
                for special in [
                    0.0,
                    -0.0,
                    -1.0,
                    f32::NAN,
                    f32::INFINITY,
                    f32::NEG_INFINITY,
                    f32::MAX,
                    1e-40,
                ] {
                    check(special);
                }
                for _ in 0..2000 {
                    check(10f32.powf(rng.unit() * 12.0 - 4.0));
                }
            }
        }
    }

    #[test]
    fn cell_coordinates_round_trip() {
        let geometry = GridGeometry::new(&camera(0.1, 100.0), &GridConfig::default());
        for cell in [0, 1, 15, 16, 127, 128, 3071] {
            let (x, y, slice) = geometry.cell_coords(cell);
            assert_eq!(geometry.cell_index(x, y, slice), cell);
        }
        assert_eq!(geometry.row_ndc(0), (0.75, 1.0));
        assert_eq!(geometry.column_ndc(0), (-1.0, -0.875));
    }

    #[test]
    fn an_ndc_offset_moves_the_lines_back_into_camera_ndc() {
        let grid = GridConfig::default().with_ndc_offset([0.25, -0.5]);
        let geometry = GridGeometry::new(&camera(0.1, 100.0), &grid);
        assert_eq!(geometry.column_ndc(0), (-1.25, -1.125));
        assert_eq!(geometry.row_ndc(0), (1.25, 1.5));
        let nan = GridConfig::default().with_ndc_offset([f32::NAN, f32::INFINITY]);
        assert_eq!(nan.ndc_offset(), [0.0, 0.0]);
    }

    #[test]
    fn invalid_configs_are_errors() {
        assert!(matches!(
            GridConfig::new([16, 0, 24], 2.0, 200.0),
            Err(GridError::ZeroDimension { .. })
        ));
        assert!(matches!(
            GridConfig::new([16, 8, 24], 2.0, 1.0),
            Err(GridError::ExtendedPlanes { .. })
        ));
        assert!(matches!(
            GridConfig::new([16, 8, 24], f32::NAN, 1.0),
            Err(GridError::ExtendedPlanes { .. })
        ));
    }

    #[test]
    fn single_slice_and_short_camera_stay_valid() {
        let one = GridConfig::new([4, 4, 1], 2.0, 200.0).unwrap();
        let geometry = GridGeometry::new(&camera(0.1, 10.0), &one);
        assert_eq!(geometry.slice_boundaries, vec![0.1, 10.0]);
        // A camera whose far plane is before near_extended: boundaries clamp, stay sorted.
        let geometry = GridGeometry::new(&camera(0.1, 1.0), &GridConfig::default());
        assert!(
            geometry
                .slice_boundaries
                .windows(2)
                .all(|pair| pair[0] <= pair[1])
        );
    }
}
