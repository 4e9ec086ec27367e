//! The run report: per-pass GPU and CPU times, memory beside the compiler's heap plan, and the
//! measured serial frame time beside the simulated two-queue one.

use serde::Serialize;

use fg_graph::graph::{lifetime_name, queue_name};
use fg_graph::schedule::{HeapKind, Schedule};
use fg_graph::simulate::{Timeline, simulate};

use crate::device::AdapterSummary;
use crate::execute::{Executor, Repetition};
use crate::pool::pooled_optimum_bytes;

/// 2: per pass `first_frame_ms` and `steady_ms` instead of one `gpu_ms`; the frame's figures
/// are the first frame and the mean steady frame; the talk's rows.
pub const FORMAT: &str = "fgc-run/2";

/// Every repetition's measurements, in the order they ran.
#[derive(Clone, Debug, Default)]
pub struct Measurements {
    pub repetitions: Vec<Repetition>,
}

/// Per frame rendered (frame 0 first), per pass: the sum of its submissions' values in that frame,
/// `None` where nothing was measured.
type PerFramePerPass = Vec<Vec<Option<f64>>>;

impl Measurements {
    pub fn add(&mut self, repetition: Repetition) {
        self.repetitions.push(repetition);
    }

    /// The repetitions after the first (warm-up), or the first when there is only one: for the
    /// executor's own wall and CPU times, which are measured a repetition at a time.
    fn steady(&self) -> &[Repetition] {
        steady_or_first(&self.repetitions)
    }

    /// `pick(repetition)[s]` summed per frame and pass: a repetition runs frames `start ..
    /// start + frames` of the run, submission s belonging to frame `start + its frame`.
    fn per_frame(
        &self,
        schedule: &Schedule,
        passes: usize,
        pick: impl Fn(&Repetition) -> &[Option<f64>],
    ) -> PerFramePerPass {
        let total: usize = self.repetitions.iter().map(|r| r.frames as usize).sum();
        let mut frames = vec![vec![None; passes]; total];
        let mut start = 0;
        for repetition in &self.repetitions {
            for (submission, value) in schedule.submissions.iter().zip(pick(repetition)) {
                if let (Some(value), true) = (value, submission.frame < repetition.frames) {
                    let slot =
                        &mut frames[start + submission.frame as usize][submission.pass.index()];
                    *slot = Some(slot.unwrap_or(0.0) + value);
                }
            }
            start += repetition.frames as usize;
        }
        frames
    }

    /// Per frame and pass, GPU ms (empty rows without timestamps).
    pub fn gpu_ms_per_frame(&self, schedule: &Schedule, passes: usize) -> PerFramePerPass {
        self.per_frame(schedule, passes, |r| &r.gpu_ms)
    }

    /// Per frame and pass, the CPU ms of the pass's own recording.
    pub fn record_ms_per_frame(&self, schedule: &Schedule, passes: usize) -> PerFramePerPass {
        self.per_frame(schedule, passes, |r| &r.record_ms)
    }

    fn frames(&self) -> u64 {
        self.steady()
            .iter()
            .map(|r| r.frames as u64)
            .sum::<u64>()
            .max(1)
    }

    pub fn overhead_us_per_frame(&self) -> f64 {
        self.steady().iter().map(|r| r.overhead_ms).sum::<f64>() * 1e3 / self.frames() as f64
    }

    pub fn overhead_cpu_us_per_frame(&self) -> f64 {
        self.steady().iter().map(|r| r.overhead_cpu_ms).sum::<f64>() * 1e3 / self.frames() as f64
    }

    pub fn wall_ms_per_frame(&self) -> f64 {
        self.steady().iter().map(|r| r.wall_ms).sum::<f64>() / self.frames() as f64
    }
}

