// The clustered lights (DOOM 2016, "The Devil is in the Details"): the light half of the one
// lighting function. The light layout, the cluster lists, the per-light BRDF and falloff and the
// walk over a cell's lights live here so that every lit pass, fragment or compute, sums lights
// the same way: shade_surface (clustered_lighting.wgsl) for surfaces, particle_light_atlas for
// particles. Needs doom_view.wgsl (binding 0) and lighting.wgsl before it; binds CLUSTER_BINDING
// and the two after it. The including pass defines `const CLUSTER_BINDING: u32` (1 for the
// surfaces and the particle atlas, 2 for the particles' per-pixel reference, whose binding 1 is
// the atlas) and `shadow_visibility(light, surface) -> f32` (1 where it has no shadows).

// Every light is lit through its clip volume: up to 6 planes, inside when dot(xyz, p) + w <= 0.
struct ClusterLight {
    planes: array<vec4<f32>, 6>,
    // xyz: the point light's center or the projector's apex; w: 0 point, 1 projector.
    position: vec4<f32>,
    // rgb: colour times intensity; w: the point light's falloff radius or the projector's range.
    colour: vec4<f32>,
    // Projector basis (axis_z: the direction); w of x and y: tangents of the half angles;
    // w of z: the light's scene index (the shadow records are indexed by it).
    axis_x: vec4<f32>,
    axis_y: vec4<f32>,
    axis_z: vec4<f32>,
};

// Offset list: .x item-list offset, .y light count bits 0..12, decal 12..24, probe 24..32.
@group(0) @binding(CLUSTER_BINDING) var<storage, read> cluster_offsets: array<vec2<u32>>;
// Item list rows: light bits 0..12, decal 12..24, probe 24..32.
@group(0) @binding(CLUSTER_BINDING + 1u) var<storage, read> cluster_items: array<u32>;
@group(0) @binding(CLUSTER_BINDING + 2u) var<storage, read> light_data: array<ClusterLight>;

// No item: above every 12-bit index.
const NO_ITEM: u32 = 0xffffffffu;
// A point counts as inside a plane up to 0.5 mm outside (the CPU build keeps cells up to 1 mm out).
const PLANE_TOLERANCE: f32 = 5e-4;

struct Surface {
    position: vec3<f32>,
    normal: vec3<f32>,
    albedo: vec3<f32>,
    f0: vec3<f32>,
    roughness: f32,
    emissive: vec3<f32>,
};

// The per-item early-out reads only the planes (one vec4 at a time, stopping at the first that
// rejects), not the whole light: the talk's "Optimizing Data Fetching" on a CPU rasteriser, where
// every lane's load is a gather.
fn inside_light(index: u32, p: vec3<f32>) -> bool {
    for (var i = 0u; i < 6u; i++) {
        let plane = light_data[index].planes[i];
        if (dot(plane.xyz, p) + plane.w > PLANE_TOLERANCE) {
            return false;
        }
    }
    return true;
}

fn light_contribution(light: ClusterLight, s: Surface, v: vec3<f32>) -> vec3<f32> {
    let to_light = light.position.xyz - s.position;
    let d2 = max(dot(to_light, to_light), 1e-4);
    let l = to_light * inverseSqrt(d2);
    var attenuation = 1.0 / (1.0 + d2);
    let reach = light.colour.w;
    if (light.position.w < 0.5) {
        let x = d2 / (reach * reach);
        let window = clamp(1.0 - x * x, 0.0, 1.0);
        attenuation *= window * window;
    } else {
        let rel = -to_light;
        let z = max(dot(rel, light.axis_z.xyz), 1e-4);
        let sx = abs(dot(rel, light.axis_x.xyz)) / (z * light.axis_x.w);
        let sy = abs(dot(rel, light.axis_y.xyz)) / (z * light.axis_y.w);
        let edge = clamp((1.0 - max(sx, sy)) * 4.0, 0.0, 1.0);
        let depth = clamp(1.0 - pow(z / reach, 4.0), 0.0, 1.0);
        attenuation *= edge * edge * (3.0 - 2.0 * edge) * depth * depth * 4.0;
    }
    if (attenuation <= 0.0) {
        return vec3<f32>(0.0);
    }
    return ggx_lambert(s.normal, v, l, s.albedo, s.f0, s.roughness) * light.colour.rgb * (attenuation * shadow_visibility(light, s));
}

// The lights of a cell (or, `clustered` false, every uploaded light: the reference) summed at
// surface `s` seen along `v`; `offset`, `light_count`: the cell's item-list entry. `scalarised`
// walks the lists the talk's serialised way (subgroupMin; needs uniform control flow), else
// every lane walks its own list. Either way each lane sums its own lights in its own order.
fn direct_light(s: Surface, v: vec3<f32>, offset: u32, light_count: u32, clustered: bool, scalarised: bool) -> vec3<f32> {
    var radiance = vec3<f32>(0.0);
    if (scalarised) {
        var k = 0u;
        loop {
            var mine = NO_ITEM;
            if (k < light_count) {
                mine = cluster_items[offset + k] & 0xfffu;
            }
            let index = subgroupMin(mine);
            if (index == NO_ITEM) {
                break;
            }
            if (mine == index) {
                if (inside_light(index, s.position)) {
                    radiance += light_contribution(light_data[index], s, v);
                }
                k++;
            }
        }
    } else {
        for (var k = 0u; k < light_count; k++) {
            var index = k;
            if (clustered) {
                index = cluster_items[offset + k] & 0xfffu;
            }
            // The per-item early-out: outside its clip volume a light adds nothing.
            if (!inside_light(index, s.position)) {
                continue;
            }
            radiance += light_contribution(light_data[index], s, v);
        }
    }
    return radiance;
}
