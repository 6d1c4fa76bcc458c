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
// detail level: a texel covers u_texel x u_texel crop pixels, so crop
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
// LINE_SLOTS (LINE_COUNT, or 1 for none) sizes the uniform arrays; MORPH_SQUARE
// and MORPH_ROOT_LENGTH: see line_weight.

#include "bilinear.glsl"

uniform sampler2DArray u_frames;

uniform vec4 u_lines_mid[LINE_SLOTS];  // interpolated lines (x0, y0, x1, y1)
uniform vec4 u_lines_a[LINE_SLOTS];    // the same lines in frame a
uniform vec4 u_lines_b[LINE_SLOTS];    // the same lines in frame b
uniform vec3 u_abp;                   // the weight parameters a, b, p
uniform float u_t;                    // in (0, 1): 0 would be all frame a, 1 all frame b

uniform vec2 u_crop_a;                // frame a's crop top-left relative to its feet
uniform ivec2 u_size_a;               // frame a's crop width, height, in texels
uniform int u_layer_a;
uniform vec2 u_crop_b;
uniform ivec2 u_size_b;
uniform int u_layer_b;
uniform float u_mirror_b;             // -1: frame b is its mirror image about its feet (a mirrored join)
uniform float u_texel;                // crop pixels per texel along a side (2**detail level)

in vec2 v_local;

out vec4 f_color;

vec2 perp(vec2 v) {
    return vec2(-v.y, v.x);
}

// (len^p / (a + dist))^b. The loader #defines MORPH_SQUARE where b is 2 and
// MORPH_ROOT_LENGTH where p is 1/2 (the defaults), so those powers become a
// product and a square root: the same weight, fewer instructions per line.
float line_weight(float len, float dist) {
#ifdef MORPH_ROOT_LENGTH
    float k = sqrt(len) / (u_abp.x + dist);
#else
    float k = pow(len, u_abp.z) / (u_abp.x + dist);
#endif
#ifdef MORPH_SQUARE
    return k * k;
#else
    return pow(k, u_abp.y);
#endif
}

void main() {
    vec2 X = v_local;
    vec2 sum_a = vec2(0.0);
    vec2 sum_b = vec2(0.0);
    float sum_w = 0.0;
    for (int i = 0; i < LINE_COUNT; ++i) {
        vec2 P = u_lines_mid[i].xy;
        vec2 E = u_lines_mid[i].zw - P;
        vec2 Pa = u_lines_a[i].xy;
        vec2 Ea = u_lines_a[i].zw - Pa;
        vec2 Pb = u_lines_b[i].xy;
        vec2 Eb = u_lines_b[i].zw - Pb;
        float len = length(E);
        float len_a = length(Ea);
        float len_b = length(Eb);
        vec2 R = X - P;
        float u = dot(R, E) / (len * len);
        float v = dot(R, perp(E)) / len;
        vec2 Xa = Pa + u * Ea + v * perp(Ea) / len_a;
        vec2 Xb = Pb + u * Eb + v * perp(Eb) / len_b;
        float dist = u < 0.0 ? length(R) : (u > 1.0 ? length(X - u_lines_mid[i].zw) : abs(v));
        float w = line_weight(len, dist);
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
    vec4 A = sample_bilinear(u_frames, (Sa - u_crop_a) / u_texel, u_size_a, u_layer_a);
    vec4 B = sample_bilinear(u_frames, (vec2(u_mirror_b * Sb.x, Sb.y) - u_crop_b) / u_texel, u_size_b, u_layer_b);
    f_color = (1.0 - u_t) * A + u_t * B;
}
