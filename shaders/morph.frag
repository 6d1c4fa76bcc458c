#version 330 core
// The Beier-Neely feature-line morph (Beier and Neely 1992) between two frames.
//
// The same computation as runtime/morph_reference.py:morph_anchored. All
// lines are relative to each frame's feet point. For this fragment's point X
// and each line pair (PQ: the interpolated line; P'Q': the line in frame a,
// and in frame b):
//     u = (X-P).(Q-P) / |Q-P|^2,  v = (X-P).perp(Q-P) / |Q-P|
//     X' = P' + u (Q'-P') + v perp(Q'-P') / |Q'-P'|
//     dist = |v| for 0 <= u <= 1, else the distance to P or Q
//     weight = (|Q-P|^p / (a + dist))^b
// The weight depends only on X and PQ, so one loop warps toward both frames.
// Frame a is sampled at X + sum(w Da)/sum(w), frame b likewise, and the two
// are cross-dissolved (1 - t) A + t B in premultiplied space. In a mirrored
// join frame b is its mirror image about its feet: its lines are given in
// that image and it is sampled at (-x, y). Both frames are held at one
// detail level: a texel covers `texel` x `texel` crop pixels, so crop
// coordinates are divided by it before sampling.
//
// The renderer draws the end weights (t = 0 or 1) as still frames, so t is
// strictly between them here. (No early-out branch for them: software GL runs
// every branch of a shader for every fragment, masked, and such a branch cost
// two more samples a pixel.)
//
// LINE_COUNT, the number of line pairs, is #defined by the loader: the
// renderer builds one program per line count, because software GL runs a loop
// whose bound is known when the shader is compiled about a fifth faster than
// one bounded by a uniform (bench/render.py's ten morphing sprites), and it
// leaves out the pairs with a line too short to warp along before drawing
// (runtime/morph_reference.py:usable_pairs), so the loop has no test for them.
// LINE_VEC4S sizes the line array (at least 1); MORPH_SQUARE: see line_weight;
// MORPH_ROOT_LENGTH (p = 1/2, the default) takes |E|^p as a square root.
//
// Everything per draw reaches this shader as flat inputs that morph.vert hands
// on from its uniforms: software GL reads a flat input faster than a uniform
// (the ten morphing sprites' draw, measured: about a tenth for these values,
// a third for the lines in the loop). Where the driver has too few inputs for
// the lines (flat_line_limit in runtime/renderer.py), they stay uniforms.

#include "bilinear.glsl"

uniform sampler2DArray u_frames;

// The line pairs. With LINES_FLAT (as many as the driver's inputs hold: flat_line_limit in
// runtime/renderer.py) they are flat inputs, each pair the terms of the formulas above that do
// not depend on X, worked out on the CPU (runtime/renderer.py:line_constants), six vec4 from
// LINE(6 i): the interpolated line's P and E / |E|^2 (E = Q - P); perp(E) / |E| and Q; frame a's
// P' and E'; perp(E') / |E'| and frame b's P'; its E' and perp(E') / |E'|; |E|^p and three zeros.
// Otherwise they are uniforms, three vec4 a pair from LINE(3 i): the interpolated line
// (x0, y0, x1, y1), the same line in frame a, in frame b; every uniform read costs software GL
// more than the arithmetic it would save, so the terms are worked out here.
#ifdef LINES_FLAT
flat in vec4 v_lines[LINE_VEC4S];
#define LINE(k) v_lines[k]
#else
uniform vec4 u_lines[LINE_VEC4S];
#define LINE(k) u_lines[k]
#endif
flat in vec4 v_crops;                  // frames a's and b's crop top-left relative to its feet (ax, ay, bx, by)
flat in ivec4 v_sizes;                 // their crops' width, height in texels (aw, ah, bw, bh)
flat in ivec2 v_layers;                // their texture array layers (a, b)
flat in vec3 v_blend;                  // t in (0, 1) (0 would be all frame a, 1 all frame b);
                                       // crop pixels per texel along a side (2**detail level);
                                       // -1 where frame b is its mirror image about its feet (a mirrored join)
flat in vec3 v_weights;                // the weight parameters a, b, p

in vec2 v_local;

out vec4 f_color;

// (|E|^p / (a + dist))^b, from |E|^p. The loader #defines MORPH_SQUARE where b is 2 (the default),
// so that power is a product: the same weight, fewer instructions per line.
float line_weight(float len_p, float dist) {
    float k = len_p / (v_weights.x + dist);
#ifdef MORPH_SQUARE
    return k * k;
#else
    return pow(k, v_weights.y);
#endif
}

void main() {
    vec2 X = v_local;
    vec2 sum_a = vec2(0.0);
    vec2 sum_b = vec2(0.0);
    float sum_w = 0.0;
    for (int i = 0; i < LINE_COUNT; ++i) {
#ifdef LINES_FLAT
        vec4 c0 = LINE(6 * i);      // P, E / |E|^2
        vec4 c1 = LINE(6 * i + 1);  // perp(E) / |E|, Q
        vec4 c2 = LINE(6 * i + 2);  // frame a: P', E'
        vec4 c3 = LINE(6 * i + 3);  // frame a: perp(E') / |E'|; frame b: P'
        vec4 c4 = LINE(6 * i + 4);  // frame b: E', perp(E') / |E'|
        float len_p = LINE(6 * i + 5).x;
        vec2 Q = c1.zw;
        vec2 R = X - c0.xy;
        float u = dot(R, c0.zw);
        float v = dot(R, c1.xy);
        vec2 Xa = c2.xy + u * c2.zw + v * c3.xy;
        vec2 Xb = c3.zw + u * c4.xy + v * c4.zw;
#else
        vec4 mid = LINE(3 * i);
        vec4 la = LINE(3 * i + 1);
        vec4 lb = LINE(3 * i + 2);
        vec2 E = mid.zw - mid.xy;
        vec2 Ea = la.zw - la.xy;
        vec2 Eb = lb.zw - lb.xy;
        float len = length(E);
#ifdef MORPH_ROOT_LENGTH
        float len_p = sqrt(len);  // p = 1/2, the default
#else
        float len_p = pow(len, v_weights.z);
#endif
        vec2 Q = mid.zw;
        vec2 R = X - mid.xy;
        float u = dot(R, E) / (len * len);
        float v = dot(R, vec2(-E.y, E.x)) / len;
        vec2 Xa = la.xy + u * Ea + v * vec2(-Ea.y, Ea.x) / length(Ea);
        vec2 Xb = lb.xy + u * Eb + v * vec2(-Eb.y, Eb.x) / length(Eb);
#endif
        float dist = u < 0.0 ? length(R) : (u > 1.0 ? length(X - Q) : abs(v));
        float w = line_weight(len_p, dist);
        sum_a += w * (Xa - X);
        sum_b += w * (Xb - X);
        sum_w += w;
    }
    vec2 Sa = X;
    vec2 Sb = X;
    if (sum_w > 0.0) {
        Sa += sum_a / sum_w;
        Sb += sum_b / sum_w;
    }
    float t = v_blend.x;
    float texel = v_blend.y;
    vec4 A = sample_bilinear(u_frames, (Sa - v_crops.xy) / texel, v_sizes.xy, v_layers.x);
    vec4 B = sample_bilinear(u_frames, (vec2(v_blend.z * Sb.x, Sb.y) - v_crops.zw) / texel, v_sizes.zw, v_layers.y);
    f_color = (1.0 - t) * A + t * B;
}
