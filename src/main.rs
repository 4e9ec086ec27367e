//! fgc: compile, check and run frame graphs. Thin: parses flags and calls the crates.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod dynres;
mod exercise;
mod run;
mod sweep;

use clap::{Parser, Subcommand, ValueEnum};
use fg_graph::{Compiled, FrameErrors, Options, contract, emit, synth, verify};

#[derive(Parser)]
#[command(
    name = "fgc",
    version,
    about = "A declarative frame-graph compiler and executor"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Compile a frame description and print its schedule.
    Compile {
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = Emit::Json)]
        emit: Emit,
        /// Write to this file instead of standard output.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Plan heaps and offsets with this target's memory model (JSON, as `fgc exercise
        /// --write-memory-model` writes it): bytes and alignments per resource descriptor.
        /// The schedule is then fgc-schedule/3 (docs/SCHEDULE.md).
        #[arg(long, value_name = "FILE")]
        memory_model: Option<PathBuf>,
        #[command(flatten)]
        switches: Switches,
    },
    /// Compile frame descriptions and verify their schedules against the eight rules of docs/SCHEDULE.md.
    Check {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[command(flatten)]
        switches: Switches,
    },
    /// Verify a schedule (JSON, as `compile --emit json` writes it) against its frame description.
    Verify {
        schedule: PathBuf,
        #[arg(long)]
        frame: PathBuf,
        /// The memory model the schedule was planned with: every resource's bytes and
        /// alignment must be the model's.
        #[arg(long, value_name = "FILE")]
        memory_model: Option<PathBuf>,
    },
    /// Memory and barrier figures for frame descriptions: aliased / unaliased / lower bound.
    Stats {
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Render a frame headless: writes its image (PNG), a report (JSON) and a Chrome trace.
    Run(run::RunArgs),
    /// Write one self-contained HTML page of the compiled schedule: timeline, heaps, barriers.
    View {
        file: PathBuf,
        /// The page to write.
        #[arg(long)]
        out: PathBuf,
        /// Size blocks by the GPU times of this run report (`fgc run` writes it) instead of
        /// one unit per submission.
        #[arg(long)]
        report: Option<PathBuf>,
        #[command(flatten)]
        switches: Switches,
    },
    /// Run a schedule on raw Vulkan under synchronization validation: memory as placed,
    /// barriers as scheduled, every read's data checked. Exit 0 only when all is clean.
    Exercise(exercise::ExerciseArgs),
    /// Sweep each technique's knob: GPU time against error (FLIP, PSNR) to its reference;
    /// writes results.csv, a chart a technique and a summary chart.
    Sweep(sweep::SweepArgs),
    /// Print a synthetic frame description (RON).
    Synth {
        #[command(subcommand)]
        shape: Shape,
    },
}

#[derive(Subcommand)]
enum Shape {
    /// The fan/chain benchmark graph.
    FanChain {
        #[arg(long, default_value_t = 10)]
        chain: usize,
    },
    /// A random valid frame.
    Random(RandomArgs),
    /// A random valid frame whose transients live long: reads up to a dozen passes back, mip
    /// chains, a History at the end.
    LongLived(RandomArgs),
}

#[derive(clap::Args)]
struct RandomArgs {
    #[arg(long, default_value_t = 100)]
    passes: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, default_value_t = 2)]
    frames_in_flight: u32,
}

