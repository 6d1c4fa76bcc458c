#version 330 core
// A still frame or a Beier-Neely morph (Beier and Neely 1992), per instance of batch.vert's draw.
//
// A still frame is one bilinear sample of its crop. A morph is the computation of
// tests/reference_morph.py:morph_anchored, its line pairs as the
// terms of the formulas that do not depend on the point (runtime/renderer.py:line_constants):
// for pair i the six vec4 P, E/|E|^2 (E = Q - P, the in-between line); perp(E)/|E|, Q; frame a's
// P', E'; perp(E'a)/|E'a|, frame b's P'; E'b, perp(E'b)/|E'b|; |E|^p and three zeros. Then
//     u = (X-P).E/|E|^2,  v = (X-P).perp(E)/|E|,  X' = P' + u E' + v perp(E')/|E'|
//     dist = |v| for 0 <= u <= 1, else the distance to P or Q
//     weight = (|E|^p / (a + dist))^b
// and each frame is sampled at X + sum(w (X' - X)) / sum(w), cross-dissolved (1 - t) A + t B in
// premultiplied space; in a mirrored join frame b is sampled at (-x, y).
//
// The first FLAT_PAIRS pairs come as flat inputs from batch.vert; the rest, for morphs with more
// pairs, are read from the line texture here. The kind of instance and the pair count are flat,
// one value for every fragment of a primitive. MORPH_SQUARE: b is 2 (the default) and the power
// is a product. FLOWS: a run with morphs drawn with baked flows (draw_flow). STILLS_ONLY: a run
// without morphs; software GL runs both sides of a branch for
// every fragment (masked), and the morph's side about doubles a still frame's cost there.

#include "bilinear.glsl"

uniform sampler2DArray u_frames;
uniform sampler2D u_lines;

in vec2 v_point;
flat in vec4 v_crops;
flat in ivec4 v_sizes;
flat in ivec4 v_info;
flat in vec4 v_blend;
flat in vec2 v_weights;
#if FLAT_PAIRS > 0
flat in vec4 v_lines[6 * FLAT_PAIRS];
#endif

out vec4 f_color;

float line_weight(float len_p, float dist) {
    float k = len_p / (v_weights.x + dist);
#ifdef MORPH_SQUARE
    return k * k;
#else
    return pow(k, v_weights.y);
#endif
}

// One pair's pull toward both frames, added to the sums.
void add_pair(vec2 X, vec4 c0, vec4 c1, vec4 c2, vec4 c3, vec4 c4, float len_p,
              inout vec2 sum_a, inout vec2 sum_b, inout float sum_w) {
    vec2 Q = c1.zw;
    vec2 R = X - c0.xy;
    float u = dot(R, c0.zw);
    float v = dot(R, c1.xy);
    vec2 Xa = c2.xy + u * c2.zw + v * c3.xy;
    vec2 Xb = c3.zw + u * c4.xy + v * c4.zw;
    float dist = u < 0.0 ? length(R) : (u > 1.0 ? length(X - Q) : abs(v));
    float w = line_weight(len_p, dist);
    sum_a += w * (Xa - X);
    sum_b += w * (Xb - X);
    sum_w += w;
}

#ifdef FLOWS
// A morph drawn with its pair's baked flow (tests/reference_flow_morph.py): at weight t the point X
// samples frame a at X - t F_ab(X) and frame b at X - (1 - t) F_ba(X) (b's x negated in a mirrored
// join), blended (1 - t) A + t B. Its entry in the line texture holds the flow's box (x0, y0, x1,
// y1, feet-relative source pixels) and the first texels of its two grids' tiles in u_flows.
uniform sampler2D u_flows;   // the asset's grids, tiles side by side (runtime/morph_flows_gpu.py)
uniform ivec2 u_flow_grid;   // GW, GH: cells of every grid

