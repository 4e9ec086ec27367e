//! `fgc run`: compile a frame, render it headless, write the image, a report and a trace.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use fg_graph::{Compiled, FrameErrors, Options};
use fg_passes::report::{Measurements, report, simulated};
use fg_passes::{DeviceOptions, ExecError, ExecOptions, Executor, Gpu, Registry};
use miette::{IntoDiagnostic, LabeledSpan, NamedSource, WrapErr, miette};

#[derive(clap::Args, Clone, Debug)]
pub struct RunArgs {
    /// The frame description (RON).
    pub file: PathBuf,
    /// Frames to render (the schedule repeats its unrolled frames as often as needed).
    #[arg(long, default_value_t = 3)]
    pub frames: u32,
    /// Render resolution, WIDTHxHEIGHT; overrides the description's.
    #[arg(long, value_parser = parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Where the PNG, report and trace go.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// Recompile when the file changes; a broken edit keeps the last good graph rendering.
    #[arg(long)]
    pub watch: bool,
    /// Every transient its own memory.
    #[arg(long)]
    pub no_alias: bool,
    /// Fill transients with NaN or magenta when acquired, to expose reads of undefined content.
    #[arg(long)]
    pub clobber: bool,
    /// Run passes in declaration order (no reordering).
    #[arg(long)]
    pub declaration_order: bool,
    /// wgpu validation and the Vulkan validation layer.
    #[arg(long)]
    pub validation: bool,
    /// Leave subgroup operations off, as on an adapter without them (GL): plain iteration.
    #[arg(long)]
    pub no_subgroups: bool,
    /// Dynamic resolution held at S in [0.5, 1]: the passes before TAA render S of the output's
    /// width and height into their full-size targets, and TAA upsamples (1 is the plain frame).
    #[arg(long, value_name = "S", value_parser = parse_scale)]
    pub scale: Option<f32>,
    /// Dynamic resolution driven by a GPU budget of MS milliseconds a frame: after each frame
    /// the controller (src/dynres.rs) steps the scale from its measured GPU time, starting at
    /// --scale (default 1); the report lists every frame's scale and time (`scale_steps`).
    #[arg(long, value_name = "MS", value_parser = parse_budget)]
    pub gpu_budget: Option<f64>,
}

pub fn parse_budget(text: &str) -> Result<f64, String> {
    let ms: f64 = text.trim().parse().map_err(|e| format!("'{text}': {e}"))?;
    if ms.is_finite() && ms > 0.0 {
        Ok(ms)
    } else {
        Err(format!("{ms} is not a positive number of milliseconds"))
    }
}

pub fn parse_scale(text: &str) -> Result<f32, String> {
    let scale: f32 = text.trim().parse().map_err(|e| format!("'{text}': {e}"))?;
    if (fg_passes::MIN_SCALE..=1.0).contains(&scale) {
        Ok(scale)
    } else {
        Err(format!(
            "{scale} is outside [{}, 1] (the share of the output's width and height rendered)",
            fg_passes::MIN_SCALE
        ))
    }
}

pub fn parse_resolution(text: &str) -> Result<(u32, u32), String> {
    let (w, h) = text
        .split_once(['x', 'X'])
        .ok_or("expected WIDTHxHEIGHT, e.g. 256x144")?;
    let parse = |v: &str| v.trim().parse::<u32>().map_err(|e| format!("'{v}': {e}"));
    match (parse(w)?, parse(h)?) {
        (0, _) | (_, 0) => Err("width and height must be at least 1".into()),
        size => Ok(size),
    }
}

