//! Runs a compiled schedule on wgpu's single queue, in the schedule's submission order.
//!
//! Everything that does not change from frame to frame is done once in [`Executor::new`]:
//! physical resources, pass objects and pipelines, and per submission the resources, views and
//! bind group its pass gets. A repetition then walks the submissions, records each pass after a
//! timestamp, and submits the whole repetition as one command buffer: queue assignment and waits
//! are honoured as order.
//!
//! Labels: every texture, view, bind group and pipeline carries its graph name, and every render or
//! compute pass its graph name and frame (`"tonemap [frame 1]"`, [`PassInputs::label`]), which
//! wgpu turns into a debug group around the pass. Encoder-level debug groups are left out: on Mesa
//! 22.3's lavapipe an encoder-level `push_debug_group` around a pass crashes the driver (SIGSEGV);
//! encoder-level markers and groups or markers inside a pass work (the scene's draw is a group).
//!
//! One *repetition* runs the schedule's unrolled frames once; a run repeats it.

use std::borrow::Cow;
use std::collections::HashMap;
use std::time::Instant;

use fg_graph::desc::{Lifetime, Usage};
use fg_graph::graph::{Graph, PassId};
use fg_graph::schedule::{InstanceCopy, Schedule};

use crate::binding_check::{BindingError, bindable, binding_targets, check_bindings_with};
use crate::clobber::Clobber;
use crate::cpu_clock::Stamp;
use crate::device::Gpu;
use crate::layout::resource_layout;
use crate::readback::{ReadbackError, RgbaImage, read_texture};
use crate::registry::{Pass, PassInputs, Registry, SetupContext, SetupError};
use crate::resources::{Bound, Resources};
use crate::scene::Scene;
use crate::shader::CheckedShader;
use crate::timer::Timer;

#[derive(Clone, Copy, Debug)]
pub struct ExecOptions {
    /// Fill each transient with a loud pattern when it is acquired.
    pub clobber: bool,
    /// Every transient texture its own (the schedule decides buffer offsets: compile it with `no_alias` too).
    pub no_alias: bool,
    /// Which frame of the scene (camera path, world time) each rendered frame shows.
    pub scene_clock: SceneClock,
    /// Dynamic resolution: the share of the output's width and height the passes before TAA
    /// render (in [0.5, 1]; 1 renders the whole target). See [`render_scale`];
    /// [`Executor::set_scale`] changes it between repetitions.
    pub scale: f32,
}

impl Default for ExecOptions {
    fn default() -> Self {
        ExecOptions {
            clobber: false,
            no_alias: false,
            scene_clock: SceneClock::default(),
            scale: 1.0,
        }
    }
}

/// The smallest dynamic-resolution scale.
pub const MIN_SCALE: f32 = 0.5;

/// Per axis, the share of a full-size target the passes before TAA render at `scale` of an
/// output of `resolution`: the render size `round(resolution * scale)` (at least 1) over the
/// output size, so the rendered rectangle is whole pixels of the full-size targets. `scale` is
/// clamped to [0.5, 1] (NaN is 1); exactly `[1.0, 1.0]` at 1.
pub fn render_scale(resolution: (u32, u32), scale: f32) -> [f32; 2] {
    let scale = if scale.is_nan() {
        1.0
    } else {
        scale.clamp(MIN_SCALE, 1.0)
    };
    let axis = |size: u32| {
        let size = size.max(1);
        let rendered = (size as f32 * scale).round().clamp(1.0, size as f32);
        rendered / size as f32
    };
    [axis(resolution.0), axis(resolution.1)]
}

/// The scene frame a rendered frame shows. The executor's own frame counter (history parity,
/// TAA jitter, once-only passes) always runs; the scene's may start later or stand still, so a
/// sweep can settle TAA on one camera of the path, or approach it along the path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneClock {
    /// Rendered frame `n` shows scene frame `start + n`.
    Running { start: u64 },
    /// Every rendered frame shows scene frame `at` (the camera and the world stand still).
    Held { at: u64 },
}

impl Default for SceneClock {
    fn default() -> Self {
        SceneClock::Running { start: 0 }
    }
}

