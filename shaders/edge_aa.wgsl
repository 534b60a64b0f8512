// edge_aa.wgsl — edge anti-aliasing of a one-sample frame after the fact, in linear HDR: FXAA's
// search (Lottes, "FXAA", NVIDIA 2009; the 3.11 "quality" variant) with luma taken as log2 of
// the luminance, so that its thresholds are ratios (stops) and the same at any exposure.
// docs/antialiasing.md, "Edge filtering after the fact". CPU twin: src/render/edge_aa.rs.
//
// At a pixel whose 4-neighbourhood spans at least EDGE_AA_STOPS:
// 1. the edge runs along x or y, whichever the second differences of the 3×3 luma say;
// 2. its far side is the neighbour across it with the steeper luma step;
// 3. the edge is followed both ways, on the half-pixel line between the two rows, until the
//    luma there leaves the edge's mean by a quarter of the step: its two ends;
// 4. a staircase edge crosses the pixel's column at the distance to the nearer end over the
//    edge's length; the pixel is mixed with its far neighbour by what the step covers of it,
//    0.5 − nearer / length — the coverage of a straight edge through the ends — or by the
//    sub-pixel term (a lone bright or dark pixel), whichever is larger.
// The mean is in linear radiance, as a box filter's coverage weights are (docs/antialiasing.md).

@group(0) @binding(0) var src: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(fullscreen_triangle(i), 0.0, 1.0);
}

// the search's steps along the edge, in pixels: one at first, longer once the edge is long
fn edge_aa_step(i: u32) -> i32 {
    return select(select(select(8, 4, i < 10u), 2, i < 8u), 1, i < 5u);
}

// the frame's last texel, set when the pipeline is built (no size query a texel)
override LAST_X: i32 = 0;
override LAST_Y: i32 = 0;

fn aa_texel(p: vec2<i32>) -> vec3<f32> {
    return textureLoad(src, clamp(p, vec2<i32>(0), vec2<i32>(LAST_X, LAST_Y)), 0).rgb;
}

// log2 of the luminance, piecewise linear between powers of two (the float's exponent and
// mantissa read as one number; at most 0.086 off log2): the same bits on the GPU and in the CPU
// twin, where two log2 implementations may differ in the last place and flip a threshold
fn aa_luma(c: vec3<f32>) -> f32 {
    let l = max(luminance(c), 0.0) + EDGE_AA_FLOOR;
    return f32(bitcast<u32>(l)) / 8388608.0 - 127.0;
}

fn aa_luma_at(p: vec2<i32>) -> f32 {
    return aa_luma(aa_texel(p));
}

@fragment
fn fs_edge_aa(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let p = vec2<i32>(pos.xy);
    let c = aa_texel(p);
    let l_c = aa_luma(c);
    let l_n = aa_luma_at(p + vec2<i32>(0, -1));
    let l_s = aa_luma_at(p + vec2<i32>(0, 1));
    let l_w = aa_luma_at(p + vec2<i32>(-1, 0));
    let l_e = aa_luma_at(p + vec2<i32>(1, 0));
    let l_max = max(l_c, max(max(l_n, l_s), max(l_w, l_e)));
    let l_min = min(l_c, min(min(l_n, l_s), min(l_w, l_e)));
    let range = l_max - l_min;
    if (range < EDGE_AA_STOPS) {
        return vec4<f32>(c, 1.0);
    }
    let l_nw = aa_luma_at(p + vec2<i32>(-1, -1));
    let l_ne = aa_luma_at(p + vec2<i32>(1, -1));
    let l_sw = aa_luma_at(p + vec2<i32>(-1, 1));
    let l_se = aa_luma_at(p + vec2<i32>(1, 1));

    // the sub-pixel term: how far the pixel stands out of its 3×3 low-pass
    let avg = (2.0 * (l_n + l_s + l_w + l_e) + (l_nw + l_ne + l_sw + l_se)) / 12.0;
    let sub = smoothstep(0.0, 1.0, clamp(abs(avg - l_c) / range, 0.0, 1.0));
    let sub_blend = sub * sub * EDGE_AA_SUBPIX;

    // 1. the edge's direction: an edge running along x changes the luma along y
    let along_x = abs(l_nw - 2.0 * l_w + l_sw) + 2.0 * abs(l_n - 2.0 * l_c + l_s) + abs(l_ne - 2.0 * l_e + l_se);
    let along_y = abs(l_nw - 2.0 * l_n + l_ne) + 2.0 * abs(l_w - 2.0 * l_c + l_e) + abs(l_sw - 2.0 * l_s + l_se);
    let horizontal = along_x >= along_y;
    // 2. the far side: the neighbour across the edge with the steeper step
    let l_1 = select(l_w, l_n, horizontal);
    let l_2 = select(l_e, l_s, horizontal);
    let g_1 = abs(l_1 - l_c);
    let g_2 = abs(l_2 - l_c);
    let first = g_1 >= g_2;
    let across = select(vec2<i32>(1, 0), vec2<i32>(0, 1), horizontal) * select(1, -1, first);
    let along = select(vec2<i32>(0, 1), vec2<i32>(1, 0), horizontal);
    let l_far = select(l_2, l_1, first);
    let threshold = 0.25 * max(g_1, g_2);
    let l_edge = 0.5 * (l_c + l_far);

    // 3. the ends: on the line between the pixel's row and the far row
    var d_neg = 0;
    var d_pos = 0;
    var e_neg = 0.0;
    var e_pos = 0.0;
    var done_neg = false;
    var done_pos = false;
    for (var i = 0u; i < EDGE_AA_STEPS; i++) {
        let step = edge_aa_step(i);
        if (!done_neg) {
            d_neg += step;
            let q = p - along * d_neg;
            e_neg = 0.5 * (aa_luma_at(q) + aa_luma_at(q + across)) - l_edge;
            done_neg = abs(e_neg) >= threshold;
        }
        if (!done_pos) {
            d_pos += step;
            let q = p + along * d_pos;
            e_pos = 0.5 * (aa_luma_at(q) + aa_luma_at(q + across)) - l_edge;
            done_pos = abs(e_pos) >= threshold;
        }
        if (done_neg && done_pos) {
            break;
        }
    }

    // 4. the coverage of the step at this pixel
    let nearer_neg = d_neg < d_pos;
    let nearer = f32(min(d_neg, d_pos));
    let length = f32(d_neg + d_pos);
    let e_end = select(e_pos, e_neg, nearer_neg);
    // only the end where the edge's luma crosses over to the pixel's side bounds its step
    let centre_below = l_c < l_edge;
    let crosses = (e_end < 0.0) != centre_below;
    let edge_blend = select(0.0, 0.5 - nearer / length, crosses);
    let far = aa_texel(p + across);
    // a non-finite pixel is neither mixed in nor mixed, nor does its luma (NaN) mix its
    // neighbours: the post chain's firewall, which counts them, sees the frame's own
    let blend = max(edge_blend, sub_blend);
    let w = select(0.0, blend, is_finite3(c) && is_finite3(far) && abs(blend) <= 1.0);
    // (mix(c, far, 0) is NaN for an infinite `far`)
    return vec4<f32>(select(mix(c, far, w), c, w == 0.0), 1.0);
}