pub fn run(args: &RunArgs) -> miette::Result<()> {
    let gpu = Gpu::new(&DeviceOptions {
        validation: args.validation,
        no_subgroups: args.no_subgroups,
        ..Default::default()
    })
    .into_diagnostic()?;
    let subgroups = if gpu.subgroups {
        format!(
            "subgroups {}..{}",
            gpu.subgroup_sizes.0, gpu.subgroup_sizes.1
        )
    } else {
        "no subgroups: plain iteration".to_string()
    };
    eprintln!(
        "adapter: {} ({}, {}; {subgroups})",
        gpu.adapter.name, gpu.adapter.backend, gpu.adapter.driver
    );
    let registry = Registry::builtin();
    let source = read(&args.file)?;
    let mut executor = build(&gpu, &registry, args, &source)?;
    let validation_errors = render(&gpu, &mut executor, args, args.frames)?;
    if args.watch {
        watch(&gpu, &registry, args, executor)?;
    }
    if validation_errors > 0 {
        // The image and report are written, but a frame wgpu refused is not a correct frame.
        miette::bail!(
            "{validation_errors} wgpu validation error(s) while rendering {} (listed in its report)",
            args.file.display()
        );
    }
    Ok(())
}

fn read(path: &Path) -> miette::Result<String> {
    std::fs::read_to_string(path)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", path.display()))
}

/// Compiles `source` with the run's switches and resolution, and sets up its executor.
fn build(gpu: &Gpu, registry: &Registry, args: &RunArgs, source: &str) -> miette::Result<Executor> {
    let path = args.file.display().to_string();
    let compiled = compile(&path, source, args).map_err(|errors| {
        for report in errors.reports() {
            eprintln!("{report:?}");
        }
        miette!("{path}: {} error(s)", errors.errors.len())
    })?;
    let options = ExecOptions {
        clobber: args.clobber,
        no_alias: args.no_alias,
        scale: args.scale.unwrap_or(1.0),
        ..Default::default()
    };
    Executor::new(gpu, &compiled.graph, &compiled.schedule, registry, &options)
        .map_err(|error| located(&path, source, error))
}

fn compile(path: &str, source: &str, args: &RunArgs) -> Result<Compiled, FrameErrors> {
    let options = Options {
        declaration_order: args.declaration_order,
        no_alias: args.no_alias,
    };
    compile_at(path, source, &options, args.resolution)
}

/// Compiles `source`, at `resolution` when given instead of the description's.
pub fn compile_at(
    path: &str,
    source: &str,
    options: &Options,
    resolution: Option<(u32, u32)>,
) -> Result<Compiled, FrameErrors> {
    let Some(resolution) = resolution else {
        return fg_graph::compile_source(path, source, options);
    };
    let errors = |errors| FrameErrors {
        path: path.to_string(),
        source: std::sync::Arc::new(source.to_string()),
        errors,
    };
    let (mut desc, map) = fg_graph::parse::parse(source).map_err(|e| errors(vec![e]))?;
    desc.resolution = resolution;
    let graph = fg_graph::validate::validate(&desc, &map).map_err(errors)?;
    let schedule = fg_graph::compile(&graph, options).map_err(|e| errors(vec![e]))?;
    Ok(Compiled { graph, schedule })
}

/// An executor error as a diagnostic pointing into the frame file.
pub fn located(path: &str, source: &str, error: ExecError) -> miette::Report {
    let named = || NamedSource::new(path, source.to_string());
    match error {
        ExecError::Bindings { errors } => {
            let count = errors.len();
            for error in errors {
                eprintln!("{:?}", miette::Report::new(error).with_source_code(named()));
            }
            miette!("{path}: {count} shader binding error(s)")
        }
        // A scene file's mistake points into the scene file; the help names who asked for it.
        ExecError::Setup(fg_passes::SetupError::Scene { pass, span, error }) => {
            let (line, column) = fg_graph::error::line_col(source, span.start);
            error.report(Some(&format!(
                "the scene was asked for by pass '{pass}' of {path}:{line}:{column}"
            )))
        }
        ExecError::Setup(setup) => {
            let span = setup.span();
            miette!(labels = vec![LabeledSpan::at(span, "here")], "{setup}")
                .with_source_code(named())
        }
        other => miette!("{other}"),
    }
}

