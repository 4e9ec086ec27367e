// Clustered forward lighting (DOOM 2016, "The Devil is in the Details"): the one lighting function
// of every lit room pass. `shade_surface` walks the pixel's cluster cell (or, for the reference
// path, every item of the scene): decals first (box projection, atlas scale/bias, normal blending,
// mip from derivatives, artist order), then lights (per-item clip-volume early-out, GGX + Lambert
// from lighting.wgsl), then probes (box-projected reflections from the cube-map array indexed by
// probe id, diffuse indirect from the same cubes' small mips). Which path runs is a uniform value,
// not a shader permutation. Needs doom_view.wgsl (binding 0), lighting.wgsl, probes.wgsl and
// cluster_lights.wgsl (the lights: bindings 1..3, ClusterLight, Surface, direct_light) before
// it, and the including pass defines `probe_sample(layer_base, direction, lod) -> vec3<f32>` and
// `shadow_visibility(light, surface) -> f32` (the fraction of the light reaching the surface:
// the opaque pass's PCF lookup into the shadow atlas or its ray-traced reference, 1 for a pass
// without shadows).

struct ClusterDecal {
    // The talk's M_decalProj = M_scale * M_decal^-1: world to [0, 1]^3 inside the box.
    projection: mat4x4<f32>,
    // uv_atlas = uv * xy + zw.
    scale_bias: vec4<f32>,
    // World axes of the decal box (z: the projection axis, either way through the surface).
    axis_x: vec4<f32>,
    axis_y: vec4<f32>,
    axis_z: vec4<f32>,
};


// cluster_lights.wgsl's lists and lights at 1..3.
const CLUSTER_BINDING: u32 = 1u;
@group(0) @binding(4) var<storage, read> decal_data: array<ClusterDecal>;
@group(0) @binding(5) var<storage, read> probe_data: array<ClusterProbe>;
// Layer 0: albedo and coverage; layer 1: normal xy (0..1), specular, smoothness.
@group(0) @binding(6) var decal_atlas: texture_2d_array<f32>;

const MODE_CLUSTERED: u32 = 0u;
const MODE_BRUTE_FORCE: u32 = 1u;
// Debug: r = lights evaluated (clustered), g = lights reaching the pixel found by the clusters,
// b = lights truly reaching it (every light tested), a = 1.
const MODE_COUNT: u32 = 2u;
// The talk's "Leveraging Access Patterns": how the clustered lists are walked (uniform values of
// the one shader). Per lane: every lane walks its own cell's list (per-lane, i.e. vector, loads).
// Scalarised: every step the subgroup takes the minimum of its lanes' current items
// (subgroupMin), the lanes whose current item it is process it and advance, until every lane is
// done; the item index is subgroup-uniform, so its loads can be scalar. Each lane still sees its
// own items in its own order, so the sums are bit-identical.
const ITERATION_PER_LANE: u32 = 0u;
const ITERATION_SCALARISED: u32 = 1u;

struct Shaded {
    // Everything but the probes' reflections.
    radiance: vec3<f32>,
    // The probes' reflections (the opaque pass leaves them to the deferred composite when asked).
    reflection: vec3<f32>,
    normal: vec3<f32>,
    f0: vec3<f32>,
    smoothness: f32,
};

fn hash2(p: vec2<f32>) -> f32 {
    return fract(sin(dot(p, vec2<f32>(127.1, 311.7))) * 43758.5453);
}

