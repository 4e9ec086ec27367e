//! `tonemap`: HDR to display, a compute pass that can run on the async queue.

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, SetupContext, SetupError};

/// The display curve of shaders/tonemap_operator.wgsl, shared with `tonemap_upsample`.
#[derive(Debug, Default, Deserialize)]
pub(super) enum Operator {
    #[default]
    Reinhard,
    Aces,
}

impl Operator {
    /// The shader's `operator` value.
    pub(super) fn code(&self) -> u32 {
        match self {
            Operator::Reinhard => 0,
            Operator::Aces => 1,
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    exposure: f32,
    operator: Operator,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            exposure: 1.0,
            operator: Operator::Reinhard,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    exposure: f32,
    operator: u32,
    pad: [u32; 2],
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let operator = params.operator.code();
    let settings = Settings {
        exposure: super::check_param(ctx, "exposure", params.exposure, 0.0..=1e4)?,
        operator,
        pad: [0; 2],
    };
    super::storage_target_compute(ctx, bytemuck::bytes_of(&settings))
}
