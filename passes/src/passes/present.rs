//! `present`: hands the finished image to the display. Two forms:
//! - a copy: reads the image as copy_src and writes the backbuffer as copy_dst (doom_room.ron);
//! - a present: reads the backbuffer as `present` and nothing else (doom.ron, where UI compose
//!   writes the backbuffer itself). Headless there is no swapchain: the run reads the backbuffer
//!   back, so this form records only a marker.
//!
//! Each form is a set of optional slots (`copying`: image, backbuffer; `presenting`:
//! presented); the signature keeps a set whole, and a pass declares exactly one.

use fg_graph::desc::Usage;

use crate::decl::{KindDecl, NoParams, optional};
use crate::registry::{Pass, PassInputs, SetupContext, SetupError};

/// The forms, as the optional slots' conditions.
const COPYING: &str = "copying";
const PRESENTING: &str = "presenting";

pub const DECL: KindDecl = KindDecl {
    params: <NoParams as crate::decl::Params>::specs,
    settings: None,
    signature: &[
        optional("image", Usage::CopySrc, COPYING),
        optional("backbuffer", Usage::CopyDst, COPYING),
        optional("presented", Usage::Present, PRESENTING),
    ],
};

struct Present {
    copy: bool,
}

pub fn create(ctx: &SetupContext<'_>) -> Result<Box<dyn Pass>, SetupError> {
    ctx.checked_params::<NoParams>()?;
    let declared = ctx.check_signature_for(DECL.signature, &[])?;
    // The signature keeps each form's slots together; a pass is one form.
    let copy = declared.has("image");
    if copy == declared.has("presented") {
        return Err(ctx.error(
            "a 'present' pass either reads one resource as present and nothing else, or copies (copy_src to copy_dst)",
        ));
    }
    Ok(Box::new(Present { copy }))
}

impl Pass for Present {
    fn record(&mut self, encoder: &mut wgpu::CommandEncoder, inputs: &PassInputs<'_>) {
        // No render or compute pass to carry the label: a marker (a group would crash lavapipe).
        encoder.insert_debug_marker(inputs.label);
        if !self.copy {
            return;
        }
        let Some(source) = inputs.nth(Usage::CopySrc, 0).and_then(|b| b.texture()) else {
            return;
        };
        let Some(target) = inputs.nth(Usage::CopyDst, 0).and_then(|b| b.texture()) else {
            return;
        };
        let size = wgpu::Extent3d {
            width: source.width().min(target.width()),
            height: source.height().min(target.height()),
            depth_or_array_layers: 1,
        };
        encoder.copy_texture_to_texture(source.as_image_copy(), target.as_image_copy(), size);
    }
}
