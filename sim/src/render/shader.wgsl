// sinkbench's one pipeline: Lambert shading with a directional light and ambient term, plus
// the two ground-truth targets (object id, camera-frame depth in metres).

struct Draw {
    view_proj: mat4x4<f32>,
    model: mat4x4<f32>,
    colour: vec4<f32>,
    light_dir: vec4<f32>,   // xyz: direction the light travels, w: intensity
    camera_pos: vec4<f32>,  // xyz: camera centre, w: ambient
    camera_fwd: vec4<f32>,  // xyz: optical axis (unit)
    id: vec4<u32>,
};

@group(0) @binding(0) var<uniform> d: Draw;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) world: vec3<f32>,
};

@vertex
fn vs_main(@location(0) pos: vec3<f32>, @location(1) normal: vec3<f32>) -> VsOut {
    var o: VsOut;
    let w = d.model * vec4<f32>(pos, 1.0);
    o.world = w.xyz;
    o.clip = d.view_proj * w;
    o.normal = normalize((d.model * vec4<f32>(normal, 0.0)).xyz);
    return o;
}

struct FsOut {
    @location(0) colour: vec4<f32>,
    @location(1) id: u32,
    @location(2) depth: u32, // f32 bits: R32Float is not renderable on every GL adapter
};

@fragment
fn fs_main(i: VsOut) -> FsOut {
    var o: FsOut;
    let n = normalize(i.normal);
    // Two-sided: flip normals that face away from the camera.
    let to_cam = normalize(d.camera_pos.xyz - i.world);
    let nn = select(-n, n, dot(n, to_cam) >= 0.0);
    let diffuse = max(dot(nn, -normalize(d.light_dir.xyz)), 0.0) * d.light_dir.w;
    let shade = d.camera_pos.w + diffuse;
    o.colour = vec4<f32>(clamp(d.colour.rgb * shade, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    o.id = d.id.x;
    o.depth = bitcast<u32>(dot(i.world - d.camera_pos.xyz, d.camera_fwd.xyz));
    return o;
}
