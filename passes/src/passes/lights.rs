//! `lights`: fills a light-list buffer (count, then lights) on the GPU.

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct Params {
    count: u32,
    radius: f32,
    intensity: f32,
    seed: u32,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            count: 4,
            radius: 20.0,
            intensity: 1.0,
            seed: 0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Settings {
    count: u32,
    radius: f32,
    intensity: f32,
    seed: u32,
}

/// Bytes of the list header and of one light (shaders/lighting.wgsl).
const HEADER: u64 = 16;
const LIGHT: u64 = 32;

struct Lights {
    pipeline: wgpu::ComputePipeline,
    settings: wgpu::BindGroup,
    count: u32,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.params()?;
    ctx.expect(Usage::StorageWrite, 1)?;
    let list = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .find(|a| a.usage == Usage::StorageWrite)
        .map(|a| ctx.graph.resource(a.resource));
    let capacity = list.map_or(0, |r| r.bytes().saturating_sub(HEADER) / LIGHT);
    if params.count as u64 > capacity {
        return Err(ctx.error(format!(
            "{} lights do not fit the light list, which holds {capacity}",
            params.count
        )));
    }
    let settings = Settings {
        count: params.count,
        radius: super::check_param(ctx, "radius", params.radius, 1e-3..=1e6)?,
        intensity: super::check_param(ctx, "intensity", params.intensity, 0.0..=1e6)?,
        seed: params.seed,
    };
    let (pipeline, settings) = super::settings_compute(ctx, bytemuck::bytes_of(&settings))?;
    Ok(Box::new(Lights {
        pipeline,
        settings,
        count: params.count,
    }))
}

impl Pass for Lights {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(inputs.label),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, inputs.bind_group, &[]);
        pass.set_bind_group(1, &self.settings, &[]);
        pass.dispatch_workgroups(self.count.max(1).div_ceil(64), 1, 1);
    }
}
