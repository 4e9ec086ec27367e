//! The DOOM room every clustered pass draws: an fg-scene scene (RON + procedural level) built once
//! per (file text, overrides) and shared by the passes of a run, its boxes as one triangle mesh,
//! and the camera of each frame.
//!
//! The world moves with the scene clock (`PassInputs::scene_frame`, as the camera does): the
//! mesh holds the static boxes, then each moving object's box where it stands at time 0, and a
//! [`RoomMesh`] draws each object as one instance whose offset (this scene frame's centre minus
//! time 0's) and previous offset (the previous scene frame's) come from a per-instance vertex
//! buffer. Motion is translation only, so prez's velocity is exact per vertex.

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use bytemuck::{Pod, Zeroable};
use fg_scene::{Camera, Scene};
use wgpu::util::DeviceExt;

use crate::registry::{SetupContext, SetupError};

/// The scene the frame's room passes draw: the frame's `inputs` (`scene`, `lights`, `decals`,
/// `seconds_per_frame`), named once, so every room pass draws the same one.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneParams {
    /// The scene RON, relative to the working directory or to the workspace root.
    pub file: String,
    /// Overrides of the procedural counts (tests and benches sweep them).
    pub lights: Option<u32>,
    pub decals: Option<u32>,
    /// Scene frame `f` shows the camera path and the moving objects at `f * seconds_per_frame`.
    pub seconds_per_frame: f32,
}

impl SceneParams {
    /// The frame's scene, `None` when its `inputs` name none.
    pub fn of(graph: &fg_graph::graph::Graph) -> Option<SceneParams> {
        let inputs = &graph.inputs.values;
        Some(SceneParams {
            file: inputs.scene.clone()?,
            lights: inputs.lights,
            decals: inputs.decals,
            seconds_per_frame: inputs.seconds_per_frame,
        })
    }
}

/// The loaded scene and its mesh (CPU side; each pass makes its own GPU buffers).
pub struct Room {
    pub scene: Scene,
    /// The static boxes, then each moving object's box at time 0.
    pub vertices: Vec<RoomVertex>,
    /// Vertex ranges of `vertices`: the static boxes, then one per moving object.
    pub ranges: Vec<Range<u32>>,
    pub seconds_per_frame: f32,
}

/// One instance of the room mesh (vertex buffer slot 1, per instance): world = position + offset,
/// and the same vertex stood at position + previous a scene frame earlier.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable, PartialEq)]
pub struct RoomInstance {
    pub offset: [f32; 3],
    pub previous: [f32; 3],
}

impl RoomInstance {
    /// `offset` at location 3, `previous` at 4: a pipeline declares those its vertex stage reads
    /// ([`RoomInstance::layout`]).
    pub const ATTRIBUTES: [wgpu::VertexAttribute; 2] =
        wgpu::vertex_attr_array![3 => Float32x3, 4 => Float32x3];

    /// Slot 1's layout with `attributes` (of [`RoomInstance::ATTRIBUTES`]).
    pub fn layout(attributes: &[wgpu::VertexAttribute]) -> wgpu::VertexBufferLayout<'_> {
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<RoomInstance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct RoomVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub material: u32,
}

impl RoomVertex {
    pub const LAYOUT: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<RoomVertex>() as u64,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32],
    };
}

/// What a built scene depends on: the file's path and text, and the overrides.
type SceneKey = (PathBuf, String, Option<u32>, Option<u32>);
/// Scenes built lately, most recent last: the passes of one frame share one build, and a hot
/// reload that keeps the scene file finds it again. Keyed by the file's text, so an edited scene
/// file is rebuilt, never served stale.
type Cache = Mutex<Vec<(SceneKey, Arc<Scene>)>>;
static CACHE: Cache = Mutex::new(Vec::new());
/// How many builds the cache keeps (a few overrides of one scene, as the tests and benches use).
const CACHED_SCENES: usize = 8;

fn resolve(path: &str) -> PathBuf {
    let direct = PathBuf::from(path);
    if direct.exists() {
        return direct;
    }
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/..")).join(path)
}

/// The files the frame's `inputs` name ([`fg_graph::graph::Inputs::files`]), resolved as
/// [`load`] resolves them: what `fgc run --watch` watches beside the frame.
pub fn input_files(graph: &fg_graph::graph::Graph) -> Vec<PathBuf> {
    graph.inputs.files().map(resolve).collect()
}

