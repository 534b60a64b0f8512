//! glTF surfaces (docs/pbr.md, "Textures"): each feature on a quad written here — its radiance
//! under `KHR_materials_unlit` is the decoded texture times the factors, so each test reads
//! what the shader made of the file exactly — and on the Khronos feature tests the repository
//! ships (assets/models, credited in assets/CREDITS.md).

mod common;
use common::*;
use glam::Vec3;

/// sRGB code value → linear (the base colour and emissive textures are sRGB-encoded).
fn srgb_to_linear(c: u8) -> f32 {
    let c = c as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// A PNG of `w` × `h` RGBA texels, as a data URI.
fn png_uri(w: u32, h: u32, texel: impl Fn(u32, u32) -> [u8; 4]) -> String {
    let img = image::RgbaImage::from_fn(w, h, |x, y| image::Rgba(texel(x, y)));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    format!("data:image/png;base64,{}", base64::encode(out.into_inner()))
}

/// A unit quad [−1, 1]² in the z = 0 plane facing +z, TEXCOORD_0 = ((x + 1)/2, (1 − y)/2) (the
/// image's top-left at the top-left), TEXCOORD_1 = 1 − TEXCOORD_0, optional COLOR_0, and one
/// material (`material`: its JSON) reading `images` (data URIs) through `samplers`.
fn quad(material: &str, images: &[String], color: Option<[f32; 4]>, extensions: &[&str]) -> String {
    let pos: [[f32; 3]; 4] = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let mut bytes: Vec<u8> = Vec::new();
    let mut put = |v: &[f32]| v.iter().for_each(|x| bytes.extend_from_slice(&x.to_le_bytes()));
    for p in &pos {
        put(p);
    }
    for _ in &pos {
        put(&[0.0, 0.0, 1.0]);
    }
    for p in &pos {
        put(&[(p[0] + 1.0) / 2.0, (1.0 - p[1]) / 2.0]);
    }
    for p in &pos {
        put(&[1.0 - (p[0] + 1.0) / 2.0, 1.0 - (1.0 - p[1]) / 2.0]);
    }
    if let Some(c) = color {
        for _ in &pos {
            put(&c);
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    let n = bytes.len();
    let color_view = if color.is_some() { r#",{"buffer":0,"byteOffset":160,"byteLength":64}"# } else { "" };
    let index_offset = if color.is_some() { 224 } else { 160 };
    let color_accessor =
        if color.is_some() { r#",{"bufferView":4,"componentType":5126,"count":4,"type":"VEC4"}"# } else { "" };
    let color_attr = if color.is_some() { r#","COLOR_0":4"# } else { "" };
    let index_view = if color.is_some() { 5 } else { 4 };
    let index_accessor = index_view;
    let images: Vec<String> = images.iter().map(|u| format!(r#"{{"uri":"{u}"}}"#)).collect();
    let textures: Vec<String> = (0..images.len()).map(|i| format!(r#"{{"source":{i},"sampler":0}}"#)).collect();
    let ext: Vec<String> = extensions.iter().map(|e| format!("\"{e}\"")).collect();
    format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":[{ext}],"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2,"TEXCOORD_1":3{color_attr}}},"indices":{index_accessor},"material":0}}]}}],
        "materials":[{material}],
        "samplers":[{{"magFilter":9728,"minFilter":9728,"wrapS":33071,"wrapT":33071}}],
        "images":[{images}],"textures":[{textures}],
        "buffers":[{{"byteLength":{n},"uri":"data:application/octet-stream;base64,{data}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":48}},{{"buffer":0,"byteOffset":48,"byteLength":48}},{{"buffer":0,"byteOffset":96,"byteLength":32}},{{"buffer":0,"byteOffset":128,"byteLength":32}}{color_view},
            {{"buffer":0,"byteOffset":{index_offset},"byteLength":12}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":4,"type":"VEC3","min":[-1,-1,0],"max":[1,1,0]}},
            {{"bufferView":1,"componentType":5126,"count":4,"type":"VEC3"}},{{"bufferView":2,"componentType":5126,"count":4,"type":"VEC2"}},
            {{"bufferView":3,"componentType":5126,"count":4,"type":"VEC2"}}{color_accessor},
            {{"bufferView":{index_view},"componentType":5123,"count":6,"type":"SCALAR"}}]}}"#,
        ext = ext.join(","),
        images = images.join(","),
        textures = textures.join(","),
        data = base64::encode(&bytes),
    )
}

