//! `tonemap`: HDR to display, a compute pass that can run on the async queue.

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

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

struct Tonemap {
    pipeline: wgpu::ComputePipeline,
    settings: wgpu::BindGroup,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let operator = params.operator.code();
    let settings = Settings {
        exposure: params.exposure,
        operator,
        pad: [0; 2],
    };
    let (pipeline, settings) = super::settings_compute(ctx, bytemuck::bytes_of(&settings))?;
    Ok(Box::new(Tonemap { pipeline, settings }))
}

impl Pass for Tonemap {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let Some(target) = inputs.nth(Usage::StorageWrite, 0).and_then(|b| b.texture()) else {
            return;
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(inputs.label),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.settings, &[]);
        pass.dispatch_workgroups(target.width().div_ceil(8), target.height().div_ceil(8), 1);
    }
}
