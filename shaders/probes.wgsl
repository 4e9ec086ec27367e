// Environment probes (the talk: "cube map array, index via probe ID"): the probe record and the
// box-projected lookup shared by the forward pass (shade_surface) and the deferred composite.
// No bindings: needs cube_faces.wgsl before it, and the including pass defines
// `probe_sample(layer_base, direction, lod) -> vec3<f32>`.

struct ClusterProbe {
    // xyz: capture position; w: first cube-map layer of this probe (6 * probe id).
    position: vec4<f32>,
    // The influence box: center and half extents, and its axes.
    center: vec4<f32>,
    half_extents: vec4<f32>,
    axis_x: vec4<f32>,
    axis_y: vec4<f32>,
    axis_z: vec4<f32>,
};

struct ProbeLight {
    specular: vec3<f32>,
    diffuse: vec3<f32>,
    weight: f32,
};

fn add_probe(probe: ClusterProbe, position: vec3<f32>, normal: vec3<f32>, roughness: f32, r: vec3<f32>, acc: ptr<function, ProbeLight>) {
    let rel = position - probe.center.xyz;
    let local = vec3<f32>(dot(rel, probe.axis_x.xyz), dot(rel, probe.axis_y.xyz), dot(rel, probe.axis_z.xyz))
        / max(probe.half_extents.xyz, vec3<f32>(1e-4));
    let m = max(abs(local.x), max(abs(local.y), abs(local.z)));
    if (m > 1.0 + 1e-4) {
        return;
    }
    let weight = max(1.0 - m, 0.0) + 1e-3;
    // Box projection: where the reflected ray leaves the influence box, seen from the capture point.
    let rl = vec3<f32>(dot(r, probe.axis_x.xyz), dot(r, probe.axis_y.xyz), dot(r, probe.axis_z.xyz))
        / max(probe.half_extents.xyz, vec3<f32>(1e-4));
    let denominator = select(rl, vec3<f32>(1e-6), abs(rl) < vec3<f32>(1e-6));
    let bound = select(vec3<f32>(-1.0), vec3<f32>(1.0), denominator > vec3<f32>(0.0));
    let exit = max((bound - local) / denominator, vec3<f32>(0.0));
    let hit = position + r * min(exit.x, min(exit.y, exit.z));
    var direction = hit - probe.position.xyz;
    if (dot(direction, direction) < 1e-6) {
        direction = r;
    }
    let lod = roughness * 3.0;
    (*acc).specular += probe_sample(u32(probe.position.w), normalize(direction), lod) * weight;
    (*acc).diffuse += probe_sample(u32(probe.position.w), normal, 3.5) * weight;
    (*acc).weight += weight;
}