// The displacement at X of the grid whose tile starts at `tile`: bilinear between cell centres,
// clamped to the edge cells (reference_flow_morph.py:flow_at).
vec2 flow_at(ivec2 tile, vec4 box, vec2 X) {
    vec2 cells = vec2(u_flow_grid);
    vec2 uv = clamp((X - box.xy) / (box.zw - box.xy) * cells - 0.5, vec2(0.0), cells - 1.0);
    ivec2 i0 = min(ivec2(floor(uv)), u_flow_grid - 2);
    vec2 f = uv - vec2(i0);
    vec2 c00 = texelFetch(u_flows, tile + i0, 0).xy;
    vec2 c10 = texelFetch(u_flows, tile + i0 + ivec2(1, 0), 0).xy;
    vec2 c01 = texelFetch(u_flows, tile + i0 + ivec2(0, 1), 0).xy;
    vec2 c11 = texelFetch(u_flows, tile + i0 + ivec2(1, 1), 0).xy;
    return mix(mix(c00, c10, f.x), mix(c01, c11, f.x), f.y);
}

void draw_flow() {
    ivec2 at = ivec2(6 * (v_info.w % 64), v_info.w / 64);
    vec4 box = texelFetch(u_lines, at, 0);
    vec4 tiles = texelFetch(u_lines, at + ivec2(1, 0), 0);
    float t = v_blend.x;
    float texel = v_blend.z;
    vec2 X = v_point;
    vec2 Sa = X - t * flow_at(ivec2(tiles.xy + 0.5), box, X);
    vec2 Sb = X - (1.0 - t) * flow_at(ivec2(tiles.zw + 0.5), box, X);
    vec4 A = sample_bilinear(u_frames, (Sa - v_crops.xy) / texel, v_sizes.xy, v_info.x);
    vec4 B = sample_bilinear(u_frames, (vec2(v_blend.y * Sb.x, Sb.y) - v_crops.zw) / texel, v_sizes.zw, v_info.y);
    f_color = (1.0 - t) * A + t * B;
}
#endif

void main() {
#ifdef STILLS_ONLY
    f_color = sample_bilinear(u_frames, v_point, v_sizes.xy, v_info.x);
#else
    int count = v_info.z;
    if (count == -1) {
        f_color = sample_bilinear(u_frames, v_point, v_sizes.xy, v_info.x);
        return;
    }
#ifdef FLOWS
    if (count == -2) {
        draw_flow();
        return;
    }
#endif
    vec2 X = v_point;
    vec2 sum_a = vec2(0.0);
    vec2 sum_b = vec2(0.0);
    float sum_w = 0.0;
#if FLAT_PAIRS > 0
    for (int i = 0; i < FLAT_PAIRS; ++i) {
        if (i < count) {
            add_pair(X, v_lines[6 * i], v_lines[6 * i + 1], v_lines[6 * i + 2], v_lines[6 * i + 3],
                     v_lines[6 * i + 4], v_lines[6 * i + 5].x, sum_a, sum_b, sum_w);
        }
    }
#endif
    for (int i = FLAT_PAIRS; i < count; ++i) {
        int g = v_info.w + i;
        ivec2 at = ivec2(6 * (g % 64), g / 64);
        add_pair(X, texelFetch(u_lines, at, 0), texelFetch(u_lines, at + ivec2(1, 0), 0),
                 texelFetch(u_lines, at + ivec2(2, 0), 0), texelFetch(u_lines, at + ivec2(3, 0), 0),
                 texelFetch(u_lines, at + ivec2(4, 0), 0), texelFetch(u_lines, at + ivec2(5, 0), 0).x,
                 sum_a, sum_b, sum_w);
    }
    vec2 Sa = X;
    vec2 Sb = X;
    if (sum_w > 0.0) {
        Sa += sum_a / sum_w;
        Sb += sum_b / sum_w;
    }
    float t = v_blend.x;
    float texel = v_blend.z;
    vec4 A = sample_bilinear(u_frames, (Sa - v_crops.xy) / texel, v_sizes.xy, v_info.x);
    vec4 B = sample_bilinear(u_frames, (vec2(v_blend.y * Sb.x, Sb.y) - v_crops.zw) / texel, v_sizes.zw, v_info.y);
    f_color = (1.0 - t) * A + t * B;
#endif
}
