//! `ui_compose` (async compute): a procedural HUD over the tonemapped image into the backbuffer
//! (shaders/ui_compose.wgsl): a health bar bottom left, an ammo bar bottom right (each a dark
//! frame and a fill up to its value) and a crosshair in the centre. [`hud_elements`] lays them
//! out in pixels; the shader draws exactly those rectangles, and outside them copies ldr.
//!
//! Reads: ldr (sampled); writes the backbuffer (storage).

use bytemuck::{Pod, Zeroable};
use fg_graph::desc::Usage;

use crate::decl::{KindDecl, Scalar, SettingsDecl, WgslField, params, settings, slot};
use crate::registry::{Pass, SetupContext, SetupError};

params! {
    struct Params {
        /// Fill of the health bar.
        health: f32 = 0.8, in [0.0, 1.0];
        /// Fill of the ammo bar.
        ammo: f32 = 0.45, in [0.0, 1.0];
    }
}

pub const DECL: KindDecl = KindDecl {
    params: <Params as crate::decl::Params>::specs,
    settings: Some(SettingsDecl::of::<UiSettings>("UiSettings")),
    signature: &[
        slot("ldr", Usage::Sampled),
        slot("backbuffer", Usage::StorageWrite),
    ],
};

/// One HUD rectangle: pixels `min..max` (max exclusive), premultiplied colour drawn over.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HudElement {
    pub min: (u32, u32),
    pub max: (u32, u32),
    pub colour: [f32; 4],
}

/// The WGSL `UiSettings` holds at most this many elements.
const MAX_ELEMENTS: usize = 16;

/// The HUD of a `width` x `height` target, in drawing order.
pub fn hud_elements(width: u32, height: u32, health: f32, ammo: f32) -> Vec<HudElement> {
    let px = |fraction: f32, of: u32| (fraction * of as f32).round() as u32;
    let bar_height = px(0.035, height).max(3);
    let bar_width = px(0.26, width).max(4);
    let top = height.saturating_sub(px(0.05, height) + bar_height);
    let mut elements = Vec::new();
    let mut bar = |left: u32, fill: f32, colour: [f32; 3]| {
        let max = (left + bar_width, top + bar_height);
        elements.push(HudElement {
            min: (left, top),
            max,
            colour: [0.02, 0.02, 0.02, 0.6],
        });
        let inner = bar_width - 2;
        let filled = (fill * inner as f32).round() as u32;
        if filled > 0 {
            let a = 0.9;
            elements.push(HudElement {
                min: (left + 1, top + 1),
                max: (left + 1 + filled, max.1 - 1),
                colour: [colour[0] * a, colour[1] * a, colour[2] * a, a],
            });
        }
    };
    bar(px(0.04, width), health, [0.85, 0.12, 0.08]);
    bar(
        width.saturating_sub(px(0.04, width) + bar_width),
        ammo,
        [0.95, 0.7, 0.15],
    );
    let (cx, cy) = (width / 2, height / 2);
    let arm = px(0.02, height).max(3);
    let gap = 2;
    let white = [0.9, 0.9, 0.9, 0.9];
    for (min, max) in [
        (
            (cx.saturating_sub(gap + arm), cy),
            (cx.saturating_sub(gap), cy + 1),
        ),
        ((cx + gap + 1, cy), (cx + gap + 1 + arm, cy + 1)),
        (
            (cx, cy.saturating_sub(gap + arm)),
            (cx + 1, cy.saturating_sub(gap)),
        ),
        ((cx, cy + gap + 1), (cx + 1, cy + gap + 1 + arm)),
    ] {
        elements.push(HudElement {
            min,
            max,
            colour: white,
        });
    }
    elements
}

/// The WGSL `Element`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuElement {
    rect: [u32; 4],
    colour: [f32; 4],
}

impl WgslField for GpuElement {
    const SCALAR: Scalar = Scalar::Struct;
}

settings! {
    struct UiSettings {
        /// x: elements.
        counts: [u32; 4],
        elements: [GpuElement; MAX_ELEMENTS],
    }
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    let params: Params = ctx.checked_params()?;
    ctx.check_signature(DECL.signature)?;
    let ((width, height), _) = super::texture_access(ctx, Usage::StorageWrite, 0)?;
    let elements = hud_elements(width, height, params.health, params.ammo);
    let mut settings = UiSettings::zeroed();
    settings.counts[0] = elements.len().min(MAX_ELEMENTS) as u32;
    for (slot, e) in settings.elements.iter_mut().zip(&elements) {
        *slot = GpuElement {
            rect: [e.min.0, e.min.1, e.max.0, e.max.1],
            colour: e.colour,
        };
    }
    super::TargetCompute::create(ctx, bytemuck::bytes_of(&settings))
}