impl SceneClock {
    /// The scene frame rendered frame `frame` shows, and the one before it (for velocity).
    pub fn scene_frames(self, frame: u64) -> (u64, u64) {
        match self {
            SceneClock::Running { start } => (start + frame, (start + frame).saturating_sub(1)),
            SceneClock::Held { at } => (at, at),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    #[error("{} shader binding error(s); first: {}", errors.len(), errors[0])]
    Bindings { errors: Vec<BindingError> },
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Readback(#[from] ReadbackError),
}

/// Measurements of one repetition.
#[derive(Clone, Debug, Default)]
pub struct Repetition {
    /// Frames of the schedule it ran (the first `frames`).
    pub frames: u32,
    /// Per submission of the schedule: GPU ms, when timestamps are on and it ran.
    pub gpu_ms: Vec<Option<f64>>,
    /// Per submission: CPU ms spent in the pass's own `record`.
    pub record_ms: Vec<Option<f64>>,
    /// Wall ms outside the passes' `record` calls, from creating the encoder to the return of
    /// `Queue::submit`: lookups, clobber, timestamps, encoder, finish, submit.
    pub overhead_ms: f64,
    /// The same span in the recording thread's CPU time (see [`crate::cpu_clock`]).
    pub overhead_cpu_ms: f64,
    /// CPU ms from the start of recording until the GPU finished.
    pub wall_ms: f64,
    /// Where `overhead_ms` went.
    pub breakdown: Breakdown,
}

/// The executor's time in one repetition by phase, in ms: wall time, and for the phases where the
/// recording thread can lose its core to the driver (on lavapipe the GPU is the CPU) also its CPU time.
///
/// wgpu 30 encodes lazily: a pass's `begin_*_pass`, `set_*` and `draw`/`dispatch` calls only
/// queue commands, and `CommandEncoder::finish` validates them, tracks resource state, inserts
/// barriers and calls the backend. So `finish` also holds the backend's share of the passes'
/// own commands, which no executor can avoid.
#[derive(Clone, Copy, Debug, Default)]
pub struct Breakdown {
    /// Creating the command encoder.
    pub encoder: f64,
    /// The walk over the submissions outside `record`: prepared lookups, clobbers, timestamps.
    pub walk: f64,
    /// Resolving the timestamp queries into the readback buffer.
    pub resolve: f64,
    /// `CommandEncoder::finish`, wall and thread CPU.
    pub finish: f64,
    pub finish_cpu: f64,
    /// `Queue::submit`, wall and thread CPU.
    pub submit: f64,
    pub submit_cpu: f64,
}

impl Breakdown {
    /// Adds `other` (to average over repetitions).
    pub fn add(&mut self, other: &Breakdown) {
        self.encoder += other.encoder;
        self.walk += other.walk;
        self.resolve += other.resolve;
        self.finish += other.finish;
        self.finish_cpu += other.finish_cpu;
        self.submit += other.submit;
        self.submit_cpu += other.submit_cpu;
    }

    /// Every figure times `factor`.
    pub fn scaled(&self, factor: f64) -> Breakdown {
        Breakdown {
            encoder: self.encoder * factor,
            walk: self.walk * factor,
            resolve: self.resolve * factor,
            finish: self.finish * factor,
            finish_cpu: self.finish_cpu * factor,
            submit: self.submit * factor,
            submit_cpu: self.submit_cpu * factor,
        }
    }
}

/// What one submission needs, prepared once.
struct Prepared {
    /// `"pass [frame f]"`: see [`PassInputs::label`].
    label: String,
    inputs: Vec<(Usage, Bound)>,
    bind_group: Option<wgpu::BindGroup>,
    /// Transients acquired here (first access), to clobber.
    acquired: Vec<Bound>,
}

/// Per-repetition bookkeeping, kept so that a repetition allocates nothing while it records.
#[derive(Default)]
struct Scratch {
    record_ms: Vec<Option<f64>>,
    /// The submissions run, in order: span k is timestamps k..k+1.
    spans: Vec<usize>,
}

pub struct Executor {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pub graph: Graph,
    pub schedule: Schedule,
    pub resources: Resources,
    passes: Vec<Option<Box<dyn Pass>>>,
    /// `[parity][submission]`: parity 1 swaps every History pair (a repetition starting at an odd
    /// frame); one parity when the graph has no History resource.
    prepared: Vec<Vec<Prepared>>,
    clobber: Option<Clobber>,
    timer: Option<Timer>,
    scratch: Scratch,
    frames: u64,
    /// Which scene frame each rendered frame shows; `restart` changes it.
    scene_clock: SceneClock,
    /// Dynamic resolution ([`ExecOptions::scale`]); `set_scale` changes it.
    scale: f32,
}

impl Executor {
    pub fn new(
        gpu: &Gpu,
        graph: &Graph,
        schedule: &Schedule,
        registry: &Registry,
        options: &ExecOptions,
    ) -> Result<Executor, ExecError> {
        let errors = check_bindings_with(graph, registry);
        if !errors.is_empty() {
            return Err(ExecError::Bindings { errors });
        }
        let device = &gpu.device;
        let scene = Scene::new(device, graph.resolution);
        let resources = Resources::new(
            device,
            graph,
            schedule,
            options.no_alias,
            options.clobber,
            gpu.adapter.is_gl(),
            &|pass, usage| {
                registry
                    .kind(&graph.pass(pass).kind)
                    .map_or(wgpu::TextureUsages::empty(), |kind| {
                        kind.internal_usage(usage)
                    })
            },
        );

        let mut modules: HashMap<&str, (wgpu::ShaderModule, std::sync::Arc<CheckedShader>)> =
            HashMap::new();
        let mut layouts: Vec<Option<wgpu::BindGroupLayout>> = vec![None; graph.passes.len()];
        let mut passes: Vec<Option<Box<dyn Pass>>> =
            (0..graph.passes.len()).map(|_| None).collect();
        for submission in &schedule.submissions {
            let id = submission.pass;
            if passes[id.index()].is_some() {
                continue;
            }
            let pass = graph.pass(id);
            let Some(kind) = registry.kind(&pass.kind) else {
                return Err(SetupError::UnknownKind {
                    pass: pass.name.to_string(),
                    span: pass.span.clone(),
                    kind: pass.kind.to_string(),
                    known: registry.names().join(", "),
                }
                .into());
            };
            let checked = registry.shader(kind.name).ok().flatten();
            if let Some(checked) = &checked {
                modules.entry(kind.name).or_insert_with(|| {
                    // Without subgroup operations, the module with subgroups of one lane.
                    let naga = match &checked.single_lane {
                        Some(single_lane)
                            if !device.features().contains(wgpu::Features::SUBGROUP) =>
                        {
                            single_lane
                        }
                        _ => &checked.module,
                    };
                    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some(kind.name),
                        source: wgpu::ShaderSource::Naga(Cow::Owned(naga.clone())),
                    });
                    (module, checked.clone())
                });
                layouts[id.index()] =
                    resource_layout(device, graph, pass, kind.decl.as_ref(), checked);
            }
            let shader = modules
                .get(kind.name)
                .map(|(module, checked)| (module, checked.as_ref()));
            let ctx = SetupContext {
                device,
                queue: &gpu.queue,
                graph,
                schedule,
                pass: id,
                shader,
                resource_layout: layouts[id.index()].as_ref(),
                scene: &scene,
            };
            passes[id.index()] = Some((kind.create)(&ctx)?);
        }

        // A repetition that starts at an odd frame (after an odd schedule, or after a partial
        // repetition: `--watch` runs one frame at a time) uses the History pairs swapped.
        let history = graph
            .resources
            .iter()
            .any(|r| r.lifetime == Lifetime::History);
        let parities = if history { 2 } else { 1 };
        let prepared = (0..parities)
            .map(|parity| {
                (0..schedule.submissions.len())
                    .map(|s| {
                        prepare(
                            device, graph, schedule, &resources, &layouts, registry, s, parity,
                        )
                    })
                    .collect()
            })
            .collect();
        let clobber = options.clobber.then(|| {
            let largest = resources
                .arena_plan
                .range_of
                .iter()
                .flatten()
                .map(|(_, bytes)| *bytes)
                .max()
                .unwrap_or(0);
            Clobber::new(device, largest)
        });
        let timer = gpu
            .timestamps
            .then(|| Timer::new(device, &gpu.queue, schedule.submissions.len()));
        Ok(Executor {
            device: device.clone(),
            queue: gpu.queue.clone(),
            graph: graph.clone(),
            schedule: schedule.clone(),
            resources,
            passes,
            prepared,
            clobber,
            timer,
            scratch: Scratch {
                record_ms: Vec::with_capacity(schedule.submissions.len()),
                spans: Vec::with_capacity(schedule.submissions.len()),
            },
            frames: 0,
            scene_clock: options.scene_clock,
            scale: options.scale,
        })
    }

    /// Every pass's warnings so far, as `(pass name, message)`, in pass order.
    pub fn pass_warnings(&self) -> Vec<(String, String)> {
        self.passes
            .iter()
            .enumerate()
            .filter_map(|(id, pass)| Some((id, pass.as_ref()?)))
            .flat_map(|(id, pass)| {
                let name = &self.graph.passes[id].name;
                pass.warnings()
                    .into_iter()
                    .map(move |message| (name.to_string(), message))
            })
            .collect()
    }

    /// Frames rendered so far.
    /// Starts the run again from frame 0, showing the scene frames `clock` gives: passes see no
    /// history (TAA's first frame, SSR's), as on a fresh executor, while pipelines, pooled memory
    /// and caches are kept. A sweep measures many cameras on one executor this way.
    pub fn restart(&mut self, clock: SceneClock) {
        self.frames = 0;
        self.scene_clock = clock;
    }

    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The dynamic-resolution scale of the repetitions from now on (see [`render_scale`]): a
    /// controller sets it between repetitions; TAA's full-size history carries over.
    pub fn set_scale(&mut self, scale: f32) {
        self.scale = scale;
    }

    /// The scale the next repetition renders at, as [`render_scale`] gives it per axis.
    pub fn render_scale(&self) -> [f32; 2] {
        render_scale(self.graph.resolution, self.scale)
    }

    /// Runs the first `frames` frames of the schedule (all of them when `frames >= schedule.frames`)
    /// and waits for the GPU.
    ///
    /// The whole repetition is one command encoder and one `Queue::submit`, in the schedule's
    /// submission order. Between consecutive submissions one timestamp both ends the earlier and
    /// starts the later (n + 1 timestamps for n submissions), resolved once at the end. Nothing is
    /// allocated between creating the encoder and submitting it.
    pub fn run_repetition(&mut self, frames: u32) -> Repetition {
        let frames = frames.clamp(1, self.schedule.frames.max(1));
        let parity = (self.frames % self.prepared.len() as u64) as usize;
        let n = self.schedule.submissions.len();
        self.scratch.record_ms.clear();
        self.scratch.record_ms.resize(n, None);
        self.scratch.spans.clear();
        let scratch = &mut self.scratch;
        let render_scale = render_scale(self.graph.resolution, self.scale);

        let started = Stamp::now();
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some(&self.graph.name),
            });
        let encoded = Instant::now();
        let mut recording = 0.0;
        // Thread CPU time spent inside record() (a pass may wait on worker threads, e.g. the
        // cluster build on rayon, so its wall time is not its thread's CPU time).
        let mut recording_cpu = 0.0;
        for (s, submission) in self.schedule.submissions.iter().enumerate() {
            if submission.frame >= frames {
                continue;
            }
            let prepared = &self.prepared[parity][s];
            if let Some(clobber) = &self.clobber {
                for bound in &prepared.acquired {
                    match bound {
                        Bound::Texture { texture, .. } => {
                            clobber.texture(&mut encoder, texture, "clobber")
                        }
                        Bound::Buffer {
                            buffer,
                            offset,
                            size,
                        } => clobber.buffer(&mut encoder, buffer, *offset, *size),
                    }
                }
            }
            if let Some(timer) = &self.timer {
                timer.write(&mut encoder, scratch.spans.len());
            }
            let frame = self.frames + submission.frame as u64;
            let (scene_frame, previous_scene_frame) = self.scene_clock.scene_frames(frame);
            let inputs = PassInputs {
                name: &self.graph.pass(submission.pass).name,
                label: &prepared.label,
                resources: &prepared.inputs,
                bind_group: prepared.bind_group.as_ref(),
                frame,
                scene_frame,
                previous_scene_frame,
                render_scale,
            };
            let pass_started = Stamp::now();
            if let Some(pass) = self.passes[submission.pass.index()].as_mut() {
                pass.record(&mut encoder, &inputs);
            }
            let (ms, cpu_ms) = pass_started.ms_to(&Stamp::now());
            recording += ms;
            recording_cpu += cpu_ms;
            scratch.record_ms[s] = Some(ms);
            scratch.spans.push(s);
        }
        if let Some(timer) = &self.timer {
            timer.write(&mut encoder, scratch.spans.len()); // the end of the last span
        }
        let walked = Instant::now();
        if let Some(timer) = &self.timer {
            timer.resolve(&mut encoder, scratch.spans.len());
        }
        let resolved = Stamp::now();
        let commands = encoder.finish();
        let finished = Stamp::now();
        self.queue.submit([commands]);
        let submitted = Stamp::now();

