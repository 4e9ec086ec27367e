//! The run report: per-pass GPU and CPU times, memory beside the compiler's heap plan, and the
//! measured serial frame time beside the simulated two-queue one.

use serde::Serialize;

use fg_graph::graph::{lifetime_name, queue_name};
use fg_graph::schedule::HeapKind;
use fg_graph::simulate::{Timeline, simulate};

use crate::device::AdapterSummary;
use crate::execute::{Executor, Repetition};
use crate::pool::pooled_optimum_bytes;

pub const FORMAT: &str = "fgc-run/1";

/// Sums of the measurements of every repetition after the first (warm-up), or of the first when
/// there is only one.
#[derive(Clone, Debug, Default)]
pub struct Measurements {
    pub repetitions: Vec<Repetition>,
}

impl Measurements {
    pub fn add(&mut self, repetition: Repetition) {
        self.repetitions.push(repetition);
    }

    fn steady(&self) -> &[Repetition] {
        if self.repetitions.len() > 1 {
            &self.repetitions[1..]
        } else {
            &self.repetitions
        }
    }

    /// Mean over repetitions of `pick(repetition)[s]`, per submission.
    fn mean_per_submission(
        &self,
        submissions: usize,
        pick: impl Fn(&Repetition) -> &[Option<f64>],
    ) -> Vec<Option<f64>> {
        (0..submissions)
            .map(|s| {
                let values: Vec<f64> = self
                    .steady()
                    .iter()
                    .filter_map(|r| pick(r).get(s).copied().flatten())
                    .collect();
                (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
            })
            .collect()
    }

    pub fn gpu_ms(&self, submissions: usize) -> Vec<Option<f64>> {
        self.mean_per_submission(submissions, |r| &r.gpu_ms)
    }

    pub fn record_ms(&self, submissions: usize) -> Vec<Option<f64>> {
        self.mean_per_submission(submissions, |r| &r.record_ms)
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

#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    pub format: &'static str,
    pub frame: String,
    pub resolution: (u32, u32),
    pub frames_rendered: u64,
    pub adapter: AdapterSummary,
    pub passes: Vec<PassTimes>,
    pub frame_time: FrameTime,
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

#[derive(Clone, Debug, Serialize)]
pub struct PassTimes {
    pub pass: String,
    pub kind: String,
    pub queue: &'static str,
    /// Mean GPU ms per frame; null without timestamp queries.
    pub gpu_ms: Option<f64>,
    pub cpu_record_ms: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct FrameTime {
    /// Sum of the passes' GPU times: one queue, as measured.
    pub measured_serial_gpu_ms: Option<f64>,
    /// CPU wall time per frame including the wait for the GPU.
    pub measured_wall_ms: f64,
    /// Steady-state frame time two queues would reach with the same per-pass times.
    pub simulated_two_queue_ms: Option<f64>,
    pub simulated_serial_ms: Option<f64>,
}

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

/// The simulated two-queue timeline for the measured GPU times (missing times count as 0).
/// Each submission gets its pass's mean over every measured frame, so warm-up in the first
/// frame cannot pass for overlap: the steady state is compared with the serial mean.
pub fn simulated(executor: &Executor, measurements: &Measurements) -> Option<Timeline> {
    let schedule = &executor.schedule;
    let gpu = measurements.gpu_ms(schedule.submissions.len());
    if gpu.iter().all(Option::is_none) {
        return None;
    }
    let mut sum = vec![(0.0f64, 0usize); executor.graph.passes.len()];
    for (s, ms) in schedule.submissions.iter().zip(&gpu) {
        if let Some(ms) = ms {
            let entry = &mut sum[s.pass.index()];
            *entry = (entry.0 + ms, entry.1 + 1);
        }
    }
    let mean: Vec<f64> = schedule
        .submissions
        .iter()
        .map(|s| {
            let (total, count) = sum[s.pass.index()];
            if count == 0 {
                0.0
            } else {
                total / count as f64
            }
        })
        .collect();
    Some(simulate(&executor.graph, schedule, &mean))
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
    let n = schedule.submissions.len();
    let gpu = measurements.gpu_ms(n);
    let record = measurements.record_ms(n);
    let frames = schedule.frames.max(1) as f64;
    let passes = executor
        .scheduled_passes()
        .into_iter()
        .map(|id| {
            let pass = graph.pass(id);
            let of_pass = |values: &[Option<f64>]| -> Option<f64> {
                let v: Vec<f64> = (0..n)
                    .filter(|s| schedule.submissions[*s].pass == id)
                    .filter_map(|s| values[s])
                    .collect();
                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
            };
            PassTimes {
                pass: pass.name.to_string(),
                kind: pass.kind.to_string(),
                queue: queue_name(pass.queue),
                gpu_ms: of_pass(&gpu),
                cpu_record_ms: of_pass(&record).unwrap_or(0.0),
            }
        })
        .collect();
    let timeline = simulated(executor, measurements);
    let measured_serial = gpu
        .iter()
        .any(Option::is_some)
        .then(|| gpu.iter().flatten().sum::<f64>() / frames);
    let _ = lifetime_name; // lifetimes are reported by `fgc compile`
    RunReport {
        format: FORMAT,
        frame: graph.name.clone(),
        resolution: graph.resolution,
        frames_rendered: executor.frames(),
        adapter: adapter.clone(),
        passes,
        frame_time: FrameTime {
            measured_serial_gpu_ms: measured_serial,
            measured_wall_ms: measurements.wall_ms_per_frame(),
            simulated_two_queue_ms: timeline.as_ref().map(|t| t.frame_ms),
            simulated_serial_ms: timeline.as_ref().map(|t| t.serial_frame_ms),
        },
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