/// Renders `frames` frames, then writes the image, report and trace; returns how many wgpu
/// validation errors the device has recorded.
fn render(
    gpu: &Gpu,
    executor: &mut Executor,
    args: &RunArgs,
    frames: u32,
) -> miette::Result<usize> {
    let per_repetition = executor.schedule.frames.max(1);
    let bar = (frames > per_repetition * 4).then(|| {
        let bar = indicatif::ProgressBar::new(frames as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} frames, {per_sec}, eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    });
    let mut measurements = Measurements::default();
    let mut left = frames.max(1);
    // Under a budget every frame is its own repetition, so its time picks the next one's scale.
    let mut controller = args
        .gpu_budget
        .map(|ms| crate::dynres::Controller::new(ms, args.scale.unwrap_or(1.0)));
    let mut steps = Vec::new();
    while left > 0 {
        let chunk = if controller.is_some() {
            1
        } else {
            per_repetition
        };
        let frame = executor.frames();
        let render_scale = executor.render_scale();
        let repetition = executor.run_repetition(left.min(chunk));
        if let Some(controller) = &mut controller {
            let scale = controller.scale();
            let gpu_ms = frame_gpu_ms(executor, &repetition);
            // The first frame holds the once-only work (probe capture, decal bake, the cold
            // shadow atlas): it says nothing about the frames after it.
            let next_scale = controller.update(gpu_ms.filter(|_| frame > 0));
            executor.set_scale(next_scale);
            steps.push(fg_passes::report::ScaleStep {
                frame,
                scale,
                render_scale,
                gpu_ms,
                next_scale,
            });
        }
        left -= repetition.frames;
        if let Some(bar) = &bar {
            bar.inc(repetition.frames as u64);
        }
        measurements.add(repetition);
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    write_outputs(gpu, executor, &measurements, steps, &args.out)
}

/// The GPU ms of the submissions a repetition ran (None when one has no timestamp).
fn frame_gpu_ms(executor: &Executor, repetition: &fg_passes::Repetition) -> Option<f64> {
    executor
        .schedule
        .submissions
        .iter()
        .zip(&repetition.gpu_ms)
        .filter(|(submission, _)| submission.frame < repetition.frames)
        .map(|(_, ms)| *ms)
        .sum()
}

/// Writes the image, report and trace; returns the number of validation errors reported.
fn write_outputs(
    gpu: &Gpu,
    executor: &Executor,
    measurements: &Measurements,
    scale_steps: Vec<fg_passes::report::ScaleStep>,
    out: &Path,
) -> miette::Result<usize> {
    std::fs::create_dir_all(out)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot create {}", out.display()))?;
    let name = executor.graph.name.clone();
    let mut written = Vec::new();
    for output in &executor.graph.outputs {
        let resource = &executor.graph.resource(*output).name;
        match executor.read_output(resource) {
            Ok(image) => {
                let path = out.join(format!("{name}.{resource}.png"));
                image.save_png(&path).into_diagnostic()?;
                written.push(path);
            }
            Err(error) => eprintln!("warning: output '{resource}' not written: {error}"),
        }
    }
    let mut run_report = report(
        executor,
        measurements,
        &gpu.adapter,
        gpu.validation_errors(),
    );
    run_report.scale_steps = scale_steps;
    let report_path = out.join(format!("{name}.report.json"));
    std::fs::write(
        &report_path,
        serde_json::to_string_pretty(&run_report).into_diagnostic()?,
    )
    .into_diagnostic()?;
    written.push(report_path);
    if let Some(last) = measurements.repetitions.last() {
        let timeline = simulated(executor, measurements);
        let trace = fg_passes::trace::chrome_trace(executor, last, timeline.as_ref());
        let trace_path = out.join(format!("{name}.trace.json"));
        std::fs::write(
            &trace_path,
            serde_json::to_string(&trace).into_diagnostic()?,
        )
        .into_diagnostic()?;
        written.push(trace_path);
    }
    print_summary(&run_report);
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(run_report.validation_errors.len())
}

fn print_summary(r: &fg_passes::report::RunReport) {
    println!(
        "{}: {} frames at {}x{} on {}",
        r.frame, r.frames_rendered, r.resolution.0, r.resolution.1, r.adapter.name
    );
    if r.render_scale != [1.0, 1.0] {
        let rendered = |n: u32, k: f32| (n as f32 * k).round() as u32;
        println!(
            "  dynamic resolution: rendered {}x{} ({:.3} x {:.3} of the output), TAA upsamples",
            rendered(r.resolution.0, r.render_scale[0]),
            rendered(r.resolution.1, r.render_scale[1]),
            r.render_scale[0],
            r.render_scale[1]
        );
    }
    if let Some(last) = r.scale_steps.last() {
        let changes = r
            .scale_steps
            .iter()
            .filter(|s| s.next_scale != s.scale)
            .count();
        let ms = last
            .gpu_ms
            .map_or("n/a".to_string(), |v| format!("{v:.3} ms"));
        println!(
            "  gpu budget: {changes} scale change(s) over {} frames; last frame {ms} at scale {:.3}, next {:.3}",
            r.scale_steps.len(),
            last.scale,
            last.next_scale
        );
    }
    let ms = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.3} ms"));
    let t = &r.frame_time;
    println!(
        "  {:24} {:8} {:>14} {:>14}  cpu record",
        "pass", "queue", "steady gpu", "first frame"
    );
    for pass in &r.passes {
        println!(
            "  {:24} {:8} {:>14} {:>14}  {:.3} ms",
            pass.pass,
            pass.queue,
            ms(pass.steady_ms),
            ms(pass.first_frame_ms),
            pass.cpu_record_ms
        );
    }
    println!("  the talk's frame anatomy (its costs: 1080p on its hardware):");
    for row in &r.talk_rows {
        println!(
            "    {:16} {:>14}   talk ~{:.1} ms   {}",
            row.row,
            ms(row.steady_ms),
            row.talk_ms,
            row.passes.join(", ")
        );
    }
    println!(
        "  frame: steady {} serial over {} frame(s) (first frame {}; wall {:.3} ms), simulated two-queue {}; executor overhead {:.1} us/frame ({:.1} us thread CPU)",
        ms(t.steady_gpu_ms),
        t.steady_frames,
        ms(t.first_frame_gpu_ms),
        t.measured_wall_ms,
        ms(t.simulated_two_queue_ms),
        r.executor_overhead_us_per_frame,
        r.executor_overhead_cpu_us_per_frame
    );
    let m = &r.memory;
    println!(
        "  memory: pooled textures {} B (optimum {} B, {} textures), arena {} B (transient {} B; compiler buffer heap {} B), compiler texture heap {} B",
        m.pooled_texture_bytes,
        m.pooled_texture_optimum_bytes,
        m.pooled_textures,
        m.arena_bytes,
        m.arena_transient_bytes,
        m.compiler.buffer_heap_bytes,
        m.compiler.texture_heap_bytes
    );
    for warning in &r.warnings {
        println!("  warning: pass '{}': {}", warning.pass, warning.message);
    }
    if !r.validation_errors.is_empty() {
        println!(
            "  {} wgpu validation error(s); first: {}",
            r.validation_errors.len(),
            r.validation_errors[0]
        );
    }
}