/// The quad seen straight on from +z (or from −z: `behind`), 64 × 64, filling the middle half.
fn render_quad(name: &str, gltf: &str, probe: &str, extra: &str, behind: bool) -> ibl::session::Frame {
    let dir = temp_dir(name);
    std::fs::write(dir.join("quad.gltf"), gltf).unwrap();
    let z = if behind { -4.0 } else { 4.0 };
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, {z:?}]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 53.13\nwidth = 64\nheight = 64\n\
         [probe]\n{probe}\n[render]\nmsaa = 1\nbackground = false\nocclusion = \"none\"\n[post]\nbloom = false\n{extra}\n\
         [[objects]]\nshape = \"gltf\"\npath = \"quad.gltf\"\ncapture = false\n"
    );
    std::fs::write(dir.join("scene.toml"), toml).unwrap();
    render(&gpu(), &dir.join("scene.toml")).1
}

fn px(frame: &ibl::session::Frame, x: u32, y: u32) -> Vec3 {
    rgb(frame.rgba[(y * frame.width + x) as usize])
}

const UNLIT: &str = r#""extensions":{"KHR_materials_unlit":{}}"#;

/// The four quadrants of a 2 × 2 texture, nearest-sampled, at the quad's four quarters.
const QUAD_TEXELS: [[u8; 4]; 4] = [[200, 40, 10, 255], [20, 180, 60, 255], [30, 70, 220, 255], [250, 250, 100, 255]];
fn quadrant_texel(x: u32, y: u32) -> [u8; 4] {
    QUAD_TEXELS[(2 * y + x) as usize]
}

/// Pixel centres in the quad's top-left, top-right, bottom-left and bottom-right quarters (the
/// quad spans pixels 16 … 48).
const QUARTERS: [(u32, u32); 4] = [(24, 24), (40, 24), (24, 40), (40, 40)];

fn assert_quadrants(frame: &ibl::session::Frame, want: impl Fn(usize) -> Vec3, what: &str) {
    for (k, &(x, y)) in QUARTERS.iter().enumerate() {
        let got = px(frame, x, y);
        let w = want(k);
        // 2 % of each channel plus 2 % of the brightest (llvmpipe's sRGB decode of the 8-bit
        // code 30 is 1.8 % below the exact curve; dark channels are off by that much)
        let off = ((got - w).abs() / (w + Vec3::splat(0.02 * w.max_element()))).max_element();
        assert!(off < 0.02, "{what}: quarter {k}: {got} against {w}");
    }
}

