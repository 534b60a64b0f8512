// mask_light.wgsl — mip 0 of a radiance cube with the dominant light's cone set to zero: what the
// glossy and GGX prefilters convolve (src/ibl/masked.rs). The light reaches reflections through
// the forward pass's own light terms instead (forward.wgsl `light_lobe`, `pbr_light`).

@group(0) @binding(0) var unmasked: texture_2d_array<f32>;
@group(0) @binding(1) var masked: texture_storage_2d_array<CUBE_FORMAT, write>;
@group(0) @binding(2) var<uniform> cone: vec4<f32>;   // direction, cos of the half-angle (sh_project's)

@compute @workgroup_size(8, 8, 1)
fn mask_light(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(masked);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let d = normalize(cube_dir(id.z, (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size)));
    var l = textureLoad(unmasked, vec2<u32>(id.xy), id.z, 0);
    if (dot(d, cone.xyz) > cone.w) { l = vec4<f32>(0.0, 0.0, 0.0, 1.0); }
    textureStore(masked, vec2<u32>(id.xy), id.z, l);
}
