//! `lights`: fills a light-list buffer (count, then lights) on the GPU.

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, params, settings, slot};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

params! {
    struct Params {
        /// Lights to place, at most `(bytes - 16) / 32` of the list (checked at setup).
        count: u32 = 4;
        /// Metres: each light's range (the light's w).
        radius: f32 = 20.0, in [1e-3, 1e6];
        /// Each light's intensity.
        intensity: f32 = 1.0, in [0.0, 1e6];
        /// Seeds the placement and hue hash.
        seed: u32 = 0;
    }
}

settings! {
    struct Settings {
        count: u32,
        radius: f32,
        intensity: f32,
        seed: u32,
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<Settings>("Settings")),
    signature: &[slot("list", Usage::StorageWrite)],
};

/// Bytes of the list header and of one light (shaders/lighting.wgsl).
const HEADER: u64 = 16;
const LIGHT: u64 = 32;

struct Lights {
    pipeline: wgpu::ComputePipeline,
    settings: wgpu::BindGroup,
    count: u32,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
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
        radius: params.radius,
        intensity: params.intensity,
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