/// One frame of a dynamic-resolution run driven by a GPU budget.
#[derive(Clone, Debug, Serialize)]
pub struct ScaleStep {
    pub frame: u64,
    /// The scale it rendered at (`ExecOptions::scale`) and its share per axis.
    pub scale: f32,
    pub render_scale: [f32; 2],
    /// Its GPU time, the sum of its passes' timestamps (None without timestamps).
    pub gpu_ms: Option<f64>,
    /// The scale the controller set for the next frame.
    pub next_scale: f32,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    pub format: &'static str,
    pub frame: String,
    pub resolution: (u32, u32),
    /// Dynamic resolution: the share of the output's width and height the passes before TAA
    /// rendered (`[1, 1]`: the whole frame), as the executor holds it at the end of the run.
    pub render_scale: [f32; 2],
    /// Under `fgc run --gpu-budget`: every frame's scale and measured GPU time and the scale
    /// the controller chose for the next (absent otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub scale_steps: Vec<ScaleStep>,
    pub frames_rendered: u64,
    pub adapter: AdapterSummary,
    pub passes: Vec<PassTimes>,
    pub frame_time: FrameTime,
    /// The passes grouped as the talk's frame anatomy, beside its costs.
    pub talk_rows: Vec<TalkRow>,
    /// Wall time per frame outside the passes' own recording (encoder to submit).
    pub executor_overhead_us_per_frame: f64,
    /// The same in the recording thread's CPU time (where the GPU is the CPU, wall time also
    /// holds the driver's threads taking the cores).
    pub executor_overhead_cpu_us_per_frame: f64,
    pub memory: Memory,
    pub validation_errors: Vec<String>,
    /// What passes had to leave out or approximate (see `Pass::warnings`).
    pub warnings: Vec<PassWarning>,
}

#[derive(Clone, Debug, Serialize)]
pub struct PassWarning {
    pub pass: String,
    pub message: String,
}