        let ms = |from: Instant, to: Instant| (to - from).as_secs_f64() * 1e3;
        let (finish, finish_cpu) = resolved.ms_to(&finished);
        let (submit, submit_cpu) = finished.ms_to(&submitted);
        let breakdown = Breakdown {
            encoder: ms(started.wall, encoded),
            walk: ms(encoded, walked) - recording,
            resolve: ms(walked, resolved.wall),
            finish,
            finish_cpu,
            submit,
            submit_cpu,
        };
        let (overhead_ms, overhead_cpu_ms) = started.ms_to(&submitted);
        let mut gpu_ms = vec![None; n];
        match &self.timer {
            Some(timer) => {
                let spans = &self.scratch.spans;
                for (s, ms) in spans.iter().zip(timer.read(&self.device, spans.len())) {
                    gpu_ms[*s] = Some(ms);
                }
            }
            None => {
                crate::device::wait_until_idle(&self.device);
            }
        }
        self.frames += frames as u64;
        Repetition {
            frames,
            gpu_ms,
            record_ms: self.scratch.record_ms.clone(),
            overhead_ms: overhead_ms - recording,
            overhead_cpu_ms: overhead_cpu_ms - recording_cpu,
            wall_ms: started.wall.elapsed().as_secs_f64() * 1e3,
            breakdown,
        }
    }

    /// Reads back an Imported (or any single-instance) texture resource, e.g. the backbuffer.
    pub fn read_output(&self, resource: &str) -> Result<RgbaImage, ExecError> {
        let missing = || ReadbackError::NoSuchOutput(resource.to_string());
        let id = self.graph.resource_by_name(resource).ok_or_else(missing)?;
        let instance = self
            .schedule
            .instances
            .iter()
            .position(|i| i.resource == id && i.copy == InstanceCopy::Single)
            .ok_or_else(missing)?;
        let texture = self.resources.plan.texture_of[instance].ok_or_else(missing)?;
        Ok(read_texture(
            &self.device,
            &self.queue,
            &self.resources.textures[texture],
        )?)
    }

    /// The pass ids that run, in first-submission order.
    pub fn scheduled_passes(&self) -> Vec<PassId> {
        let mut seen = Vec::new();
        for s in &self.schedule.submissions {
            if !seen.contains(&s.pass) {
                seen.push(s.pass);
            }
        }
        seen
    }
}