#[test]
fn the_base_colour_texture_is_decoded_from_srgb_and_scaled_by_the_factor() {
    let img = png_uri(2, 2, quadrant_texel);
    let mat = format!(
        r#"{{"pbrMetallicRoughness":{{"baseColorFactor":[0.5,1.0,0.25,1.0],"baseColorTexture":{{"index":0}}}},{UNLIT}}}"#
    );
    let frame = render_quad(
        "tex-base",
        &quad(&mat, &[img], None, &["KHR_materials_unlit"]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    let factor = Vec3::new(0.5, 1.0, 0.25);
    assert_quadrants(&frame, |k| factor * Vec3::from_slice(&QUAD_TEXELS[k].map(srgb_to_linear)[..3]), "base colour");
}

#[test]
fn texture_transforms_and_the_second_uv_set_move_the_image() {
    let img = png_uri(2, 2, quadrant_texel);
    let want = |k: usize| Vec3::from_slice(&QUAD_TEXELS[k].map(srgb_to_linear)[..3]);
    // KHR_texture_transform offset (0.5, 0) under a clamp sampler at 2 texels: the left half reads the right column
    let mat = format!(
        r#"{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0,"extensions":{{"KHR_texture_transform":{{"offset":[0.5,0.0]}}}}}}}},{UNLIT}}}"#
    );
    let frame = render_quad(
        "tex-transform",
        &quad(&mat, &[img.clone()], None, &["KHR_materials_unlit", "KHR_texture_transform"]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    assert_quadrants(&frame, |k| want([1, 1, 3, 3][k]), "offset 0.5");
    // TEXCOORD_1 = 1 − TEXCOORD_0: the image turned half a turn
    let mat = format!(r#"{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0,"texCoord":1}}}},{UNLIT}}}"#);
    let frame = render_quad(
        "tex-uv1",
        &quad(&mat, &[img], None, &["KHR_materials_unlit"]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    assert_quadrants(&frame, |k| want(3 - k), "TEXCOORD_1");
}

#[test]
fn vertex_colours_multiply_the_base_colour() {
    let mat = format!(r#"{{"pbrMetallicRoughness":{{"baseColorFactor":[0.5,0.5,1.0,1.0]}},{UNLIT}}}"#);
    let frame = render_quad(
        "tex-color0",
        &quad(&mat, &[], Some([1.0, 0.5, 0.25, 1.0]), &["KHR_materials_unlit"]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    assert_quadrants(&frame, |_| Vec3::new(0.5, 0.25, 0.25), "COLOR_0");
}

#[test]
fn alpha_mask_cuts_and_blend_mixes() {
    // alpha 0 in the left column, 1 in the right; cutoff 0.5: the left half is not drawn
    let img = png_uri(2, 2, |x, _| [255, 255, 255, if x == 0 { 0 } else { 255 }]);
    let mat = format!(r#"{{"alphaMode":"MASK","pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}},{UNLIT}}}"#);
    let frame = render_quad(
        "tex-mask",
        &quad(&mat, &[img], None, &["KHR_materials_unlit"]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    assert_eq!(px(&frame, 24, 24), Vec3::ZERO, "masked out");
    assert!((px(&frame, 40, 24) - Vec3::ONE).abs().max_element() < 0.01);
    // BLEND with alpha 0.25 over nothing: 0.25 of the colour (the empty frame is black)
    let mat =
        format!(r#"{{"alphaMode":"BLEND","pbrMetallicRoughness":{{"baseColorFactor":[1.0,0.5,0.0,0.25]}},{UNLIT}}}"#);
    let frame = render_quad(
        "tex-blend",
        &quad(&mat, &[], None, &["KHR_materials_unlit"]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    assert_quadrants(&frame, |_| Vec3::new(0.25, 0.125, 0.0), "blend");
}

#[test]
fn a_double_sided_surface_is_seen_from_behind_and_a_single_sided_one_is_not() {
    let lit =
        r#"{"pbrMetallicRoughness":{"baseColorFactor":[1.0,1.0,1.0,1.0],"metallicFactor":0.0,"roughnessFactor":1.0}"#;
    let one =
        render_quad("tex-one-sided", &quad(&format!("{lit}}}"), &[], None, &[]), "color = [1.0, 1.0, 1.0]", "", true);
    assert_eq!(px(&one, 32, 32), Vec3::ZERO, "a one-sided quad seen from behind is culled");
    let two = render_quad(
        "tex-two-sided",
        &quad(&format!("{lit},\"doubleSided\":true}}"), &[], None, &[]),
        "color = [1.0, 1.0, 1.0]",
        "",
        true,
    );
    let front =
        render_quad("tex-front", &quad(&format!("{lit}}}"), &[], None, &[]), "color = [1.0, 1.0, 1.0]", "", false);
    // from behind, lit as its front is (the normal flipped towards the viewer)
    let (b, f) = (px(&two, 32, 32), px(&front, 32, 32));
    assert!(f.x > 0.5 && ((b - f).abs() / f).max_element() < 0.01, "back {b}, front {f}");
}

#[test]
fn emission_scales_with_its_strength_and_the_texture() {
    let img = png_uri(2, 2, quadrant_texel);
    let mat = r#"{"pbrMetallicRoughness":{"baseColorFactor":[0.0,0.0,0.0,1.0],"metallicFactor":0.0},
        "emissiveFactor":[1.0,0.5,0.25],"emissiveTexture":{"index":0},
        "extensions":{"KHR_materials_emissive_strength":{"emissiveStrength":4.0}}}"#;
    let frame = render_quad(
        "tex-emissive",
        &quad(mat, &[img], None, &["KHR_materials_emissive_strength"]),
        "color = [0.0, 0.0, 0.0]",
        "",
        false,
    );
    let factor = Vec3::new(4.0, 2.0, 1.0);
    assert_quadrants(&frame, |k| factor * Vec3::from_slice(&QUAD_TEXELS[k].map(srgb_to_linear)[..3]), "emission");
}

#[test]
fn metallic_roughness_and_occlusion_textures_scale_their_factors() {
    // B = 255 metal in the right column, B = 0 dielectric in the left; G = 255 (rough)
    let mr = png_uri(2, 2, |x, _| [0, 255, if x == 1 { 255 } else { 0 }, 255]);
    let base = r#""baseColorFactor":[0.9,0.6,0.3,1.0],"metallicFactor":1.0,"roughnessFactor":1.0"#;
    let mat = format!(r#"{{"pbrMetallicRoughness":{{{base},"metallicRoughnessTexture":{{"index":0}}}}}}"#);
    let frame = render_quad("tex-mr", &quad(&mat, &[mr], None, &[]), "color = [1.0, 1.0, 1.0]", "", false);
    // the factors alone, metal and dielectric, for the same pixels
    let metal = render_quad(
        "tex-mr-metal",
        &quad(&format!(r#"{{"pbrMetallicRoughness":{{{base}}}}}"#), &[], None, &[]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    let dielectric_base = base.replace("\"metallicFactor\":1.0", "\"metallicFactor\":0.0");
    let dielectric = render_quad(
        "tex-mr-dielectric",
        &quad(&format!(r#"{{"pbrMetallicRoughness":{{{dielectric_base}}}}}"#), &[], None, &[]),
        "color = [1.0, 1.0, 1.0]",
        "",
        false,
    );
    for (x, y) in QUARTERS {
        let want = if x > 32 { px(&metal, x, y) } else { px(&dielectric, x, y) };
        let got = px(&frame, x, y);
        assert!(((got - want).abs() / want).max_element() < 0.01, "({x}, {y}): {got} against {want}");
    }
    assert!(
        (px(&metal, 40, 24) - px(&dielectric, 24, 24)).abs().max_element() > 0.05,
        "metal and dielectric look alike"
    );
    // occlusion R = 128 (0.502) at strength 1: the environment's diffuse and specular darken to
    // about half (the specular occlusion of a rough surface facing the viewer follows the AO)
    let occ = png_uri(1, 1, |_, _| [128, 0, 0, 255]);
    let mat =
        format!(r#"{{"pbrMetallicRoughness":{{{dielectric_base}}},"occlusionTexture":{{"index":0,"strength":1.0}}}}"#);
    let shaded = render_quad("tex-occlusion", &quad(&mat, &[occ], None, &[]), "color = [1.0, 1.0, 1.0]", "", false);
    let ratio = px(&shaded, 32, 32) / px(&dielectric, 32, 32);
    assert!(ratio.max_element() < 0.6 && ratio.min_element() > 0.4, "occlusion 0.5 gave {ratio}");
}

#[test]
fn a_normal_map_tilts_the_shading_normal() {
    // a constant tangent-space normal tilted 45° towards +u (+x on the quad), lit by a light
    // from +x: Lambert's n·l goes from 0 (untilted, grazing) to cos 45°
    let t = (0.5 * (1.0 + std::f32::consts::FRAC_1_SQRT_2) * 255.0).round() as u8;
    let z = t;
    let nm = png_uri(1, 1, |_, _| [t, 128, z, 255]);
    let mat = r#"{"pbrMetallicRoughness":{"baseColorFactor":[1.0,1.0,1.0,1.0],"metallicFactor":0.0,"roughnessFactor":1.0},
        "normalTexture":{"index":0}}"#;
    let light = "[[lights]]\nkind = \"directional\"\ndirection = [-1.0, 0.0, -1.0e-3]\ncolor = [1.0, 1.0, 1.0]\n";
    let tilted = render_quad("tex-normal", &quad(mat, &[nm], None, &[]), "color = [0.0, 0.0, 0.0]", light, false);
    let flat = render_quad(
        "tex-flat",
        &quad(
            r#"{"pbrMetallicRoughness":{"baseColorFactor":[1.0,1.0,1.0,1.0],"metallicFactor":0.0,"roughnessFactor":1.0}}"#,
            &[],
            None,
            &[],
        ),
        "color = [0.0, 0.0, 0.0]",
        light,
        false,
    );
    let (a, b) = (luminance(px(&tilted, 32, 32)), luminance(px(&flat, 32, 32)));
    assert!(b < 0.02, "the untilted quad is lit at grazing incidence: {b}");
    assert!(a > 0.3, "the tilted normal faces the light: {a}");
}

#[test]
fn packed_slots_shade_as_the_slots_read_apart() {
    // Four quadrants of different normals, roughness, metallic, occlusion and emission. Read
    // through TEXCOORD_0, the normal map carries metal-rough and the emissive map occlusion
    // (src/render/surfaces.rs `texture_bits`); through TEXCOORD_1 (= 1 − TEXCOORD_0, so the
    // images flipped both ways hold the same texels there) metal-rough and occlusion cannot
    // share a lookup with the other two and are read apart. Both must shade alike.
    let flip = |f: fn(u32, u32) -> [u8; 4]| move |x: u32, y: u32| f(1 - x, 1 - y);
    // unit tangent-space normals (x, y, z ≥ 0), so a packed normal's rebuilt z is the file's
    let normal = |x: u32, y: u32| -> [u8; 4] {
        let n = [[0.5f32, 0.0], [0.0, 0.6], [-0.4, -0.3], [0.2, 0.2]][(2 * y + x) as usize];
        let z = (1.0 - n[0] * n[0] - n[1] * n[1]).sqrt();
        [n[0], n[1], z]
            .map(|c| ((0.5 + 0.5 * c) * 255.0).round() as u8)
            .into_iter()
            .chain([255])
            .collect::<Vec<_>>()
            .try_into()
            .unwrap()
    };
    fn mr(x: u32, y: u32) -> [u8; 4] {
        [[90, 40, 0, 255], [160, 120, 255, 255], [220, 200, 80, 255], [40, 255, 255, 255]][(2 * y + x) as usize]
    }
    fn occ(x: u32, y: u32) -> [u8; 4] {
        [[255, 0, 0, 255], [100, 0, 0, 255], [180, 0, 0, 255], [60, 0, 0, 255]][(2 * y + x) as usize]
    }
    fn orm(x: u32, y: u32) -> [u8; 4] {
        [occ(x, y)[0], mr(x, y)[1], mr(x, y)[2], 255]
    }
    let images = [png_uri(2, 2, normal), png_uri(2, 2, mr), png_uri(2, 2, occ), png_uri(2, 2, quadrant_texel)];
    let flipped =
        [png_uri(2, 2, normal), png_uri(2, 2, flip(mr)), png_uri(2, 2, flip(occ)), png_uri(2, 2, quadrant_texel)];
    let material = |set: u32| {
        format!(
            r#"{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.7,0.6,1.0],"metallicRoughnessTexture":{{"index":1,"texCoord":{set}}}}},
            "normalTexture":{{"index":0}},"occlusionTexture":{{"index":2,"texCoord":{set}}},
            "emissiveTexture":{{"index":3}},"emissiveFactor":[0.2,0.2,0.2]}}"#
        )
    };
    let light = "[[lights]]\nkind = \"directional\"\ndirection = [-0.6, -0.3, -1.0]\ncolor = [2.0, 2.0, 2.0]\n";
    let probe = "color = [0.5, 0.6, 0.7]";
    let packed = render_quad("tex-packed", &quad(&material(0), &images, None, &[]), probe, light, false);
    let apart = render_quad("tex-apart", &quad(&material(1), &flipped, None, &[]), probe, light, false);
    // ORM: one image for metal-rough (G, B) and occlusion (R), read once, against two copies
    let orm_material = |occlusion: u32, set: u32| {
        format!(
            r#"{{"pbrMetallicRoughness":{{"baseColorFactor":[0.8,0.7,0.6,1.0],"metallicRoughnessTexture":{{"index":0}}}},
            "occlusionTexture":{{"index":{occlusion},"texCoord":{set}}}}}"#
        )
    };
    let one = render_quad("tex-orm", &quad(&orm_material(0, 0), &[png_uri(2, 2, orm)], None, &[]), probe, light, false);
    let two = render_quad(
        "tex-orm-apart",
        &quad(&orm_material(1, 1), &[png_uri(2, 2, orm), png_uri(2, 2, flip(orm))], None, &[]),
        probe,
        light,
        false,
    );
    for (what, a, b) in [("normal + metal-rough, emissive + occlusion", &packed, &apart), ("ORM", &one, &two)] {
        let mut spread = 0.0f32;
        for (x, y) in QUARTERS {
            let (p, q) = (px(a, x, y), px(b, x, y));
            assert!(
                ((p - q).abs() / q.max(Vec3::splat(0.02))).max_element() < 0.01,
                "{what} ({x}, {y}): {p} against {q}"
            );
            spread = spread.max((luminance(p) - luminance(px(a, 24, 24))).abs());
        }
        assert!(spread > 0.05, "{what}: the quadrants shade alike, so the test sees nothing");
    }
}

/// The Khronos TextureCoordinateTest: each labelled square in the quadrant its label names
/// (yellow top left, orange top right, blue bottom left, green bottom right), as the sample
/// viewer's screenshot shows.
#[test]
fn texture_coordinate_test_quadrants() {
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, 6.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 240\nheight = 240\n\
         [probe]\ncolor = [0.8, 0.8, 0.8]\n[render]\nbackground = false\n[post]\nbloom = false\n\
         [[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
        asset("models/TextureCoordinateTest.glb").display()
    );
    let (_, frame) = render_toml(&gpu(), "khronos-texcoord", &toml);
    let hue = |c: Vec3| {
        if c.z > c.x && c.z > c.y {
            "blue"
        } else if c.y > 2.0 * c.x {
            "green"
        } else if c.y > 0.6 * c.x {
            "yellow"
        } else {
            "orange"
        }
    };
    for ((x, y), want) in [((80, 70), "yellow"), ((160, 70), "orange"), ((80, 160), "blue"), ((160, 160), "green")] {
        let c = px(&frame, x, y);
        assert_eq!(hue(c), want, "({x}, {y}) is {c}");
    }
}

/// The Khronos UnlitTest: every pixel of each object is its base colour (#FF7F00 and #007FFF
/// in sRGB), with no shading at all.
#[test]
fn unlit_test_objects_are_flat_colours() {
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, 6.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 240\nheight = 240\n\
         [probe]\npath = \"{}\"\n[render]\nbackground = false\n[post]\nbloom = false\n\
         [[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
        asset("probes/pisa.hdr").display(),
        asset("models/UnlitTest.glb").display()
    );
    let path = write_scene("khronos-unlit", &toml);
    let warnings = ibl::session::Prepared::load(&path, None).unwrap().warnings;
    assert!(warnings.iter().all(|w| !w.contains("KHR_materials_unlit")), "{warnings:?}");
    let (_, frame) = render(&gpu(), &path);
    let orange = Vec3::new(1.0, srgb_to_linear(0x7f), 0.0);
    let blue = Vec3::new(0.0, srgb_to_linear(0x7f), 1.0);
    let mut counts = [0, 0];
    for p in frame.rgba.iter().map(|&p| rgb(p)).filter(|c| c.max_element() > 0.0) {
        if (p - orange).abs().max_element() < 0.01 {
            counts[0] += 1;
        } else if (p - blue).abs().max_element() < 0.01 {
            counts[1] += 1;
        }
    }
    assert!(counts[0] > 2000 && counts[1] > 2000, "{counts:?} pixels of exactly the two colours");
}

/// TwoSidedPlane seen from below: its wood shows (the back face is drawn, lit through the
/// flipped normal); images referenced by relative URIs load beside the .gltf.
#[test]
fn two_sided_plane_from_below() {
    let toml = format!(
        "[camera]\nposition = [0.0, -3.0, 0.5]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 120\nheight = 120\n\
         [probe]\ncolor = [0.8, 0.8, 0.8]\n[render]\nbackground = false\n\
         [[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
        asset("models/TwoSidedPlane/TwoSidedPlane.gltf").display()
    );
    let (_, frame) = render_toml(&gpu(), "khronos-two-sided", &toml);
    let c = px(&frame, 60, 60);
    assert!(c.x > 0.05 && c.x > 1.5 * c.z, "the centre is {c}: no wood");
}

/// Bad textures are one-line errors naming the file and what is wrong, never a panic.
#[test]
fn bad_textures_are_named() {
    let load = |name: &str, gltf: &str| {
        let dir = temp_dir(name);
        std::fs::write(dir.join("quad.gltf"), gltf).unwrap();
        let toml =
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 8\nheight = 8\n[probe]\ncolor = [1.0, 1.0, 1.0]\n\
                    [[objects]]\nshape = \"gltf\"\npath = \"quad.gltf\"\n";
        std::fs::write(dir.join("scene.toml"), toml).unwrap();
        match ibl::session::Prepared::load(&dir.join("scene.toml"), None) {
            Ok(_) => panic!("{name}: loaded"),
            Err(e) => {
                let e = e.to_string();
                assert_eq!(e.lines().count(), 1, "{name}: {e}");
                assert!(e.contains("quad.gltf"), "{name}: {e}");
                e
            }
        }
    };
    let base = |tex: &str| format!(r#"{{"pbrMetallicRoughness":{{"baseColorTexture":{tex}}}}}"#);
    // a truncated PNG
    let png = png_uri(4, 4, |x, y| quadrant_texel(x % 2, y % 2));
    let bytes = base64::decode(png.split_once(",").unwrap().1).unwrap();
    let cut = format!("data:image/png;base64,{}", base64::encode(&bytes[..bytes.len() / 2]));
    let e = load("bad-png", &quad(&base(r#"{"index":0}"#), &[cut], None, &[]));
    assert!(e.contains("image 0") && e.contains("cannot decode"), "{e}");
    // an image file that is not there
    let e = load("missing-png", &quad(&base(r#"{"index":0}"#), &["nowhere.png".into()], None, &[]));
    assert!(e.contains("nowhere.png"), "{e}");
    // not an image at all (KTX2's magic, base64)
    let ktx2 = format!(
        "data:image/ktx2;base64,{}",
        base64::encode([0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, 0x0D, 0x0A, 0x1A, 0x0A])
    );
    let e = load("ktx2", &quad(&base(r#"{"index":0}"#), &[ktx2], None, &[]));
    assert!(e.contains("not a PNG or JPEG"), "{e}");
    // a texture index past the file's textures
    let e = load("bad-index", &quad(&base(r#"{"index":3}"#), &[png.clone()], None, &[]));
    assert!(e.contains("baseColorTexture.index") && e.contains("out of bounds"), "{e}");
    // a texCoord set the mesh does not have
    let e = load("bad-set", &quad(&base(r#"{"index":0,"texCoord":2}"#), &[png], None, &[]));
    assert!(e.contains("TEXCOORD_2"), "{e}");
}

/// glTF factors are held to the ranges glTF 2.0 gives them, as TOML keys are: a non-finite or
/// out-of-range factor is one line naming the file, the material and the key (it used to
/// render with non-finite pixels); a value a rounding over its bound still loads.
#[test]
fn factors_outside_their_ranges_are_named() {
    let load = |name: &str, material: &str| {
        let dir = temp_dir(name);
        std::fs::write(dir.join("quad.gltf"), quad(material, &[], None, &[])).unwrap();
        let toml = "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nwidth = 8\nheight = 8\n\
                    [probe]\ncolor = [1.0, 1.0, 1.0]\n[[objects]]\nshape = \"gltf\"\npath = \"quad.gltf\"\n";
        std::fs::write(dir.join("scene.toml"), toml).unwrap();
        ibl::session::Prepared::load(&dir.join("scene.toml"), None).map(|_| ()).map_err(|e| e.to_string())
    };
    for (material, key) in [
        (r#"{"name":"hot","pbrMetallicRoughness":{"baseColorFactor":[-1e30,1e39,0.5,1]}}"#, "baseColorFactor"),
        (r#"{"name":"hot","pbrMetallicRoughness":{"metallicFactor":2.0}}"#, "metallicFactor"),
        (r#"{"name":"hot","pbrMetallicRoughness":{"roughnessFactor":-0.5}}"#, "roughnessFactor"),
        (r#"{"name":"hot","emissiveFactor":[1.0,1.0,-1.0]}"#, "emissiveFactor"),
        (
            r#"{"name":"hot","extensions":{"KHR_materials_emissive_strength":{"emissiveStrength":-3.0}}}"#,
            "emissiveStrength",
        ),
    ] {
        let e = load(key, material).expect_err(key);
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains("quad.gltf") && e.contains("hot") && e.contains(key), "{e}");
    }
    load("rounding", r#"{"name":"ok","pbrMetallicRoughness":{"baseColorFactor":[1.00001,0.5,0.5,1]}}"#)
        .expect("a rounding over 1 loads");
}

/// KHR_mesh_quantization: the quad with 16-bit integer positions, normalized 8-bit normals and
/// normalized 16-bit texture coordinates renders as the float one does.
#[test]
fn quantized_attributes_read_as_the_floats_they_stand_for() {
    let pos: [[i16; 3]; 4] = [[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]];
    let mut bytes: Vec<u8> = Vec::new();
    for p in &pos {
        p.iter().for_each(|c| bytes.extend_from_slice(&c.to_le_bytes()));
        bytes.extend_from_slice(&[0, 0]); // stride 8
    }
    for _ in &pos {
        bytes.extend_from_slice(&[0, 0, 127, 0]); // (0, 0, 1), stride 4
    }
    for p in &pos {
        let uv = [((p[0] + 1) / 2) as u16 * 65535, ((1 - p[1]) / 2) as u16 * 65535];
        uv.iter().for_each(|c| bytes.extend_from_slice(&c.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bytes.extend_from_slice(&i.to_le_bytes());
    }
    let img = png_uri(2, 2, quadrant_texel);
    let gltf = format!(
        r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["KHR_mesh_quantization","KHR_materials_unlit"],
        "extensionsRequired":["KHR_mesh_quantization"],"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2}},"indices":3,"material":0}}]}}],
        "materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}},{UNLIT}}}],
        "samplers":[{{"magFilter":9728,"minFilter":9728,"wrapS":33071,"wrapT":33071}}],
        "images":[{{"uri":"{img}"}}],"textures":[{{"source":0,"sampler":0}}],
        "buffers":[{{"byteLength":{n},"uri":"data:application/octet-stream;base64,{data}"}}],
        "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":32,"byteStride":8}},{{"buffer":0,"byteOffset":32,"byteLength":16,"byteStride":4}},
            {{"buffer":0,"byteOffset":48,"byteLength":16,"byteStride":4}},{{"buffer":0,"byteOffset":64,"byteLength":12}}],
        "accessors":[{{"bufferView":0,"componentType":5122,"count":4,"type":"VEC3","min":[-1,-1,0],"max":[1,1,0]}},
            {{"bufferView":1,"componentType":5120,"normalized":true,"count":4,"type":"VEC3"}},
            {{"bufferView":2,"componentType":5123,"normalized":true,"count":4,"type":"VEC2"}},
            {{"bufferView":3,"componentType":5123,"count":6,"type":"SCALAR"}}]}}"#,
        n = bytes.len(),
        data = base64::encode(&bytes),
    );
    let frame = render_quad("quantized", &gltf, "color = [1.0, 1.0, 1.0]", "", false);
    assert_quadrants(&frame, |k| Vec3::from_slice(&QUAD_TEXELS[k].map(srgb_to_linear)[..3]), "quantized");
}

/// frame.json `gltf` says what each file gave: TwoSidedPlane's three textures, its one
/// double-sided mesh, its images at their sizes; UnlitTest's extension read, not ignored;
/// and IridescenceSuzanne's ignored extension with the load's warning line.
#[test]
fn the_gltf_report_says_what_each_file_gave() {
    let scene = |model: &str| {
        format!(
            "[camera]\nposition = [0.0, 0.0, 6.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 8\nheight = 8\n\
             [probe]\ncolor = [1.0, 1.0, 1.0]\n[[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
            asset(model).display()
        )
    };
    let report = |name: &str, model: &str| {
        let prepared = ibl::session::Prepared::load(&write_scene(name, &scene(model)), None).unwrap();
        assert_eq!(prepared.gltf.len(), 1);
        serde_json::to_value(&prepared.gltf[0]).unwrap()
    };
    let r = report("report-two-sided", "models/TwoSidedPlane/TwoSidedPlane.gltf");
    assert_eq!(r["textures"]["baseColorTexture"], 1);
    assert_eq!(r["textures"]["normalTexture"], 1);
    assert_eq!(r["textures"]["metallicRoughnessTexture"], 1);
    assert_eq!(r["double_sided"], 1);
    assert_eq!(r["images"].as_array().unwrap().len(), 3);
    assert!(r["images"].as_array().unwrap().iter().all(|i| i["size"] == i["decoded"]), "{r}");
    let r = report("report-unlit", "models/UnlitTest.glb");
    assert_eq!(r["unlit"], 2);
    assert!(r["extensions_read"].as_array().unwrap().iter().any(|e| e == "KHR_materials_unlit"), "{r}");
    assert!(r["extensions_ignored"].as_array().unwrap().is_empty(), "{r}");
    assert!(r["warning"].is_null());
    let r = report("report-suzanne", "models/IridescenceSuzanne.glb");
    assert!(r["extensions_ignored"].as_array().unwrap().iter().any(|e| e == "KHR_materials_iridescence"), "{r}");
    assert!(r["warning"].as_str().unwrap().contains("KHR_materials_iridescence"), "{r}");
}
