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
// LINE_SLOTS (LINE_COUNT, or 1 for none) sizes the line arrays; MORPH_SQUARE
// and MORPH_ROOT_LENGTH: see line_weight.
//
// Everything per draw reaches this shader as flat inputs that morph.vert hands
// on from its uniforms: software GL reads a flat input faster than a uniform
// (the ten morphing sprites' draw, measured: about a tenth for these values,
// a third for the lines in the loop).

#include "bilinear.glsl"

uniform sampler2DArray u_frames;

// The line pairs: per pair i, [3i] the interpolated line (x0, y0, x1, y1), [3i + 1] the same line
// in frame a, [3i + 2] in frame b. Flat inputs with LINES_FLAT (where the driver has the inputs
// for them: flat_line_limit in runtime/renderer.py), else uniforms.
#ifdef LINES_FLAT
flat in vec4 v_lines[3 * LINE_SLOTS];
#define LINE(k) v_lines[k]
#else
uniform vec4 u_lines[3 * LINE_SLOTS];
#define LINE(k) u_lines[k]
#endif
flat in vec4 v_crops;                  // frames a's and b's crop top-left relative to its feet (ax, ay, bx, by)
flat in ivec4 v_sizes;                 // their crops' width, height in texels (aw, ah, bw, bh)
flat in ivec2 v_layers;                // their texture array layers (a, b)
flat in vec3 v_blend;                  // t in (0, 1) (0 would be all frame a, 1 all frame b);
                                       // crop pixels per texel along a side (2**detail level);
                                       // -1 where frame b is its mirror image about its feet (a mirrored join)
flat in vec3 v_abp;                    // the weight parameters a, b, p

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
    float k = sqrt(len) / (v_abp.x + dist);
#else
    float k = pow(len, v_abp.z) / (v_abp.x + dist);
#endif
#ifdef MORPH_SQUARE
    return k * k;
#else
    return pow(k, v_abp.y);
#endif
}

void main() {
    vec2 X = v_local;
    vec2 sum_a = vec2(0.0);
    vec2 sum_b = vec2(0.0);
    float sum_w = 0.0;
    for (int i = 0; i < LINE_COUNT; ++i) {
        vec4 mid = LINE(3 * i);
        vec4 la = LINE(3 * i + 1);
        vec4 lb = LINE(3 * i + 2);
        vec2 P = mid.xy;
        vec2 E = mid.zw - P;
        vec2 Pa = la.xy;
        vec2 Ea = la.zw - Pa;
        vec2 Pb = lb.xy;
        vec2 Eb = lb.zw - Pb;
        float len = length(E);
        float len_a = length(Ea);
        float len_b = length(Eb);
        vec2 R = X - P;
        float u = dot(R, E) / (len * len);
        float v = dot(R, perp(E)) / len;
        vec2 Xa = Pa + u * Ea + v * perp(Ea) / len_a;
        vec2 Xb = Pb + u * Eb + v * perp(Eb) / len_b;
        float dist = u < 0.0 ? length(R) : (u > 1.0 ? length(X - mid.zw) : abs(v));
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
    float t = v_blend.x;
    float texel = v_blend.y;
    vec4 A = sample_bilinear(u_frames, (Sa - v_crops.xy) / texel, v_sizes.xy, v_layers.x);
    vec4 B = sample_bilinear(u_frames, (vec2(v_blend.z * Sb.x, Sb.y) - v_crops.zw) / texel, v_sizes.zw, v_layers.y);
    f_color = (1.0 - t) * A + t * B;
}