#[allow(clippy::too_many_arguments)]
fn prepare(
    device: &wgpu::Device,
    graph: &Graph,
    schedule: &Schedule,
    resources: &Resources,
    layouts: &[Option<wgpu::BindGroupLayout>],
    registry: &Registry,
    s: usize,
    parity: u32,
) -> Prepared {
    let submission = &schedule.submissions[s];
    let pass = graph.pass(submission.pass);
    let inputs: Vec<(Usage, Bound)> = graph
        .accesses_of(submission.pass)
        .iter()
        .filter_map(|declared| {
            let access = schedule.accesses.of(s).iter().find(|a| {
                schedule.instance(a.instance).resource == declared.resource
                    && a.usage == declared.usage
                    && a.mips == declared.mips
                    && a.layers == declared.layers
            })?;
            Some((
                declared.usage,
                resources.bind(graph, schedule, access, parity)?,
            ))
        })
        .collect();
    let bind_group = layouts[submission.pass.index()]
        .as_ref()
        .and_then(|layout| {
            let shader = registry.shader(&pass.kind).ok().flatten()?;
            let (usages, bindable): (Vec<Usage>, Vec<&Bound>) = inputs
                .iter()
                .filter(|(u, _)| bindable(*u))
                .map(|(u, b)| (*u, b))
                .unzip();
            let decl = registry.kind(&pass.kind).and_then(|k| k.decl);
            let targets = binding_targets(decl.as_ref(), &usages, &shader.bindings);
            let entries: Vec<wgpu::BindGroupEntry> = shader
                .bindings
                .iter()
                .zip(targets)
                .filter_map(|(b, target)| {
                    Some(wgpu::BindGroupEntry {
                        binding: b.binding,
                        resource: bindable.get(target?)?.binding_resource()?,
                    })
                })
                .collect();
            Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(&pass.name),
                layout,
                entries: &entries,
            }))
        });
    let mut seen = Vec::new();
    let acquired = schedule
        .accesses
        .of(s)
        .iter()
        .filter(|a| {
            let instance = schedule.instance(a.instance);
            let first_time = !seen.contains(&a.instance);
            seen.push(a.instance);
            first_time && instance.first == s && graph.resource(instance.resource).is_transient()
        })
        .filter_map(|a| {
            let whole = fg_graph::schedule::InstanceAccess {
                mips: (
                    0,
                    graph
                        .resource(schedule.instance(a.instance).resource)
                        .mips(),
                ),
                layers: (
                    0,
                    graph
                        .resource(schedule.instance(a.instance).resource)
                        .layers(),
                ),
                ..*a
            };
            resources.bind(graph, schedule, &whole, parity)
        })
        .collect();
    Prepared {
        label: format!("{} [frame {}]", pass.name, submission.frame),
        inputs,
        bind_group,
        acquired,
    }
}