/// What an edit of the watched file did.
#[derive(Debug)]
pub(crate) enum Reload {
    /// The text is the one last seen (an editor's extra events): nothing rebuilt.
    Unchanged,
    /// Rebuilt; the new build is current.
    Reloaded,
    /// The new text does not build: the error, and the last good build stays current.
    Kept(miette::Report),
}

/// The last good build of a watched frame, and the inputs last seen (see [`inputs`]).
pub(crate) struct Watched<T> {
    pub current: T,
    seen: String,
}

impl<T> Watched<T> {
    pub fn new(current: T, inputs: String) -> Watched<T> {
        Watched {
            current,
            seen: inputs,
        }
    }

    /// The inputs now read `inputs`: unless they are the ones last seen, builds with `build`, and
    /// makes the result current when that works. Broken inputs are remembered, so they are
    /// reported once, not on every event, until they change again.
    pub fn update(&mut self, inputs: String, build: impl FnOnce() -> miette::Result<T>) -> Reload {
        if inputs == self.seen {
            return Reload::Unchanged;
        }
        let built = build();
        self.seen = inputs;
        match built {
            Ok(rebuilt) => {
                self.current = rebuilt;
                Reload::Reloaded
            }
            Err(error) => Reload::Kept(error),
        }
    }
}

/// What a build of the frame depends on: its text and the text of every file its `inputs` name
/// (an edit of either rebuilds it).
fn inputs(source: &str, scenes: &[PathBuf]) -> String {
    let mut inputs = source.to_string();
    for scene in scenes {
        inputs.push('\0');
        // Read as the build reads it: a file past the scene size limit is not read whole.
        inputs.push_str(&fg_scene::read_scene_source(scene).unwrap_or_else(|e| e.to_string()));
    }
    inputs
}