/// Loads (or finds in the cache) the scene the frame's `inputs` name; refuses a frame that names
/// none.
pub fn load(ctx: &SetupContext<'_>) -> Result<Arc<Room>, SetupError> {
    let Some(params) = SceneParams::of(ctx.graph) else {
        return Err(ctx.error(format!(
            "kind '{}' draws the frame's scene, but the frame names none: add \
             `inputs: (scene: \"scene/scenes/doom_room.ron\")` at the top level of the frame",
            ctx.graph.pass(ctx.pass).kind
        )));
    };
    let path = resolve(&params.file);
    let origin = path.display().to_string();
    // Overrides are the frame's: refused at its pass, before the scene is built.
    for (name, range, value) in [
        ("lights", fg_scene::limits::PROCEDURAL_LIGHTS, params.lights),
        ("decals", fg_scene::limits::PROCEDURAL_DECALS, params.decals),
    ] {
        if let Some(value) = value {
            range
                .check(value as usize)
                .map_err(|message| ctx.input_error(name, format!("scene override: {message}")))?;
        }
    }
    let text = fg_scene::read_scene_source(&path).map_err(|e| ctx.scene_error(e))?;
    let key = (path.clone(), text, params.lights, params.decals);
    let cached = CACHE.lock().ok().and_then(|mut cache| {
        let found = cache.iter().position(|(k, _)| *k == key)?;
        let entry = cache.remove(found);
        let scene = entry.1.clone();
        cache.push(entry);
        Some(scene)
    });
    let scene = match cached {
        Some(scene) => scene,
        None => {
            let mut desc =
                fg_scene::parse_scene_desc(&key.1, &origin).map_err(|e| ctx.scene_error(e))?;
            if let Some(procedural) = desc.procedural.as_mut() {
                if let Some(lights) = params.lights {
                    procedural.lights = lights;
                }
                if let Some(decals) = params.decals {
                    procedural.decals = decals;
                }
            }
            let scene = Arc::new(fg_scene::build_scene(&desc).map_err(|e| ctx.scene_error(e))?);
            if let Ok(mut cache) = CACHE.lock() {
                if cache.len() == CACHED_SCENES {
                    cache.remove(0);
                }
                cache.push((key, scene.clone()));
            }
            scene
        }
    };
    let (vertices, ranges) = mesh(&scene);
    Ok(Arc::new(Room {
        vertices,
        ranges,
        scene: (*scene).clone(),
        seconds_per_frame: params.seconds_per_frame,
    }))
}

/// The static boxes and the moving objects where they stand at time 0, as triangles, and the
/// vertex range of the static boxes and of each object.
fn mesh(scene: &Scene) -> (Vec<RoomVertex>, Vec<Range<u32>>) {
    let mut vertices = Vec::new();
    let mut push = |scene_box: &fg_scene::SceneBox| {
        let start = vertices.len() as u32;
        for [a, b, c] in scene_box.triangles() {
            let normal = (b - a).cross(c - a).normalize_or_zero();
            for p in [a, b, c] {
                vertices.push(RoomVertex {
                    position: p.to_array(),
                    normal: normal.to_array(),
                    material: scene_box.material,
                });
            }
        }
        start..vertices.len() as u32
    };
    let statics = scene
        .boxes
        .iter()
        .map(&mut push)
        .reduce(|a, b| a.start..b.end);
    let mut ranges = vec![statics.unwrap_or(0..0)];
    for object in &scene.moving_objects {
        ranges.push(push(&object.box_at(0.0)));
    }
    (vertices, ranges)
}

impl Room {
    /// The main camera of frame `frame` for a target of `resolution`.
    pub fn camera(&self, frame: u64, resolution: (u32, u32)) -> Camera {
        let aspect = resolution.0 as f32 / resolution.1.max(1) as f32;
        let time = frame as f32 * self.seconds_per_frame;
        // Between two keyframes the camera may pass through its target; the first keyframe
        // (or the default camera of an empty path) always makes one: every keyframe is checked.
        let first = self.scene.camera_path.keyframes.first();
        self.scene
            .camera_at(time, aspect)
            .or_else(|_| self.scene.camera_at(first.map_or(0.0, |k| k.time), aspect))
            .expect("every keyframe of a built scene makes a camera (fg_scene::limits)")
    }