// The room's materials (scene/src/procedural.rs): floor, wall, pillar, crate, moving.
fn room_material(position: vec3<f32>, normal: vec3<f32>, material: u32) -> Surface {
    var s: Surface;
    s.position = position;
    s.normal = normal;
    s.emissive = vec3<f32>(0.0);
    let an = abs(normal);
    // Planar coordinates on the face.
    var uv = position.xz;
    if (an.x > 0.5) {
        uv = position.zy;
    } else if (an.z > 0.5) {
        uv = position.xy;
    }
    switch material {
        case 0u: { // floor: 1 m metal tiles with dark grout
            let cell = floor(uv);
            let f = fract(uv);
            let grout = step(0.04, f.x) * step(0.04, f.y);
            let tint = 0.75 + 0.25 * hash2(cell);
            s.albedo = vec3<f32>(0.32, 0.30, 0.28) * tint * (0.35 + 0.65 * grout);
            s.f0 = vec3<f32>(0.35) * grout + vec3<f32>(0.04) * (1.0 - grout);
            s.roughness = 0.35 + 0.3 * hash2(cell + 17.0);
        }
        case 1u: { // wall: 2 m panels, a glowing strip at 1.2 m and under the ceiling
            let panel = fract(uv * vec2<f32>(0.5, 0.5));
            let seam = step(0.02, panel.x) * step(0.02, panel.y);
            s.albedo = vec3<f32>(0.42, 0.40, 0.37) * (0.4 + 0.6 * seam);
            s.f0 = vec3<f32>(0.06);
            s.roughness = 0.6;
            if (an.y < 0.5) {
                let strip = step(abs(position.y - 1.2), 0.04);
                s.emissive = vec3<f32>(1.6, 0.35, 0.08) * strip;
            }
        }
        case 2u: { // pillar: brushed metal with rings
            let ring = step(0.08, fract(position.y * 0.5));
            s.albedo = vec3<f32>(0.25, 0.26, 0.28) * (0.5 + 0.5 * ring);
            s.f0 = vec3<f32>(0.6, 0.6, 0.62);
            s.roughness = 0.3;
        }
        case 3u: { // crate: olive painted, edge wear
            let f = abs(fract(uv * 2.0) - 0.5);
            let edge = step(0.45, max(f.x, f.y));
            s.albedo = mix(vec3<f32>(0.22, 0.26, 0.12), vec3<f32>(0.45, 0.42, 0.38), edge);
            s.f0 = mix(vec3<f32>(0.04), vec3<f32>(0.5), edge);
            s.roughness = mix(0.7, 0.35, edge);
        }
        default: { // moving boxes: red-lit machinery
            s.albedo = vec3<f32>(0.5, 0.1, 0.08);
            s.f0 = vec3<f32>(0.05);
            s.roughness = 0.4;
            s.emissive = vec3<f32>(0.2, 0.02, 0.0);
        }
    }
    return s;
}

fn apply_decal(index: u32, s: ptr<function, Surface>, dpdx_p: vec3<f32>, dpdy_p: vec3<f32>) {
    // The box test first, from the projection alone; the rest of the decal only when inside.
    let q = (decal_data[index].projection * vec4<f32>((*s).position, 1.0)).xyz;
    if (any(q < vec3<f32>(0.0)) || any(q > vec3<f32>(1.0))) {
        return;
    }
    let decal = decal_data[index];
    // Both sides of the box take the decal: the procedural scene projects its wall decals along
    // +x on both walls, so the right-hand walls face theirs from behind. It fades out as the face
    // turns edge-on to the projection axis (none below |n.z| = 0.1, whole from 0.6), where it
    // would smear, and towards the box's near and far faces.
    let facing = abs(dot((*s).normal, decal.axis_z.xyz));
    let fade = clamp(facing * 2.0 - 0.2, 0.0, 1.0) * clamp((0.5 - abs(q.z - 0.5)) * 8.0, 0.0, 1.0);
    if (fade <= 0.0) {
        return;
    }
    let sb = decal.scale_bias;
    let uv = vec2<f32>(q.x, 1.0 - q.y) * sb.xy + sb.zw;
    // Mip selection from the derivatives of the world position, carried into atlas space.
    let gx = (decal.projection * vec4<f32>(dpdx_p, 0.0)).xy * vec2<f32>(1.0, -1.0) * sb.xy;
    let gy = (decal.projection * vec4<f32>(dpdy_p, 0.0)).xy * vec2<f32>(1.0, -1.0) * sb.xy;
    let albedo = textureSampleGrad(decal_atlas, decal_sampler, uv, 0, gx, gy);
    let detail = textureSampleGrad(decal_atlas, decal_sampler, uv, 1, gx, gy);
    let a = albedo.a * fade;
    (*s).albedo = mix((*s).albedo, albedo.rgb, a);
    (*s).f0 = mix((*s).f0, vec3<f32>(detail.b), a);
    (*s).roughness = mix((*s).roughness, 1.0 - detail.a, a);
    // Normal-map blending: the decal's tangent-space normal in the decal's frame around the surface normal.
    let t = detail.rg * 2.0 - vec2<f32>(1.0);
    let decal_normal = normalize(t.x * decal.axis_x.xyz - t.y * decal.axis_y.xyz + (*s).normal * max(1.0 - dot(t, t), 0.05));
    (*s).normal = normalize(mix((*s).normal, decal_normal, a));
}

