//! `tonemap`: HDR to display, a compute pass that can run on the async queue.

use fg_graph::desc::Usage;
use serde::Deserialize;

use crate::decl::{KindDecl, ParamValue, SettingsDecl, params, settings, slot};
use crate::registry::{Pass, SetupContext, SetupError};

/// The display curve of shaders/tonemap_operator.wgsl, shared with `tonemap_upsample`: a RON
/// identifier (`operator: Aces`), the variant's index the shader's `CURVE_*`.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
pub(super) enum Operator {
    #[default]
    Reinhard,
    Aces,
}

impl Operator {
    /// The shader's `curve` value.
    pub(super) fn code(self) -> u32 {
        self as u32
    }
}

impl ParamValue for Operator {
    fn type_name() -> String {
        "`Reinhard` or `Aces` (RON identifier)".into()
    }
    fn render(&self) -> String {
        format!("{self:?}")
    }
}

params! {
    struct Params {
        /// Multiplies the radiance before the curve (as `tonemap_upsample`).
        exposure: f32 = 1.0, in [0.0, 1e4];
        /// Reinhard, or the ACES fit.
        operator: Operator = Operator::Reinhard;
    }
}

settings! {
    struct Settings {
        exposure: f32,
        curve: u32,
        pad: [u32; 2],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<Settings>("Settings")),
    signature: &[
        slot("hdr", Usage::Sampled),
        slot("ldr", Usage::StorageWrite),
    ],
};

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let settings = Settings {
        exposure: params.exposure,
        curve: params.operator.code(),
        pad: [0; 2],
    };
    super::storage_target_compute(ctx, bytemuck::bytes_of(&settings))
}
