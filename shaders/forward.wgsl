// forward: every light of the list on every pixel, against the pre-pass depth (less-equal
// test, no writes), through the shared GGX + Lambert BRDF of lighting.wgsl. The terrain is one material.

@group(0) @binding(0) var<storage, read> list: LightList;

struct Shading {
    ambient: vec4<f32>,
};

@group(2) @binding(0) var<uniform> shading: Shading;

const TERRAIN_ALBEDO = vec3<f32>(0.8);
const TERRAIN_F0 = vec3<f32>(0.04);
const TERRAIN_ROUGHNESS = 0.5;

struct Varyings {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

@vertex
fn vs_main(vertex: Vertex) -> Varyings {
    return Varyings(clip_position(vertex.position), vertex.position, vertex.normal);
}

@fragment
fn fs_main(in: Varyings) -> @location(0) vec4<f32> {
    let normal = normalize(in.normal);
    let view = normalize(camera.position.xyz - in.world);
    var colour = shading.ambient.rgb;
    for (var i = 0u; i < list.count; i++) {
        colour += shade_point_light(list.lights[i], in.world, normal, view, TERRAIN_ALBEDO, TERRAIN_F0, TERRAIN_ROUGHNESS);
    }
    return vec4<f32>(colour, 1.0);
}