/// Keeps rendering; on a change to the frame or a file its `inputs` name, rebuilds, and keeps the
/// old graph when that fails.
fn watch(gpu: &Gpu, registry: &Registry, args: &RunArgs, executor: Executor) -> miette::Result<()> {
    use notify::Watcher;
    let (sender, receiver) = mpsc::channel();
    let mut watcher = notify::recommended_watcher(move |event: notify::Result<notify::Event>| {
        if let Ok(event) = event
            && (event.kind.is_modify() || event.kind.is_create())
        {
            let _ = sender.send(());
        }
    })
    .into_diagnostic()?;
    let directory = |file: &Path| {
        file.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf()
    };
    let mut watched_dirs = vec![directory(&args.file)];
    watcher
        .watch(&watched_dirs[0], notify::RecursiveMode::NonRecursive)
        .into_diagnostic()?;
    // The files the frame's inputs name are watched too (their directories, added as builds
    // name them): the frame says which files it reads.
    let mut watch_scenes = |scenes: &[PathBuf]| {
        for scene in scenes {
            let dir = directory(scene);
            if !watched_dirs.contains(&dir)
                && watcher
                    .watch(&dir, notify::RecursiveMode::NonRecursive)
                    .is_ok()
            {
                watched_dirs.push(dir);
            }
        }
    };
    let mut scenes = fg_passes::passes::clustered::room::input_files(&executor.graph);
    watch_scenes(&scenes);
    eprintln!("watching {} (ctrl-c to stop)", args.file.display());
    let mut watched = Watched::new(executor, inputs(&read(&args.file)?, &scenes));
    let frame_budget = Duration::from_millis(33);
    loop {
        let started = Instant::now();
        if receiver.try_recv().is_ok() {
            while receiver.try_recv().is_ok() {} // one rebuild per burst of events
            match read(&args.file) {
                Ok(source) => match watched.update(inputs(&source, &scenes), || {
                    build(gpu, registry, args, &source)
                }) {
                    Reload::Unchanged => {}
                    Reload::Reloaded => {
                        eprintln!("reloaded {}", args.file.display());
                        scenes =
                            fg_passes::passes::clustered::room::input_files(&watched.current.graph);
                        watch_scenes(&scenes);
                        render(gpu, &mut watched.current, args, args.frames)?;
                    }
                    Reload::Kept(error) => eprintln!("{error:?}\nkeeping the last good graph"),
                },
                Err(error) => eprintln!("{error:?}"),
            }
        }
        watched.current.run_repetition(1);
        if let Some(rest) = frame_budget.checked_sub(started.elapsed()) {
            std::thread::sleep(rest);
        }
    }
}

#[cfg(test)]
mod tests {
    //! `--watch` without the file watcher: the reload step, driven edit by edit.

    use super::*;

    const MINIMAL: &str = include_str!("../frames/minimal.ron");

