// cube_mips.wgsl — one mip level of the cube from the level above: a 2x2 box filter per face.
// (Texel solid angles of the four children differ by < 1% away from the face corners; the SH
// projection uses exact solid angles on its own level, so the box filter is enough here.)

@group(0) @binding(0) var src: texture_2d_array<f32>;
@group(0) @binding(1) var dst: texture_storage_2d_array<CUBE_FORMAT, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let src_size = vec2<i32>(textureDimensions(src));
    let base = vec2<i32>(id.xy) * 2;
    var sum = vec4<f32>(0.0);
    for (var j = 0; j < 2; j++) {
        for (var i = 0; i < 2; i++) {
            let p = min(base + vec2<i32>(i, j), src_size - 1);
            sum += textureLoad(src, p, i32(id.z), 0);
        }
    }
    textureStore(dst, vec2<u32>(id.xy), id.z, sum * 0.25);
}
