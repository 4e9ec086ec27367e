//! fg-passes: the wgpu executor for fgc schedules and its pass library.
//!
//! - [`device`]: headless adapter and device, validation errors recorded.
//! - [`pool`], [`arena`], [`resources`]: physical memory from the compiler's lifetimes and heaps.
//! - [`registry`]: the [`Pass`] trait, pass kinds, typed params; [`passes`] holds the kinds.
//! - [`shader`], [`binding_check`]: naga reflection and the check of shaders against declarations.
//! - [`execute`]: runs a schedule; [`timer`] measures it; [`report`] and [`trace`] write it down.

pub mod arena;
pub mod binding_check;
pub mod clobber;
pub mod cpu_clock;
pub mod decl;
pub mod device;
pub mod execute;
pub mod formats;
pub mod layout;
pub mod passes;
pub mod pool;
pub mod readback;
pub mod registry;
pub mod report;
pub mod resources;
pub mod scene;
pub mod shader;
pub mod timer;
pub mod trace;

/// The wgpu this crate is built against, for pass kinds registered from outside.
pub use wgpu;

pub use binding_check::{
    BindingError, UnknownKind, check_bindings, check_bindings_with, unknown_kinds,
};
pub use device::{DeviceError, DeviceOptions, Gpu};
pub use execute::{
    Breakdown, ExecError, ExecOptions, Executor, MIN_SCALE, Repetition, SceneClock, render_scale,
};
pub use readback::RgbaImage;
pub use registry::{Kind, Pass, PassInputs, Registry, SetupContext, SetupError};