    fn args() -> RunArgs {
        RunArgs {
            file: PathBuf::from("frames/minimal.ron"),
            frames: 1,
            resolution: Some((64, 36)),
            out: PathBuf::from("out"),
            watch: true,
            no_alias: false,
            clobber: false,
            declaration_order: false,
            validation: true,
            no_subgroups: false,
            scale: None,
            gpu_budget: None,
        }
    }

    #[test]
    fn scale_is_taken_in_half_to_one_and_refused_outside() {
        assert_eq!(parse_scale("0.5"), Ok(0.5));
        assert_eq!(parse_scale(" 1 "), Ok(1.0));
        assert_eq!(parse_scale("0.75"), Ok(0.75));
        for bad in ["0.49", "1.01", "0", "-1", "NaN", "inf"] {
            let error = parse_scale(bad).unwrap_err();
            assert!(error.contains("outside [0.5, 1]"), "{bad}: {error}");
        }
        assert!(parse_scale("half").unwrap_err().contains("'half'"));
        assert_eq!(parse_budget("16.6"), Ok(16.6));
        for bad in ["0", "-1", "inf", "NaN"] {
            assert!(parse_budget(bad).is_err(), "{bad}");
        }
    }

    /// An edit that does not parse, one that parses but binds an undeclared resource (the
    /// binding check, which needs the executor's build), and one that fixes it.
    fn edits() -> (String, String, String) {
        let broken = MINIMAL.replace("outputs: [\"backbuffer\"],", "outputs: [\"backbuffer\"]");
        let unbound = MINIMAL.replace(
            "reads: [(resource: \"depth\", usage: DepthRead), (resource: \"light_list\", usage: StorageRead)],",
            "reads: [(resource: \"depth\", usage: DepthRead)],",
        );
        let fixed = MINIMAL.replace("name: \"minimal\"", "name: \"minimal_edited\"");
        assert!(broken != MINIMAL && unbound != MINIMAL && fixed != MINIMAL);
        (broken, unbound, fixed)
    }

    /// The frame file now reads `source` (no scene files change).
    fn edit<T>(
        watched: &mut Watched<T>,
        source: String,
        build: impl FnOnce(&str) -> miette::Result<T>,
    ) -> Reload {
        watched.update(source.clone(), || build(&source))
    }