// The one lighting function. `frag`: pixel position (for the cell); `eye`: camera position;
// `use_probes`: false while the probes themselves are captured (they then get `ambient`).
// `iteration`: ITERATION_PER_LANE or ITERATION_SCALARISED; `fast_path`: the single-cell fast path.
// Both only change how the clustered lists are walked, never what each pixel sums, nor its order.
fn shade_surface(surface: Surface, frag: vec2<f32>, eye: vec3<f32>, mode: u32, iteration: u32, fast_path: bool, use_probes: bool, ambient: vec3<f32>) -> Shaded {
    var s = surface;
    let v = normalize(eye - s.position);
    let dpdx_p = dpdx(s.position);
    let dpdy_p = dpdy(s.position);
    var offset = 0u;
    var light_count = view.counts.x;
    var decal_count = view.counts.y;
    var probe_count = view.counts.z;
    let clustered = mode != MODE_BRUTE_FORCE;
    var scalarised = false;
    if (clustered) {
        let cell = cell_of(frag, s.position);
        var entry = cluster_offsets[cell];
        // The single-cell fast path [Fuller15]: every lane of the subgroup in the same cell, so
        // the cell's list (offset and counts from the first lane) is walked with uniform indices.
        // The subgroup ops run in uniform control flow (every lane reaches them).
        let first = subgroupBroadcastFirst(cell);
        let one_cell = subgroupAll(cell == first);
        if (fast_path && one_cell) {
            entry = vec2<u32>(subgroupBroadcastFirst(entry.x), subgroupBroadcastFirst(entry.y));
        } else {
            scalarised = iteration == ITERATION_SCALARISED && mode == MODE_CLUSTERED;
        }
        offset = entry.x;
        light_count = entry.y & 0xfffu;
        decal_count = (entry.y >> 12u) & 0xfffu;
        probe_count = entry.y >> 24u;
    }
    // Decals, in artist order (index order is sort order), before any light.
    if (scalarised) {
        var k = 0u;
        loop {
            var mine = NO_ITEM;
            if (k < decal_count) {
                mine = (cluster_items[offset + k] >> 12u) & 0xfffu;
            }
            let index = subgroupMin(mine);
            if (index == NO_ITEM) {
                break;
            }
            if (mine == index) {
                apply_decal(index, &s, dpdx_p, dpdy_p);
                k++;
            }
        }
    } else {
        for (var k = 0u; k < decal_count; k++) {
            var index = k;
            if (clustered) {
                index = (cluster_items[offset + k] >> 12u) & 0xfffu;
            }
            apply_decal(index, &s, dpdx_p, dpdy_p);
        }
    }
    var out: Shaded;
    out.normal = s.normal;
    out.f0 = s.f0;
    out.smoothness = 1.0 - s.roughness;
    if (mode == MODE_COUNT) {
        var found = 0u;
        for (var k = 0u; k < light_count; k++) {
            if (inside_light(cluster_items[offset + k] & 0xfffu, s.position)) {
                found += 1u;
            }
        }
        var truly = 0u;
        for (var i = 0u; i < view.counts.x; i++) {
            if (inside_light(i, s.position)) {
                truly += 1u;
            }
        }
        out.radiance = vec3<f32>(f32(light_count), f32(found), f32(truly));
        out.reflection = vec3<f32>(0.0);
        return out;
    }
    var radiance = s.emissive + direct_light(s, v, offset, light_count, clustered, scalarised);
    let n_dot_v = max(dot(s.normal, v), 1e-4);
    let fresnel = s.f0 + (max(vec3<f32>(1.0 - s.roughness), s.f0) - s.f0) * pow(1.0 - n_dot_v, 5.0);
    var indirect_diffuse = ambient;
    var indirect_specular = ambient;
    if (use_probes) {
        let r = reflect(-v, s.normal);
        var acc = ProbeLight(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
        if (scalarised) {
            var k = 0u;
            loop {
                var mine = NO_ITEM;
                if (k < probe_count) {
                    mine = cluster_items[offset + k] >> 24u;
                }
                let index = subgroupMin(mine);
                if (index == NO_ITEM) {
                    break;
                }
                if (mine == index) {
                    add_probe(probe_data[index], s.position, s.normal, s.roughness, r, &acc);
                    k++;
                }
            }
        } else {
            for (var k = 0u; k < probe_count; k++) {
                var index = k;
                if (clustered) {
                    index = cluster_items[offset + k] >> 24u;
                }
                add_probe(probe_data[index], s.position, s.normal, s.roughness, r, &acc);
            }
        }
        if (acc.weight > 0.0) {
            indirect_diffuse = acc.diffuse / acc.weight;
            indirect_specular = acc.specular / acc.weight;
        }
    }
    radiance += indirect_diffuse * s.albedo * (vec3<f32>(1.0) - fresnel);
    out.radiance = radiance;
    out.reflection = indirect_specular * fresnel;
    return out;
}
