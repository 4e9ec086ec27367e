//! One sweep point on the device: the edited frame built once, then per camera restarted from a
//! cold history, settled, measured (GPU timestamps of the technique's passes) and read back.

use fg_graph::{Compiled, Options};
use fg_passes::report::Measurements;
use fg_passes::{ExecOptions, Executor, Gpu, Registry, RgbaImage, SceneClock};

use super::edit::TERM_OUTPUT;
use super::spec::{Cost, Motion};

/// What to render for one point.
pub struct Plan<'a> {
    pub label: &'a str,
    pub source: &'a str,
    pub resolution: (u32, u32),
    pub passes: &'a [String],
    pub cameras: &'a [u64],
    pub motion: Motion,
    pub settle_frames: u32,
    pub measure_frames: u32,
    /// Read the technique's term too (the frame has [`TERM_OUTPUT`]).
    pub term: bool,
    pub cost: Cost,
    /// The render scale of each frame in turn, cycled (`[1.0]`: native resolution).
    pub scales: Vec<f32>,
}

pub struct Measured {
    /// Mean GPU ms per frame of the technique's passes over the measured frames of every camera
    /// (or their time in the executor's first frame, for `Cost::FirstFrame`); `None` when the
    /// adapter has no timestamps.
    pub gpu_ms: Option<f64>,
    /// The whole frame's mean GPU ms over the same frames.
    pub frame_gpu_ms: Option<f64>,
    /// The display image at each camera (the last frame's).
    pub images: Vec<RgbaImage>,
    /// The technique's term at each camera, when the plan asks for it.
    pub terms: Vec<RgbaImage>,
}

/// Builds the point's frame, renders it at every camera and measures it; `progress` is called
/// after each camera.
pub fn measure(
    gpu: &Gpu,
    registry: &Registry,
    plan: &Plan<'_>,
    mut progress: impl FnMut(),
) -> miette::Result<Measured> {
    let compiled = compile(plan.label, plan.source, plan.resolution)?;
    let wanted: Vec<usize> = plan
        .passes
        .iter()
        .map(|name| {
            compiled
                .graph
                .passes
                .iter()
                .position(|p| p.name.as_str() == name)
                .ok_or_else(|| miette::miette!("{}: the frame has no pass '{name}'", plan.label))
        })
        .collect::<miette::Result<_>>()?;
    let mut executor = Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        registry,
        &ExecOptions::default(),
    )
    .map_err(|error| crate::run::located(plan.label, plan.source, error))?;
    let output = display_output(&executor)?;
    let frames = plan.settle_frames + plan.measure_frames;
    let (mut technique_ms, mut frame_ms, mut timed_frames) = (0.0, 0.0, 0u32);
    // The executor's first timed frame: once-only work (probe capture) runs there.
    let mut first_frame_ms = None;
    let of_technique = |per_pass: &[f64]| wanted.iter().map(|&p| per_pass[p]).sum::<f64>();
    let (mut images, mut terms) = (Vec::new(), Vec::new());
    let read = |executor: &Executor, output: &str| {
        executor
            .read_output(output)
            .map_err(|e| miette::miette!("{}: {e}", plan.label))
    };
    for &camera in plan.cameras {
        executor.restart(match plan.motion {
            Motion::Held => SceneClock::Held { at: camera },
            // The last frame shows `camera` (Spec::load checks it is at least `frames - 1`).
            Motion::Moving => SceneClock::Running {
                start: camera.saturating_sub(u64::from(frames - 1)),
            },
        });
        let mut scales = Scales::new(&plan.scales);
        let settled = render(&mut executor, plan.settle_frames, &mut scales);
        for per_pass in settled.iter().flatten() {
            first_frame_ms.get_or_insert_with(|| of_technique(per_pass));
        }
        let measured = render(&mut executor, plan.measure_frames, &mut scales);
        for per_pass in measured.iter().flatten() {
            first_frame_ms.get_or_insert_with(|| of_technique(per_pass));
            technique_ms += of_technique(per_pass);
            frame_ms += per_pass.iter().sum::<f64>();
            timed_frames += 1;
        }
        images.push(read(&executor, &output)?);
        if plan.term {
            terms.push(read(&executor, TERM_OUTPUT)?);
        }
        progress();
    }
    let mean = |sum: f64| (timed_frames > 0).then(|| sum / f64::from(timed_frames));
    Ok(Measured {
        gpu_ms: match plan.cost {
            Cost::Steady => mean(technique_ms),
            Cost::FirstFrame => first_frame_ms,
        },
        frame_gpu_ms: mean(frame_ms),
        images,
        terms,
    })
}

/// Compiles a point's frame at the sweep's resolution; errors are printed with their snippets.
fn compile(label: &str, source: &str, resolution: (u32, u32)) -> miette::Result<Compiled> {
    crate::run::compile_at(label, source, &Options::default(), Some(resolution)).map_err(|errors| {
        for report in errors.reports() {
            eprintln!("{report:?}");
        }
        miette::miette!("{label}: {} error(s)", errors.errors.len())
    })
}

/// Sets a point's frame up on `gpu` (the noop device before the sweep starts) and drops it.
pub fn set_up(
    gpu: &Gpu,
    registry: &Registry,
    label: &str,
    source: &str,
    resolution: (u32, u32),
) -> miette::Result<()> {
    let compiled = compile(label, source, resolution)?;
    Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        registry,
        &ExecOptions::default(),
    )
    .map(drop)
    .map_err(|error| crate::run::located(label, source, error))
}

/// Renders `frames` frames, each at the next of `scales` (one frame a repetition where they
/// differ, since the scale changes between repetitions); per frame, its GPU ms per pass (graph
/// pass index), `None` for a frame without timestamps.
fn render(executor: &mut Executor, frames: u32, scales: &mut Scales) -> Vec<Option<Vec<f64>>> {
    let per_repetition = match scales.varying() {
        true => 1,
        false => executor.schedule.frames.max(1),
    };
    let mut measurements = Measurements::default();
    let mut left = frames;
    while left > 0 {
        executor.set_scale(scales.next());
        let repetition = executor.run_repetition(left.min(per_repetition));
        left -= repetition.frames;
        measurements.add(repetition);
    }
    measurements
        .gpu_ms_per_frame(&executor.schedule, executor.graph.passes.len())
        .into_iter()
        .map(|per_pass| {
            let timed = per_pass.iter().any(Option::is_some);
            timed.then(|| per_pass.iter().map(|ms| ms.unwrap_or(0.0)).collect())
        })
        .collect()
}

/// The render scale of each frame in turn, cycled.
struct Scales<'a> {
    scales: &'a [f32],
    next: usize,
}

impl<'a> Scales<'a> {
    fn new(scales: &'a [f32]) -> Scales<'a> {
        Scales { scales, next: 0 }
    }

    fn varying(&self) -> bool {
        self.scales.iter().any(|&s| s != self.scales[0])
    }

    /// The next frame's scale (1 when there are none).
    fn next(&mut self) -> f32 {
        let scale = self.scales.get(self.next % self.scales.len().max(1));
        self.next += 1;
        scale.copied().unwrap_or(1.0)
    }
}

/// The frame's display image: its first output but the sweep's own term view (the backbuffer).
fn display_output(executor: &Executor) -> miette::Result<String> {
    let name = executor
        .graph
        .outputs
        .iter()
        .map(|&output| executor.graph.resource(output).name.to_string())
        .find(|name| name != TERM_OUTPUT)
        .ok_or_else(|| miette::miette!("the frame has no output to compare"))?;
    Ok(name)
}
