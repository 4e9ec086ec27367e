//! `taa` (async compute): temporal anti-aliasing into a History pair (shaders/taa.wgsl): last
//! frame's copy reprojected by the velocity of the nearest surface around each pixel, clipped to
//! the current 3x3 neighbourhood's YCoCg colour box (variance clip), blended with the current
//! frame. The first frame of a run has no history and passes the current frame through.
//!
//! Sub-pixel samples come from `cluster_upload`'s `jitter` (Halton 2,3 over 8 frames, on in
//! frames/doom.ron): every pass that renders through the view is jittered, so on a static camera
//! TAA accumulates eight sample positions per pixel. Without jitter it converges to the
//! un-anti-aliased image and only removes flicker.
//!
//! `mode: "accumulate"` is TAA's reference: the exact running mean of every frame since the run
//! started (frame n, counted from 0 by the frame clock, weighs the history n / (n + 1)), the
//! history read at the same pixel, no clip and no reprojection. On a static camera with jitter on
//! it is, after N frames, the N-sample supersampled frame (give `cluster_upload` a
//! `jitter_period` of at least N, or it repeats its 8 positions). The mean lives in the
//! rgba16float history, rounded to the nearest f16 by the shader every frame (a storage
//! conversion that truncates, as lavapipe's does, would bias it down 0.5% over 32 frames);
//! past a few hundred frames a change under half an f16 step of the mean is lost.
//!
//! Reads: the composed scene, velocity, depth, last frame's history (all sampled); writes this
//! frame's history (storage).

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, SettingsDecl, choices, params, settings, slot};
use crate::registry::{Pass, SetupContext, SetupError};

choices! {
    enum Mode { Filter = "filter", Accumulate = "accumulate" }
}

params! {
    struct Params {
        /// Weight of the current frame, the rest history (docs/RESULTS.md: 0.1 was worse than no TAA under the walk's motion; 0.2 is as good on a held camera and better moving).
        blend: f32 = 0.2, in [0.0, 1.0];
        /// Width of the colour box in standard deviations of the neighbourhood.
        gamma: f32 = 1.25, in [0.0, 100.0];
        /// The TAA above, or the running mean of every frame (the reference).
        mode: Mode = Mode::Filter;
    }
}

settings! {
    struct TaaSettings {
        /// x: weight of the current frame; y: gamma of the variance clip; z: 1 accumulate, 0 filter.
        blend: [f32; 4],
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<TaaSettings>("TaaSettings")),
    signature: &[
        slot("scene", Usage::Sampled),
        slot("velocity", Usage::Sampled),
        slot("depth", Usage::Sampled),
        slot("history", Usage::Sampled),
        slot("resolved", Usage::StorageWrite),
    ],
};

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    // The shader reads the history as its fourth sampled texture, and only that one may be last
    // frame's copy.
    let previous: Vec<bool> = ctx
        .graph
        .accesses_of(ctx.pass)
        .iter()
        .filter(|a| a.usage == Usage::Sampled)
        .map(|a| a.previous)
        .collect();
    if previous != [false, false, false, true] {
        return Err(ctx.error(
            "a 'taa' pass reads last frame's history: its fourth sampled read, and only that one, needs `previous: true`",
        ));
    }
    let accumulate = params.mode.code() as f32;
    let settings = TaaSettings {
        blend: [params.blend, params.gamma, accumulate, 0.0],
    };
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}