    /// An edit of a scene file the frame names rebuilds it, though the frame's text is the same.
    #[test]
    fn an_edited_scene_file_changes_the_inputs() {
        let dir = std::env::temp_dir().join(format!("fgc-watch-inputs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("scene.ron");
        std::fs::write(&scene, "(name: \"a\")").unwrap();
        let before = inputs(MINIMAL, std::slice::from_ref(&scene));
        let mut watched = Watched::new(0, before.clone());
        assert!(matches!(
            watched.update(before, || Ok(1)),
            Reload::Unchanged
        ));
        std::fs::write(&scene, "(name: \"b\")").unwrap();
        let after = inputs(MINIMAL, std::slice::from_ref(&scene));
        assert!(matches!(watched.update(after, || Ok(2)), Reload::Reloaded));
        assert_eq!(watched.current, 2);
        std::fs::remove_dir_all(&dir).ok();
    }

    fn compile_only(source: &str) -> miette::Result<Compiled> {
        compile("frames/minimal.ron", source, &args())
            .map_err(|errors| miette!("{} error(s)", errors.errors.len()))
    }

    #[test]
    fn a_broken_edit_keeps_the_last_good_graph_and_a_fix_reloads() {
        let (broken, _, fixed) = edits();
        let mut watched = Watched::new(compile_only(MINIMAL).unwrap(), MINIMAL.to_string());
        assert!(matches!(
            edit(&mut watched, MINIMAL.to_string(), compile_only),
            Reload::Unchanged
        ));
        assert!(matches!(
            edit(&mut watched, broken.clone(), compile_only),
            Reload::Kept(_)
        ));
        assert_eq!(
            watched.current.graph.name, "minimal",
            "the last good graph stays"
        );
        assert!(
            matches!(edit(&mut watched, broken, compile_only), Reload::Unchanged),
            "the same broken text is reported once"
        );
        assert!(matches!(
            edit(&mut watched, fixed, compile_only),
            Reload::Reloaded
        ));
        assert_eq!(watched.current.graph.name, "minimal_edited");
        assert_eq!(
            watched.current.graph.resolution,
            (64, 36),
            "--resolution still applies"
        );
    }

    /// On wgpu's noop device (no GPU needed): a scene edit past a range, or one that does not
    /// parse, keeps the last good executor rendering, reports the scene file's line, and the
    /// fixed scene reloads.
    #[test]
    fn a_broken_scene_edit_keeps_the_last_good_frame() {
        let gpu = Gpu::dry_run().expect("wgpu's noop device");
        let registry = Registry::builtin();
        let dir = std::env::temp_dir().join(format!("fgc-watch-scene-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let scene = dir.join("scene.ron");
        let good = include_str!("../scene/scenes/doom_room.ron");
        std::fs::write(&scene, good).unwrap();
        let frame = include_str!("../frames/doom_room.ron")
            .replace("scene/scenes/doom_room.ron", &scene.display().to_string());
        let args = RunArgs {
            file: dir.join("frame.ron"),
            validation: false,
            ..args()
        };
        let build = || build(&gpu, &registry, &args, &frame);
        let scenes = fg_passes::passes::clustered::room::input_files(&build().unwrap().graph);
        assert_eq!(scenes, vec![scene.clone()]);
        let mut watched = Watched::new(build().unwrap(), inputs(&frame, &scenes));
        watched.current.run_repetition(1);
        for (kept, (broken, wanted)) in [
            (
                good.replacen("lights: 256", "lights: 99999999", 1),
                "scene.ron:9:17: procedural.lights must be in 0..=4096",
            ),
            (
                good.replacen("seed: 2016,", "seed: 2016", 1),
                "scene.ron:6:5: Expected comma",
            ),
        ]
        .into_iter()
        .enumerate()
        {
            std::fs::write(&scene, &broken).unwrap();
            let Reload::Kept(error) = watched.update(inputs(&frame, &scenes), build) else {
                panic!("a broken scene must keep the last good frame");
            };
            assert!(error.to_string().contains(wanted), "{error:?}");
            let help = error
                .help()
                .map(|help| help.to_string())
                .unwrap_or_default();
            assert!(help.contains("asked for by pass 'shadows'"), "{error:?}");
            // The same executor keeps rendering: its frame count goes on.
            watched.current.run_repetition(1);
            assert_eq!(watched.current.frames(), kept as u64 + 2);
        }
        std::fs::write(&scene, good.replacen("lights: 256", "lights: 300", 1)).unwrap();
        assert!(matches!(
            watched.update(inputs(&frame, &scenes), build),
            Reload::Reloaded
        ));
        watched.current.run_repetition(1);
        assert_eq!(watched.current.frames(), 1, "a new executor");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn watch_rebuilds_the_executor_edit_by_edit() {
        // wgpu's noop device validates every call and runs none: no adapter needed.
        let gpu = Gpu::dry_run().unwrap();
        let registry = Registry::builtin();
        let args = args();
        let build = |source: &str| build(&gpu, &registry, &args, source);
        let (broken, unbound, fixed) = edits();
        let mut watched = Watched::new(build(MINIMAL).unwrap(), MINIMAL.to_string());
        watched.current.run_repetition(1);
        for text in [broken, unbound] {
            assert!(matches!(edit(&mut watched, text, build), Reload::Kept(_)));
            assert_eq!(watched.current.graph.name, "minimal");
            watched.current.run_repetition(1); // the last good graph keeps rendering
        }
        assert!(matches!(edit(&mut watched, fixed, build), Reload::Reloaded));
        assert_eq!(watched.current.graph.name, "minimal_edited");
        watched.current.run_repetition(1);
        assert_eq!(watched.current.frames(), 1);
        assert_eq!(gpu.validation_errors(), Vec::<String>::new());
    }
}