impl RandomArgs {
    fn spec(&self) -> synth::RandomSpec {
        synth::RandomSpec {
            frames_in_flight: self.frames_in_flight,
            ..synth::RandomSpec::new(self.passes, self.seed)
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum Emit {
    Json,
    Ron,
    Dot,
    /// The timeline as a static SVG (one unit per submission).
    Svg,
}

#[derive(clap::Args, Clone, Copy)]
struct Switches {
    /// Give every transient its own memory.
    #[arg(long)]
    no_alias: bool,
    /// Run passes in declaration order (no reordering).
    #[arg(long)]
    declaration_order: bool,
}

impl Switches {
    fn options(self) -> Options {
        Options {
            no_alias: self.no_alias,
            declaration_order: self.declaration_order,
        }
    }
}

fn main() -> ExitCode {
    // The cluster build of every frame then runs on this thread with the pool's other thread,
    // instead of being handed to the pool while this one sleeps. It can only fail if a pool
    // exists already (none can yet) or a thread cannot start; rayon then starts its default one.
    let _ = fg_scene::make_calling_thread_a_pool_worker();
    let cli = Cli::parse();
    match cli.command {
        Command::Compile {
            file,
            emit,
            output,
            memory_model,
            switches,
        } => match memory_model.as_deref().map(read_memory_model).transpose() {
            Ok(model) => compile(
                &file,
                emit,
                output.as_deref(),
                switches.options(),
                model.as_ref(),
            ),
            Err(message) => fail(&message),
        },
        Command::Check { files, switches } => check(&files, switches.options()),
        Command::Verify {
            schedule,
            frame,
            memory_model,
        } => match memory_model.as_deref().map(read_memory_model).transpose() {
            Ok(model) => verify_json(&schedule, &frame, model.as_ref()),
            Err(message) => fail(&message),
        },
        Command::Stats { files } => stats(&files),
        Command::View {
            file,
            out,
            report,
            switches,
        } => view(&file, &out, report.as_deref(), switches.options()),
        Command::Run(args) => match run::run(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("{error:?}");
                ExitCode::FAILURE
            }
        },
        Command::Exercise(args) => exercise::exercise(&args),
        Command::Sweep(args) => match sweep::sweep(&args) {
            Ok(()) => ExitCode::SUCCESS,
            Err(error) => {
                eprintln!("{error:?}");
                ExitCode::FAILURE
            }
        },
        Command::Synth { shape } => {
            let desc = match shape {
                Shape::FanChain { chain } => synth::fan_chain(chain),
                Shape::Random(args) => synth::random(&args.spec()),
                Shape::LongLived(args) => synth::long_lived(&args.spec()),
            };
            match fg_graph::parse::to_ron(&desc) {
                Ok(text) => print_out(&text),
                Err(e) => fail(&format!("cannot write RON: {e}")),
            }
        }
    }
}

/// Writes to standard output; a closed pipe (`fgc compile .. | head`) ends quietly, not in a panic.
fn print_out(text: &str) -> ExitCode {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        Err(e) => fail(&format!("cannot write to standard output: {e}")),
    }
}

fn fail(message: &str) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::FAILURE
}

/// A memory model file (`--memory-model`), its errors prefixed with the path.
pub(crate) fn read_memory_model(
    path: &Path,
) -> Result<fg_graph::memory_model::MemoryModel, String> {
    let shown = path.display();
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {shown}: {e}"))?;
    fg_graph::memory_model::MemoryModel::from_json(&text)
        .map_err(|e| format!("{shown}: not a memory model: {e}"))
}

fn load(file: &Path, options: Options) -> Result<Compiled, ExitCode> {
    fg_graph::compile_file(file, &options).map_err(|errors| report(&errors))
}

fn report(errors: &FrameErrors) -> ExitCode {
    for r in errors.reports() {
        eprintln!("{r:?}");
    }
    eprintln!("{} error(s) in {}", errors.errors.len(), errors.path);
    ExitCode::FAILURE
}

fn compile(
    file: &Path,
    emit: Emit,
    output: Option<&Path>,
    options: Options,
    model: Option<&fg_graph::memory_model::MemoryModel>,
) -> ExitCode {
    let compiled = match fg_graph::compile_file_with_model(file, &options, model) {
        Ok(c) => c,
        Err(errors) => return report(&errors),
    };
    let text = match emit {
        Emit::Json => contract::to_json(&contract::from_schedule(
            &compiled.graph,
            &compiled.schedule,
        )),
        Emit::Ron => contract::to_ron(&contract::from_schedule(
            &compiled.graph,
            &compiled.schedule,
        )),
        Emit::Dot => emit::dot::to_dot(&compiled.graph, &compiled.schedule),
        Emit::Svg => emit::svg::to_svg(&compiled.graph, &compiled.schedule, None),
    };
    match output {
        Some(path) => match std::fs::write(path, text + "\n") {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => fail(&format!("cannot write {}: {e}", path.display())),
        },
        None => print_out(&text),
    }
}

fn view(file: &Path, out: &Path, report: Option<&Path>, options: Options) -> ExitCode {
    let compiled = match load(file, options) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let measured = match report {
        None => None,
        Some(path) => {
            let shown = path.display().to_string();
            let text = match std::fs::read_to_string(path) {
                Ok(t) => t,
                Err(e) => return fail(&format!("cannot read {shown}: {e}")),
            };
            match emit::view::measured_from_report(
                &compiled.graph,
                &compiled.schedule,
                &shown,
                &text,
            ) {
                Ok(m) => Some(m),
                Err(message) => return fail(&message),
            }
        }
    };
    let page = emit::view::to_html(&compiled.graph, &compiled.schedule, measured.as_ref());
    match std::fs::write(out, page) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => fail(&format!("cannot write {}: {e}", out.display())),
    }
}