    /// The world time of scene frame `scene_frame` (seconds): the camera's and the objects'.
    pub fn time(&self, scene_frame: u64) -> f32 {
        scene_frame as f32 * self.seconds_per_frame
    }

    /// Every box (static, then the moving objects) where it stands at scene frame `scene_frame`.
    pub fn boxes(&self, scene_frame: u64) -> Vec<fg_scene::SceneBox> {
        self.scene.boxes_at(self.time(scene_frame))
    }

    /// The instances of one frame: the static boxes (no offset), then each moving object moved
    /// from time 0 to `scene_frame`, and from time 0 to `previous_scene_frame`.
    pub fn instances(&self, scene_frame: u64, previous_scene_frame: u64) -> Vec<RoomInstance> {
        let (now, before) = (self.time(scene_frame), self.time(previous_scene_frame));
        std::iter::once(RoomInstance::default())
            .chain(self.scene.moving_objects.iter().map(|object| {
                let origin = object.center_at(0.0);
                RoomInstance {
                    offset: (object.center_at(now) - origin).to_array(),
                    previous: (object.center_at(before) - origin).to_array(),
                }
            }))
            .collect()
    }

    /// The GPU side of the mesh for one pass (labelled `label`), with instance slots for `slots`
    /// frames recorded into one submission (the schedule's unrolled frames, plus one).
    pub fn gpu_mesh(self: &Arc<Self>, ctx: &SetupContext<'_>, label: &str) -> RoomMesh {
        let slots = ctx.schedule.frames.max(1) as u64 + 1;
        let per_slot = self.ranges.len() as u64;
        RoomMesh {
            vertices: ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents: bytemuck::cast_slice(&self.vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
            instances: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("{label} instances")),
                size: slots * per_slot * std::mem::size_of::<RoomInstance>() as u64,
                usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            queue: ctx.queue.clone(),
            room: self.clone(),
            slots,
        }
    }
}

/// A pass's room mesh: the vertices and a ring of per-frame instance slots. Each frame of a
/// submission writes its own slot (the executor records several frames into one encoder, so one
/// slot rewritten per frame would let the last frame's offsets win).
pub struct RoomMesh {
    vertices: wgpu::Buffer,
    instances: wgpu::Buffer,
    queue: wgpu::Queue,
    room: Arc<Room>,
    slots: u64,
}

/// Where one frame's instances sit in a [`RoomMesh`]'s ring (from [`RoomMesh::prepare`]).
#[derive(Clone, Copy, Debug)]
pub struct FrameInstances(u32);

impl RoomMesh {
    /// Writes the frame's instances (the objects at the frame's scene time and the one before)
    /// into its slot; call once per frame before drawing.
    pub fn prepare(&self, inputs: &crate::registry::PassInputs<'_>) -> FrameInstances {
        let per_slot = self.room.ranges.len() as u64;
        let slot = inputs.frame % self.slots;
        let instances = self
            .room
            .instances(inputs.scene_frame, inputs.previous_scene_frame);
        let at = slot * per_slot * std::mem::size_of::<RoomInstance>() as u64;
        self.queue
            .write_buffer(&self.instances, at, bytemuck::cast_slice(&instances));
        FrameInstances((slot * per_slot) as u32)
    }

    /// Draws the whole room: the static boxes and every moving object where `frame` has them.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, frame: FrameInstances) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_vertex_buffer(1, self.instances.slice(..));
        for (index, range) in self.room.ranges.iter().enumerate() {
            if !range.is_empty() {
                let instance = frame.0 + index as u32;
                pass.draw(range.clone(), instance..instance + 1);
            }
        }
    }

    /// Draws the moving objects alone, where `frame` has them.
    pub fn draw_moving(&self, pass: &mut wgpu::RenderPass<'_>, frame: FrameInstances) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_vertex_buffer(1, self.instances.slice(..));
        for (index, range) in self.room.ranges.iter().enumerate().skip(1) {
            if !range.is_empty() {
                let instance = frame.0 + index as u32;
                pass.draw(range.clone(), instance..instance + 1);
            }
        }
    }

    /// Draws the static boxes alone (what a bake sees: the probes; the shadow cache).
    pub fn draw_static(&self, pass: &mut wgpu::RenderPass<'_>, frame: FrameInstances) {
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.set_vertex_buffer(1, self.instances.slice(..));
        let range = self.room.ranges[0].clone();
        if !range.is_empty() {
            pass.draw(range, frame.0..frame.0 + 1);
        }
    }
}
