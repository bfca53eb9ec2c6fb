// sinkbench's one pipeline: flat Lambert shading with a directional light and ambient term,
// plus the ground-truth target (object id, camera-frame depth in metres as f32 bits).
// Vertices carry positions only: each triangle's normal comes from the screen-space
// derivatives of its world position, so meshes share corners between faces.

struct Draw {
    view_proj: mat4x4<f32>,
    light_view_proj: mat4x4<f32>, // world to the shadow map's clip space
    model: mat4x4<f32>,
    colour: vec4<f32>,
    light_dir: vec4<f32>,   // xyz: direction the light travels, w: intensity
    camera_pos: vec4<f32>,  // xyz: camera centre, w: ambient
    camera_fwd: vec4<f32>,  // xyz: optical axis (unit)
    id: vec4<u32>,          // x: segmentation id, y: 1 when the shadow map holds shadows
};

@group(0) @binding(0) var<uniform> d: Draw;
@group(1) @binding(0) var shadow_map: texture_depth_2d;
@group(1) @binding(1) var shadow_sampler: sampler_comparison;
// The mesh's surface texture (a white texel for untextured meshes), times the draw's colour.
@group(2) @binding(0) var surface: texture_2d<f32>;
@group(2) @binding(1) var surface_sampler: sampler;

// Depth offset (in the light's 0..1 depth, 4 m deep) below which a surface does not shadow
// itself: about 2 mm.
const SHADOW_BIAS: f32 = 0.0005;

// The shadow pass: depth only, from the light.
@vertex
fn vs_shadow(@location(0) pos: vec3<f32>) -> @builtin(position) vec4<f32> {
    return d.light_view_proj * d.model * vec4<f32>(pos, 1.0);
}

// Shadow map texel (512 texels across), in the map's 0..1 coordinates.
const SHADOW_TEXEL: f32 = 1.0 / 512.0;
// About one and a half texels of the map (1.1 m across) in metres.
const SHADOW_NORMAL_OFFSET: f32 = 0.003;

// 1 where the light reaches `world`, 0 in shadow, and in between across a soft edge:
// percentage-closer filtering of four depth comparisons on a grid turned by a per-pixel
// angle, 1.5 texels out, so a shadow's edge is a penumbra about three texels (a centimetre)
// wide rather than the map's stair-steps.
fn light_reaching(world: vec3<f32>, normal: vec3<f32>, pixel: vec2<f32>) -> f32 {
    if d.id.y == 0u {
        return 1.0;
    }
    // Looked up from a point pushed off the surface along its normal by about the filter's
    // reach, so the spread lookups do not find the surface itself (shadow acne).
    let l = d.light_view_proj * vec4<f32>(world + normal * SHADOW_NORMAL_OFFSET, 1.0);
    let uv = vec2<f32>(l.x * 0.5 + 0.5, 0.5 - l.y * 0.5);
    let inside = all(uv >= vec2<f32>(0.0)) && all(uv <= vec2<f32>(1.0)) && l.z <= 1.0;
    if !inside {
        return 1.0;
    }
    // Interleaved gradient noise: a fixed angle per pixel, so frames are deterministic.
    let a = 6.2831853 * fract(52.982918 * fract(dot(pixel, vec2<f32>(0.06711056, 0.00583715))));
    let r = 1.5 * SHADOW_TEXEL;
    let u = vec2<f32>(cos(a), sin(a)) * r;
    let v = vec2<f32>(-u.y, u.x);
    let z = l.z - SHADOW_BIAS;
    let lit = textureSampleCompareLevel(shadow_map, shadow_sampler, uv + u, z)
        + textureSampleCompareLevel(shadow_map, shadow_sampler, uv - u, z)
        + textureSampleCompareLevel(shadow_map, shadow_sampler, uv + v, z)
        + textureSampleCompareLevel(shadow_map, shadow_sampler, uv - v, z);
    return 0.25 * lit;
}

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_main(@location(0) pos: vec3<f32>) -> VsOut {
    var o: VsOut;
    let w = d.model * vec4<f32>(pos, 1.0);
    o.world = w.xyz;
    o.clip = d.view_proj * w;
    return o;
}

struct VsOutTextured {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) uv: vec2<f32>,
};

@vertex
fn vs_textured(@location(0) pos: vec3<f32>, @location(1) uv: vec2<f32>) -> VsOutTextured {
    var o: VsOutTextured;
    let w = d.model * vec4<f32>(pos, 1.0);
    o.world = w.xyz;
    o.clip = d.view_proj * w;
    o.uv = uv;
    return o;
}

struct FsOut {
    @location(0) colour: vec4<f32>,
    // x: segmentation id; y: depth as f32 bits (float targets are not renderable on every
    // GL adapter).
    @location(1) truth: vec2<u32>,
};

// Flat Lambert shading of a surface of colour `albedo` at `world` (seen at `pixel`), and its
// ground truth.
fn shade(world: vec3<f32>, pixel: vec2<f32>, albedo: vec3<f32>) -> FsOut {
    var o: FsOut;
    let face = cross(dpdx(world), dpdy(world));
    let n = select(vec3<f32>(0.0, 0.0, 1.0), normalize(face), dot(face, face) > 0.0);
    // Two-sided: flip normals that face away from the camera.
    let to_cam = normalize(d.camera_pos.xyz - world);
    let nn = select(-n, n, dot(n, to_cam) >= 0.0);
    let facing = max(dot(nn, -normalize(d.light_dir.xyz)), 0.0);
    // Faces turned away from the light are dark whatever the map says: no lookups there.
    var reach = 0.0;
    if facing > 0.0 {
        reach = light_reaching(world, nn, pixel);
    }
    let diffuse = facing * d.light_dir.w * reach;
    let light = d.camera_pos.w + diffuse;
    o.colour = vec4<f32>(clamp(albedo * light, vec3<f32>(0.0), vec3<f32>(1.0)), 1.0);
    o.truth = vec2<u32>(d.id.x, bitcast<u32>(dot(world - d.camera_pos.xyz, d.camera_fwd.xyz)));
    return o;
}

@fragment
fn fs_main(i: VsOut) -> FsOut {
    return shade(i.world, i.clip.xy, d.colour.rgb);
}

// Scene textures (counter, wall) tile the face's plane every this many metres, projected
// along the axis the face looks down (geometry.rs's PLANAR_TILE).
const PLANAR_TILE: f32 = 0.25;

@fragment
fn fs_planar(i: VsOut) -> FsOut {
    let a = abs(cross(dpdx(i.world), dpdy(i.world)));
    let across = select(i.world.xy, i.world.xz, a.y >= a.z);
    let uv = select(across, i.world.yz, a.x >= a.y && a.x >= a.z);
    let texel = textureSampleLevel(surface, surface_sampler, uv / PLANAR_TILE, 0.0).rgb;
    return shade(i.world, i.clip.xy, d.colour.rgb * texel);
}

@fragment
fn fs_textured(i: VsOutTextured) -> FsOut {
    let texel = textureSampleLevel(surface, surface_sampler, i.uv, 0.0).rgb;
    return shade(i.world, i.clip.xy, d.colour.rgb * texel);
}

// The truth alone (no colour target), for frames nobody looks at: the same values as
// `shade`'s truth.
@fragment
fn fs_truth(i: VsOut) -> @location(0) vec2<u32> {
    return vec2<u32>(d.id.x, bitcast<u32>(dot(i.world - d.camera_pos.xyz, d.camera_fwd.xyz)));
}