fn check(files: &[PathBuf], options: Options) -> ExitCode {
    let registry = fg_passes::Registry::builtin();
    // One noop device for every file: the passes are set up on it, nothing runs.
    let dry_run = std::cell::OnceCell::new();
    let mut failed = false;
    for file in files {
        let compiled = match load(file, options) {
            Ok(c) => c,
            Err(_) => {
                failed = true;
                continue;
            }
        };
        print_version_notes(file, &compiled.graph);
        let schedule = contract::from_schedule(&compiled.graph, &compiled.schedule);
        let faults = verify::verify(&compiled.graph, &schedule);
        if !faults.is_empty() {
            failed = true;
            eprintln!("{}: {} fault(s)", file.display(), faults.len());
            for fault in &faults {
                eprintln!("  {fault}");
            }
            continue;
        }
        // Shaders against declarations, for the passes whose kinds the pass library has.
        let binding_errors = fg_passes::check_bindings_with(&compiled.graph, &registry);
        if !binding_errors.is_empty() {
            failed = true;
            let source = std::fs::read_to_string(file).unwrap_or_default();
            for error in &binding_errors {
                let named = miette::NamedSource::new(file.display().to_string(), source.clone());
                eprintln!(
                    "{:?}",
                    miette::Report::new(error.clone()).with_source_code(named)
                );
            }
            eprintln!(
                "{} shader binding error(s) in {}",
                binding_errors.len(),
                file.display()
            );
            continue;
        }
        let unknown = fg_passes::unknown_kinds(&compiled.graph, &registry);
        if unknown.is_empty() {
            // Every pass set up as `fgc run` would (params and their ranges, scene files,
            // accesses a kind expects, pipelines), on a device that executes nothing.
            let gpu = dry_run.get_or_init(fg_passes::Gpu::dry_run);
            if let Err(error) = set_up_passes(gpu, &compiled, &registry, file, options) {
                failed = true;
                eprintln!("{error:?}");
                continue;
            }
        }
        println!("{}: ok ({})", file.display(), summary(&compiled));
        if !unknown.is_empty() {
            let mut kinds: Vec<&str> = unknown.iter().map(|u| u.kind.as_str()).collect();
            kinds.sort_unstable();
            kinds.dedup();
            println!(
                "  note: {} of {} passes have kinds the pass library does not implement yet ({}): their shaders are not checked and `fgc run` refuses them",
                unknown.len(),
                compiled.graph.passes.len(),
                kinds.join(", ")
            );
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Warnings, not errors: each read whose version changed when reads began to see the writer
/// declared before them (`fg_graph::versions`), at its line and column.
fn print_version_notes(file: &Path, graph: &fg_graph::Graph) {
    let notes = fg_graph::versions::changed_reads(graph);
    if notes.is_empty() {
        return;
    }
    let source = std::fs::read_to_string(file).unwrap_or_default();
    for note in &notes {
        let at = note
            .line_col(&source)
            .map_or(String::new(), |(l, c)| format!(":{l}:{c}"));
        eprintln!("{}{at}: warning: {}", file.display(), note.message);
        for (span, label) in note.labels.iter().skip(1) {
            let (l, c) = fg_graph::error::line_col(&source, span.start);
            eprintln!("  {}:{l}:{c}: {label}", file.display());
        }
        if let Some(help) = &note.help {
            eprintln!("  help: {help}");
        }
    }
}

/// Sets up every pass of `compiled` on the noop device, then reports what wgpu's validation
/// refused on the way.
fn set_up_passes(
    gpu: &Result<fg_passes::Gpu, fg_passes::DeviceError>,
    compiled: &Compiled,
    registry: &fg_passes::Registry,
    file: &Path,
    options: Options,
) -> miette::Result<()> {
    let gpu = gpu
        .as_ref()
        .map_err(|e| miette::miette!("cannot make wgpu's noop device to set the passes up: {e}"))?;
    let path = file.display().to_string();
    let earlier = gpu.validation_errors().len();
    let executor = fg_passes::Executor::new(
        gpu,
        &compiled.graph,
        &compiled.schedule,
        registry,
        &fg_passes::ExecOptions {
            no_alias: options.no_alias,
            ..Default::default()
        },
    )
    .map_err(|error| {
        // The file is read again only to point into it.
        let source = std::fs::read_to_string(file).unwrap_or_default();
        run::located(&path, &source, error)
    })?;
    drop(executor);
    let refused = gpu.validation_errors().split_off(earlier);
    if !refused.is_empty() {
        miette::bail!(
            "{path}: wgpu refused {} call(s) while setting the passes up:\n  {}",
            refused.len(),
            refused.join("\n  ")
        );
    }
    Ok(())
}

fn summary(c: &Compiled) -> String {
    let st = &c.schedule.stats;
    format!(
        "{} passes, {} culled, {} frames, {} submissions, barriers per frame {:?}, {} cross-queue waits, transient {:.2} MiB aliased / {:.2} MiB unaliased / {:.2} MiB lower bound",
        st.passes,
        st.culled,
        c.schedule.frames,
        st.submissions,
        c.schedule.barriers_per_frame(),
        st.cross_queue_waits,
        mib(st.transient_bytes_aliased),
        mib(st.transient_bytes_unaliased),
        mib(st.transient_bytes_lower_bound),
    )
}

fn mib(bytes: u64) -> f64 {
    bytes as f64 / (1024.0 * 1024.0)
}

fn verify_json(
    schedule_path: &Path,
    frame: &Path,
    model: Option<&fg_graph::memory_model::MemoryModel>,
) -> ExitCode {
    let compiled = match load(frame, Options::default()) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let text = match std::fs::read_to_string(schedule_path) {
        Ok(t) => t,
        Err(e) => return fail(&format!("cannot read {}: {e}", schedule_path.display())),
    };
    let schedule: contract::Schedule = match serde_json::from_str(&text) {
        Ok(s) => s,
        Err(e) => {
            return fail(&format!(
                "{}:{}:{}: not a schedule: {e}",
                schedule_path.display(),
                e.line(),
                e.column()
            ));
        }
    };
    if !contract::is_known_format(&schedule.format) {
        return fail(&format!(
            "{} is format '{}', this fgc reads '{}' and '{}'",
            schedule_path.display(),
            schedule.format,
            contract::FORMAT,
            contract::MODEL_FORMAT
        ));
    }
    let faults = verify::verify_with_model(&compiled.graph, &schedule, model);
    if faults.is_empty() {
        println!("{}: verifies", schedule_path.display());
        return ExitCode::SUCCESS;
    }
    eprintln!("{}: {} fault(s)", schedule_path.display(), faults.len());
    for fault in &faults {
        eprintln!("  {fault}");
    }
    ExitCode::FAILURE
}

fn stats(files: &[PathBuf]) -> ExitCode {
    println!(
        "{:<28} {:>6} {:>6} {:>12} {:>12} {:>12} {:>8} {:>12} {:>8} {:>6}  barriers/frame",
        "frame",
        "passes",
        "culled",
        "aliased MiB",
        "unaliased",
        "lower bound",
        "ratio",
        "heaps bound",
        "ratio",
        "waits"
    );
    let mut failed = false;
    for file in files {
        match load(file, Options::default()) {
            Ok(c) => {
                let st = &c.schedule.stats;
                let ratio = |bound: u64| {
                    if bound > 0 {
                        st.transient_bytes_aliased as f64 / bound as f64
                    } else {
                        1.0
                    }
                };
                // Textures and buffers never share a heap: the sum of the heaps' own peaks is
                // the bound a placement can reach.
                let heaps_bound: u64 = fg_graph::stages::alias::heap_lower_bounds(
                    &c.schedule.instances,
                    &c.schedule.heaps,
                )
                .iter()
                .sum();
                println!(
                    "{:<28} {:>6} {:>6} {:>12.2} {:>12.2} {:>12.2} {:>8.4} {:>12.2} {:>8.4} {:>6}  {:?}",
                    file.file_name()
                        .map_or(String::new(), |n| n.to_string_lossy().into_owned()),
                    st.passes,
                    st.culled,
                    mib(st.transient_bytes_aliased),
                    mib(st.transient_bytes_unaliased),
                    mib(st.transient_bytes_lower_bound),
                    ratio(st.transient_bytes_lower_bound),
                    mib(heaps_bound),
                    ratio(heaps_bound),
                    st.cross_queue_waits,
                    c.schedule.barriers_per_frame()
                );
            }
            Err(_) => failed = true,
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
