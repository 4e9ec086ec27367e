// The cube-face addressing every cube map here shares: the probes' cube-map array (probe_capture
// renders it, probes.wgsl reads it) and the point lights' six shadow tiles (shadows.wgsl). No
// bindings.

// Face frames of the cube maps (probe_capture renders face f looking along CUBE_FORWARD[f] with CUBE_UP[f]).
fn cube_face_sample_coords(d: vec3<f32>) -> vec3<f32> {
    let a = abs(d);
    var face = 0u;
    var forward = vec3<f32>(1.0, 0.0, 0.0);
    var up = vec3<f32>(0.0, 1.0, 0.0);
    if (a.x >= a.y && a.x >= a.z) {
        face = select(1u, 0u, d.x > 0.0);
        forward = vec3<f32>(sign(d.x), 0.0, 0.0);
    } else if (a.y >= a.z) {
        face = select(3u, 2u, d.y > 0.0);
        forward = vec3<f32>(0.0, sign(d.y), 0.0);
        up = vec3<f32>(0.0, 0.0, -sign(d.y));
    } else {
        face = select(5u, 4u, d.z > 0.0);
        forward = vec3<f32>(0.0, 0.0, sign(d.z));
    }
    let right = normalize(cross(forward, up));
    let depth = dot(d, forward);
    let ndc = vec2<f32>(dot(d, right), dot(d, up)) / depth;
    return vec3<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5, f32(face));
}

// The inverse of cube_face_sample_coords: the direction through uv (0..1, v down) of face `face`.
fn cube_face_direction(face: u32, uv: vec2<f32>) -> vec3<f32> {
    var forward = vec3<f32>(1.0, 0.0, 0.0);
    var up = vec3<f32>(0.0, 1.0, 0.0);
    switch face {
        case 0u: { forward = vec3<f32>(1.0, 0.0, 0.0); }
        case 1u: { forward = vec3<f32>(-1.0, 0.0, 0.0); }
        case 2u: { forward = vec3<f32>(0.0, 1.0, 0.0); up = vec3<f32>(0.0, 0.0, -1.0); }
        case 3u: { forward = vec3<f32>(0.0, -1.0, 0.0); up = vec3<f32>(0.0, 0.0, 1.0); }
        case 4u: { forward = vec3<f32>(0.0, 0.0, 1.0); }
        default: { forward = vec3<f32>(0.0, 0.0, -1.0); }
    }
    let right = normalize(cross(forward, up));
    let ndc = vec2<f32>(uv.x * 2.0 - 1.0, 1.0 - uv.y * 2.0);
    return normalize(forward + right * ndc.x + up * ndc.y);
}
