// ui (kind `ui_compose`, async compute): the HUD over the tonemapped image into the backbuffer.
// Health and ammo bars (a dark frame, a fill up to the value) and a crosshair, each a rectangle
// of pixels that passes/src/passes/post/ui_compose.rs lays out (the test reads the same layout);
// outside them the backbuffer is ldr unchanged.

@group(0) @binding(0) var ldr: texture_2d<f32>;
@group(0) @binding(1) var backbuffer: texture_storage_2d<rgba8unorm, write>;

struct Element {
    // min x, min y, max x, max y (pixels, max exclusive).
    rect: vec4<u32>,
    // Premultiplied colour over ldr.
    colour: vec4<f32>,
};

struct UiSettings {
    // x: elements.
    counts: vec4<u32>,
    elements: array<Element, 16>,
};

@group(1) @binding(0) var<uniform> settings: UiSettings;

@compute @workgroup_size(8, 8)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(backbuffer);
    if (id.x >= size.x || id.y >= size.y) {
        return;
    }
    var colour = textureLoad(ldr, id.xy, 0);
    // Later elements draw over earlier ones (frame, then fill).
    for (var i = 0u; i < settings.counts.x; i++) {
        let e = settings.elements[i];
        if (all(id.xy >= e.rect.xy) && all(id.xy < e.rect.zw)) {
            colour = vec4<f32>(e.colour.rgb + colour.rgb * (1.0 - e.colour.a), 1.0);
        }
    }
    textureStore(backbuffer, id.xy, vec4<f32>(colour.rgb, 1.0));
}
