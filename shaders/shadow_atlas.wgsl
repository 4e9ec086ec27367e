// shadows (kind `shadow_atlas`): the room's depth from a shadowed light into its atlas tile.
// The tile's viewport and scissor are set by the pass; `vs_clear` resets one tile to the far
// plane (a cached atlas keeps every other tile, so the render pass cannot clear). A cached atlas
// keeps the static level's depth per tile in a second texture; `fs_restore` copies a tile of it
// into the atlas (a depth copy of part of a texture is not allowed), and the moving objects are
// drawn on top: the nearest depth of both, as rendering everything at once gives.

struct ShadowTile {
    view_proj: mat4x4<f32>,
};

@group(1) @binding(0) var<uniform> tile: ShadowTile;

struct ShadowVertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) material: u32,
    // The instance's offset (room.rs's RoomInstance): moving objects where the frame has them.
    @location(3) offset: vec3<f32>,
};

@vertex
fn vs_main(vertex: ShadowVertex) -> @builtin(position) vec4<f32> {
    return tile.view_proj * vec4<f32>(vertex.position + vertex.offset, 1.0);
}

// A triangle covering the viewport at depth 1 (drawn with depth compare Always).
@vertex
fn vs_clear(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let uv = vec2<f32>(f32((index << 1u) & 2u), f32(index & 2u));
    return vec4<f32>(uv * 2.0 - vec2<f32>(1.0), 1.0, 1.0);
}

// The static level's depth, tile for tile as the atlas lays them out; bound as an unfilterable
// float texture, since GL cannot textureLoad a depth texture.
@group(2) @binding(0) var static_depth: texture_2d<f32>;

// Drawn with `vs_clear`'s triangle, depth compare Always: the tile becomes its static depth.
@fragment
fn fs_restore(@builtin(position) frag: vec4<f32>) -> @builtin(frag_depth) f32 {
    return textureLoad(static_depth, vec2<i32>(frag.xy), 0).r;
}
