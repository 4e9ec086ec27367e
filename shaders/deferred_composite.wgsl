// composite (kind `deferred_composite`): the talk's final composite onto the lit L-buffer:
// specular reflections (SSR where it is confident, else the box-projected cube maps of the
// probes in the pixel's cluster cell, or of every probe: the reference), times the specular
// occlusion the SSAO gives, then height and distance fog. The L-buffer is the render target and
// cannot be read here: the pass blends `src + dst * src.a`, with src.a the fog's transmittance,
// so with no reflections and no fog (src = 0, src.a = 1) the L-buffer is left bit for bit.

// Depth bound as an unfilterable float texture: GL cannot textureLoad a depth texture.
@group(0) @binding(1) var depth: texture_2d<f32>;
@group(0) @binding(2) var normals: texture_2d<f32>;
@group(0) @binding(3) var specular: texture_2d<f32>;
@group(0) @binding(4) var ssao: texture_2d<f32>;
@group(0) @binding(5) var ssr: texture_2d<f32>;
@group(0) @binding(6) var probe_cubes: texture_2d_array<f32>;
@group(0) @binding(7) var<storage, read> probe_data: array<ClusterProbe>;
// The cluster lists (cluster_lights.wgsl's layout): offset list .x offset, .y probe count in
// bits 24..32; item rows with the probe index in bits 24..32.
@group(0) @binding(8) var<storage, read> cluster_offsets: array<vec2<u32>>;
@group(0) @binding(9) var<storage, read> cluster_items: array<u32>;

struct CompositeSettings {
    // rgb: fog colour (radiance); a: density per metre at `fog_height`.
    fog: vec4<f32>,
    // x: height (m) where density is `fog.a`; y: falloff per metre above it; z: 1 fog on.
    fog_shape: vec4<f32>,
    // x: reflections on; y: SSR on; z: ambient occlusion on; w: every probe for every pixel
    // (the reference) instead of the cell's.
    switches: vec4<u32>,
};

@group(1) @binding(0) var<uniform> settings: CompositeSettings;
@group(1) @binding(1) var linear_sampler: sampler;

fn probe_sample(layer_base: u32, direction: vec3<f32>, lod: f32) -> vec3<f32> {
    let c = cube_face_sample_coords(direction);
    return textureSampleLevel(probe_cubes, linear_sampler, c.xy, layer_base + u32(c.z), lod).rgb;
}

// Lagarde and de Rousiers (2014): occlusion of a specular lobe from ambient visibility.
fn specular_occlusion(n_dot_v: f32, ao: f32, roughness: f32) -> f32 {
    return clamp(pow(n_dot_v + ao, exp2(-16.0 * roughness - 1.0)) - 1.0 + ao, 0.0, 1.0);
}

// Transmittance of exponential height fog along the segment from the eye to `position`.
fn fog_transmittance(eye: vec3<f32>, position: vec3<f32>) -> f32 {
    let falloff = max(settings.fog_shape.y, 1e-4);
    let distance = length(position - eye);
    let rise = position.y - eye.y;
    let at_eye = settings.fog.a * exp(-falloff * (eye.y - settings.fog_shape.x));
    // The average of exp(-falloff * h) over the segment, exactly (its limit 1 when level).
    var average = 1.0;
    if (abs(falloff * rise) > 1e-4) {
        average = (1.0 - exp(-falloff * rise)) / (falloff * rise);
    }
    return exp(-at_eye * distance * average);
}

@fragment
fn fs_main(in: FullscreenVaryings) -> @location(0) vec4<f32> {
    // The rendered rectangle of depth (all of it at full resolution).
    let size = rendered_size(vec2<f32>(textureDimensions(depth)));
    let texel = texel_at(in.uv, size);
    let d = textureLoad(depth, texel, 0).x;
    if (d >= 1.0) {
        return vec4<f32>(0.0, 0.0, 0.0, 1.0);
    }
    let uv = (vec2<f32>(texel) + vec2<f32>(0.5)) / size;
    let position = world_from_depth(view.inv_view_proj, uv, d);
    let eye = view.camera_position.xyz;
    var reflection = vec3<f32>(0.0);
    if (settings.switches.x != 0u) {
        let normal = octahedral_decode(textureLoad(normals, texel, 0).xy);
        let material = textureLoad(specular, texel, 0);
        let f0 = material.rgb;
        let roughness = 1.0 - material.a;
        let v = normalize(eye - position);
        let r = reflect(-v, normal);
        var acc = ProbeLight(vec3<f32>(0.0), vec3<f32>(0.0), 0.0);
        if (settings.switches.w != 0u) {
            for (var k = 0u; k < view.counts.z; k++) {
                add_probe(probe_data[k], position, normal, roughness, r, &acc);
            }
        } else {
            // The cell's probes in index order: the same sum as the loop above, as a probe whose
            // influence box misses the point adds nothing (and the cell lists miss none).
            let entry = cluster_offsets[cell_of(vec2<f32>(texel) + vec2<f32>(0.5), position)];
            for (var k = 0u; k < (entry.y >> 24u); k++) {
                add_probe(probe_data[cluster_items[entry.x + k] >> 24u], position, normal, roughness, r, &acc);
            }
        }
        if (acc.weight > 0.0) {
            reflection = acc.specular / acc.weight;
        }
        if (settings.switches.y != 0u) {
            let traced = textureSampleLevel(ssr, linear_sampler, view_rendered_uv(in.uv, vec2<f32>(textureDimensions(ssr))), 0.0);
            reflection = mix(reflection, traced.rgb, clamp(traced.a, 0.0, 1.0));
        }
        // The forward pass's Fresnel (shade_surface), so probes alone reproduce its reflections.
        let n_dot_v = max(dot(normal, v), 1e-4);
        let fresnel = f0 + (max(vec3<f32>(1.0 - roughness), f0) - f0) * pow(1.0 - n_dot_v, 5.0);
        reflection *= fresnel;
        if (settings.switches.z != 0u) {
            // The 2 x 2 half-resolution texels around the pixel in one gather: a box blur of the
            // SSAO's per-pixel noise on its 2x upsample.
            let ao4 = textureGather(0, ssao, linear_sampler, view_rendered_uv(in.uv, vec2<f32>(textureDimensions(ssao))));
            let ao = ao4.x + ao4.y + ao4.z + ao4.w;
            reflection *= specular_occlusion(n_dot_v, ao * 0.25, roughness);
        }
    }
    var transmittance = 1.0;
    if (settings.fog_shape.z != 0.0) {
        transmittance = fog_transmittance(eye, position);
    }
    return vec4<f32>(reflection * transmittance + settings.fog.rgb * (1.0 - transmittance), transmittance);
}