/// A pass's times. The first frame holds one-time work (decal bake, probe capture, pipeline
/// and shader warm-up), so it is reported apart from the steady frames after it.
#[derive(Clone, Debug, Serialize)]
pub struct PassTimes {
    pub pass: String,
    pub kind: String,
    pub queue: &'static str,
    /// GPU ms in the first frame; null without timestamp queries.
    pub first_frame_ms: Option<f64>,
    /// Mean GPU ms over the frames after the first; null without timestamps or a second frame.
    pub steady_ms: Option<f64>,
    /// CPU ms of the pass's own recording, mean over the steady frames (the first without them).
    pub cpu_record_ms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct FrameTime {
    /// GPU ms of the first frame, every pass on one queue, as measured.
    pub first_frame_gpu_ms: Option<f64>,
    /// Mean GPU ms of a frame after the first, one queue as measured: the sum of the passes'
    /// `steady_ms`.
    pub steady_gpu_ms: Option<f64>,
    /// The frames `steady_gpu_ms` is the mean of (frames rendered less the first).
    pub steady_frames: u64,
    /// CPU wall time per frame including the wait for the GPU (repetitions after the first).
    pub measured_wall_ms: f64,
    /// Steady-state frame time two queues would reach with the passes' steady times.
    pub simulated_two_queue_ms: Option<f64>,
    /// The same timeline on one queue: equals `steady_gpu_ms`.
    pub simulated_serial_ms: Option<f64>,
}

/// A row of the talk's "Anatomy of a Frame" (its costs: DOOM at 1080p on its target hardware).
#[derive(Clone, Debug, Serialize)]
pub struct TalkRow {
    pub row: &'static str,
    pub talk_ms: f64,
    /// Sum of the row's passes' steady GPU ms.
    pub steady_ms: Option<f64>,
    pub passes: Vec<String>,
}

/// The talk's rows, each with the pass kinds that do its work here.
const TALK_ROWS: [(&str, f64, &[&str]); 6] = [
    ("shadow caching", 3.0, &["shadow_atlas"]),
    ("pre-Z", 0.5, &["depth_velocity", "depth_prepass"]),
    (
        "opaque forward",
        6.5,
        &[
            "cluster_upload",
            "decal_atlas",
            "probe_capture",
            "forward_opaque",
            "forward",
            "lights",
        ],
    ),
    (
        "deferred",
        2.0,
        &["ssao", "ssr", "deferred_composite", "debug_view"],
    ),
    (
        "transparency",
        1.5,
        &["particle_light_atlas", "particles", "downsample", "glass"],
    ),
    (
        "async post",
        2.5,
        &[
            "taa",
            "bloom",
            "tonemap_upsample",
            "tonemap",
            "ui_compose",
            "present",
        ],
    ),
];

#[derive(Clone, Debug, Serialize)]
pub struct Memory {
    /// Pooled transient textures as allocated.
    pub pooled_texture_bytes: u64,
    /// The best a pooled backend can do: per descriptor, the most instances live at once.
    pub pooled_texture_optimum_bytes: u64,
    pub pooled_textures: usize,
    /// History, Persistent and Imported textures.
    pub kept_texture_bytes: u64,
    /// The whole buffer arena, and its transient part (at the compiler's offsets).
    pub arena_bytes: u64,
    pub arena_transient_bytes: u64,
    pub compiler: CompilerPlan,
}

/// What a backend with placed resources would allocate.
#[derive(Clone, Debug, Serialize)]
pub struct CompilerPlan {
    pub texture_heap_bytes: u64,
    pub buffer_heap_bytes: u64,
    pub transient_bytes_aliased: u64,
    pub transient_bytes_unaliased: u64,
    pub transient_bytes_lower_bound: u64,
}

/// Per pass, the mean of its values over `frames` (the frames where it has one).
fn mean_per_pass(frames: &[Vec<Option<f64>>], passes: usize) -> Vec<Option<f64>> {
    (0..passes)
        .map(|pass| {
            let values: Vec<f64> = frames.iter().filter_map(|f| f[pass]).collect();
            (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
        })
        .collect()
}

/// The frames after the first, or the first when it is the only one.
fn steady_or_first<T>(frames: &[T]) -> &[T] {
    if frames.len() > 1 {
        &frames[1..]
    } else {
        frames
    }
}

/// Per pass, its steady GPU ms: the mean over the frames after the first, or the first frame's
/// when it is the only one. `None` without timestamps.
fn steady_gpu_ms_per_pass(executor: &Executor, measurements: &Measurements) -> Option<Vec<f64>> {
    let passes = executor.graph.passes.len();
    let frames = measurements.gpu_ms_per_frame(&executor.schedule, passes);
    let steady = steady_or_first(&frames);
    let means = mean_per_pass(steady, passes);
    means
        .iter()
        .any(Option::is_some)
        .then(|| means.iter().map(|m| m.unwrap_or(0.0)).collect())
}

/// The simulated two-queue timeline, every submission given its pass's steady GPU time (so
/// the first frame's warm-up cannot pass for overlap).
pub fn simulated(executor: &Executor, measurements: &Measurements) -> Option<Timeline> {
    let per_pass = steady_gpu_ms_per_pass(executor, measurements)?;
    let schedule = &executor.schedule;
    let gpu: Vec<f64> = schedule
        .submissions
        .iter()
        .map(|s| per_pass[s.pass.index()])
        .collect();
    Some(simulate(&executor.graph, schedule, &gpu))
}

pub fn memory(executor: &Executor) -> Memory {
    let (graph, schedule) = (&executor.graph, &executor.schedule);
    let plan = &executor.resources.plan;
    let heap_bytes = |kind| {
        schedule
            .heaps
            .iter()
            .filter(|h| h.kind == kind)
            .map(|h| h.bytes)
            .sum()
    };
    Memory {
        pooled_texture_bytes: plan.transient_bytes(),
        pooled_texture_optimum_bytes: pooled_optimum_bytes(graph, schedule),
        pooled_textures: plan.textures.iter().filter(|t| t.transient).count(),
        kept_texture_bytes: plan.total_bytes() - plan.transient_bytes(),
        arena_bytes: executor.resources.arena_plan.total_bytes,
        arena_transient_bytes: executor.resources.arena_plan.transient_bytes,
        compiler: CompilerPlan {
            texture_heap_bytes: heap_bytes(HeapKind::Textures),
            buffer_heap_bytes: heap_bytes(HeapKind::Buffers),
            transient_bytes_aliased: schedule.stats.transient_bytes_aliased,
            transient_bytes_unaliased: schedule.stats.transient_bytes_unaliased,
            transient_bytes_lower_bound: schedule.stats.transient_bytes_lower_bound,
        },
    }
}

pub fn report(
    executor: &Executor,
    measurements: &Measurements,
    adapter: &AdapterSummary,
    validation_errors: Vec<String>,
) -> RunReport {
    let (graph, schedule) = (&executor.graph, &executor.schedule);
    let passes = graph.passes.len();
    let gpu = measurements.gpu_ms_per_frame(schedule, passes);
    let record = measurements.record_ms_per_frame(schedule, passes);
    let first_gpu = gpu.first().cloned().unwrap_or_else(|| vec![None; passes]);
    let steady_gpu = mean_per_pass(gpu.get(1..).unwrap_or(&[]), passes);
    let steady_record = mean_per_pass(steady_or_first(&record), passes);
    let scheduled = executor.scheduled_passes();
    let pass_times: Vec<PassTimes> = scheduled
        .iter()
        .map(|&id| {
            let pass = graph.pass(id);
            PassTimes {
                pass: pass.name.to_string(),
                kind: pass.kind.to_string(),
                queue: queue_name(pass.queue),
                first_frame_ms: first_gpu[id.index()],
                steady_ms: steady_gpu[id.index()],
                cpu_record_ms: steady_record[id.index()].unwrap_or(0.0),
            }
        })
        .collect();
    let sum = |values: &mut dyn Iterator<Item = Option<f64>>| {
        let values: Vec<f64> = values.flatten().collect();
        (!values.is_empty()).then(|| values.iter().sum::<f64>())
    };
    let steady_frames = gpu.len().saturating_sub(1) as u64;
    let rows = TALK_ROWS
        .iter()
        .map(|&(row, talk_ms, kinds)| {
            let members: Vec<&PassTimes> = pass_times
                .iter()
                .filter(|p| kinds.contains(&p.kind.as_str()))
                .collect();
            TalkRow {
                row,
                talk_ms,
                steady_ms: sum(&mut members.iter().map(|p| p.steady_ms)),
                passes: members.iter().map(|p| p.pass.clone()).collect(),
            }
        })
        .collect();
    let timeline = (steady_frames > 0)
        .then(|| simulated(executor, measurements))
        .flatten();
    let _ = lifetime_name; // lifetimes are reported by `fgc compile`
    RunReport {
        format: FORMAT,
        frame: graph.name.clone(),
        resolution: graph.resolution,
        render_scale: executor.render_scale(),
        scale_steps: Vec::new(),
        frames_rendered: executor.frames(),
        adapter: adapter.clone(),
        frame_time: FrameTime {
            first_frame_gpu_ms: sum(&mut pass_times.iter().map(|p| p.first_frame_ms)),
            steady_gpu_ms: sum(&mut pass_times.iter().map(|p| p.steady_ms)),
            steady_frames,
            measured_wall_ms: measurements.wall_ms_per_frame(),
            simulated_two_queue_ms: timeline.as_ref().map(|t| t.frame_ms),
            simulated_serial_ms: timeline.as_ref().map(|t| t.serial_frame_ms),
        },
        passes: pass_times,
        talk_rows: rows,
        executor_overhead_us_per_frame: measurements.overhead_us_per_frame(),
        executor_overhead_cpu_us_per_frame: measurements.overhead_cpu_us_per_frame(),
        memory: memory(executor),
        validation_errors,
        warnings: executor
            .pass_warnings()
            .into_iter()
            .map(|(pass, message)| PassWarning { pass, message })
            .collect(),
    }
}
