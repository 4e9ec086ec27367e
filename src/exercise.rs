//! `fgc exercise`: a compiled schedule (or one given as the JSON contract) on raw Vulkan under
//! synchronization validation, every read's data checked (crate fg-exercise). The frame is
//! compiled with the memory model queried from the driver (or one given, or the formula), so
//! heaps and offsets are planned with the sizes and alignments the driver needs.

use std::path::PathBuf;
use std::process::ExitCode;

use fg_graph::{Options, contract};

#[derive(clap::Args)]
pub struct ExerciseArgs {
    /// The frame description (its resources' formats and sizes).
    pub file: PathBuf,
    /// Run this schedule (JSON, as `compile --emit json` writes it, possibly edited) instead of
    /// compiling the frame's own.
    #[arg(long)]
    pub schedule: Option<PathBuf>,
    /// Frames to run, rounded up to whole runs of the schedule's unrolled frames (each run
    /// starts from fresh memory).
    #[arg(long)]
    pub frames: Option<u32>,
    /// Write the report (JSON) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Render resolution, WIDTHxHEIGHT; overrides the description's (Relative textures scale
    /// with it; use the same for a --schedule compiled elsewhere).
    #[arg(long, value_parser = crate::run::parse_resolution)]
    pub resolution: Option<(u32, u32)>,
    /// Give every transient its own memory.
    #[arg(long)]
    pub no_alias: bool,
    /// Run passes in declaration order (no reordering).
    #[arg(long)]
    pub declaration_order: bool,
    /// Plan with this memory model (JSON) instead of the one queried from the driver.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["formula_bytes", "schedule"])]
    pub memory_model: Option<PathBuf>,
    /// Plan with the contract's formula (width x height x bytes per texel per mip, 256-byte
    /// offsets), as `fgc compile` does without a model: where the driver needs more, the run
    /// reports it per resource and fails.
    #[arg(long, conflicts_with = "schedule")]
    pub formula_bytes: bool,
    /// Write the memory model queried from the driver for this frame (JSON) here; `fgc
    /// compile --memory-model` reads it.
    #[arg(long, value_name = "FILE")]
    pub write_memory_model: Option<PathBuf>,
}

pub fn exercise(args: &ExerciseArgs) -> ExitCode {
    match run(args) {
        Ok(code) => code,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: &ExerciseArgs) -> Result<ExitCode, String> {
    let path = args.file.display().to_string();
    let source =
        std::fs::read_to_string(&args.file).map_err(|e| format!("cannot read {path}: {e}"))?;
    let errors = |e: fg_graph::FrameErrors| {
        for r in e.reports() {
            eprintln!("{r:?}");
        }
        format!("{} error(s) in {path}", e.errors.len())
    };
    let frame_errors = |errors| fg_graph::FrameErrors {
        path: path.clone(),
        source: std::sync::Arc::new(source.clone()),
        errors,
    };
    let (mut desc, map) =
        fg_graph::parse::parse(&source).map_err(|e| errors(frame_errors(vec![e])))?;
    if let Some(resolution) = args.resolution {
        desc.resolution = resolution;
    }
    let graph = fg_graph::validate::validate(&desc, &map).map_err(|e| errors(frame_errors(e)))?;
    let session = fg_exercise::Session::new()?;
    // The driver's sizes and alignments, asked before compiling (nothing is created).
    let queried = session.memory_model(&graph)?;
    if let Some(file) = &args.write_memory_model {
        std::fs::write(file, queried.to_json())
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
    }
    let schedule = match &args.schedule {
        Some(file) => read_schedule(file)?,
        None => {
            let options = Options {
                no_alias: args.no_alias,
                declaration_order: args.declaration_order,
            };
            let given = args
                .memory_model
                .as_deref()
                .map(crate::read_memory_model)
                .transpose()?;
            let model = match (&given, args.formula_bytes) {
                (_, true) => None,
                (Some(model), false) => Some(model),
                (None, false) => Some(&queried),
            };
            let compiled = fg_graph::compile_with_model(&graph, &options, model)
                .map_err(|e| errors(frame_errors(vec![e])))?;
            contract::from_schedule(&graph, &compiled)
        }
    };
    let runs = args
        .frames
        .map_or(1, |n| n.div_ceil(schedule.frames.max(1)).max(1));
    let mut report = session.run(&graph, &schedule)?;
    for _ in 1..runs {
        let next = session.run(&graph, &schedule)?;
        report.absorb(next);
    }
    print!("{}", report.summary());
    if let Some(file) = &args.report {
        let json = serde_json::to_string_pretty(&report)
            .map_err(|e| format!("cannot write the report: {e}"))?;
        std::fs::write(file, json + "\n")
            .map_err(|e| format!("cannot write {}: {e}", file.display()))?;
    }
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// A schedule in contract form; unknown fields are ignored, any `fgc-schedule/N` accepted.
fn read_schedule(file: &std::path::Path) -> Result<contract::Schedule, String> {
    let shown = file.display();
    let text = std::fs::read_to_string(file).map_err(|e| format!("cannot read {shown}: {e}"))?;
    let schedule: contract::Schedule = serde_json::from_str(&text)
        .map_err(|e| format!("{shown}:{}:{}: not a schedule: {e}", e.line(), e.column()))?;
    if !schedule.format.starts_with("fgc-schedule/") {
        return Err(format!(
            "{shown} is format '{}', not an fgc schedule (this fgc writes '{}')",
            schedule.format,
            contract::FORMAT
        ));
    }
    Ok(schedule)
}
