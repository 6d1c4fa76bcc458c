#version 330 core
// One instanced draw for a run of sprites of one asset at one detail level: still frames and
// Beier-Neely morphs among them, one instance each, drawn in the order of the instances (GL blends
// the primitives of one draw in order, so the picture is that of drawing them one by one).
//
// A still frame (in_info.z == -1) is placed by its feet: its quad covers the crop plus
// a one-texel margin and v_point is the texel coordinate in the frame. A morph's quad is in_rect
// (relative to the feet, source pixels; a flow morph's too) and v_point the point relative to the
// feet; a line morph's first
// FLAT_PAIRS line pairs are fetched here from the line texture and handed on as flat inputs
// (software GL reads those faster than a texture or uniforms; see batch.frag).
//
// World coordinates are target pixels, origin top-left, y down: a source offset d from the feet
// lands at P + s * (flip ? -d.x : d.x, d.y).

in vec2 in_corner;   // unit quad corner, (0,0) to (1,1)
in vec4 in_place;    // world x, world y, scale, flip sign (+1 or -1)
in vec4 in_rect;     // still: crop top-left relative to the feet, crop width, height (source pixels);
                     // morph: its quad x0, y0, x1, y1 relative to the feet
in vec4 in_crops;    // morph: frame a's and b's crop top-left relative to its feet (ax, ay, bx, by)
in vec2 in_blend;    // morph: t in (0, 1); -1 where frame b is its mirror image about its feet, else +1
in ivec4 in_sizes;   // the crops' width, height in texels (aw, ah, bw, bh)
in ivec4 in_info;    // layer of frame a, layer of frame b, line pairs (-1: a still frame, -2: a morph
                     // drawn with its flow), first pair (a flow morph: its entry in the line texture)

uniform vec2 u_target_size;  // target width, height in pixels
uniform float u_texel;       // crop pixels per texel along a side (2**detail level)
uniform vec2 u_weights;      // the weight parameters a, b
uniform sampler2D u_lines;   // line constants: pair g's six vec4 at column 6 (g % 64) + k, row g / 64

out vec2 v_point;
flat out vec4 v_crops;
flat out ivec4 v_sizes;
flat out ivec4 v_info;
flat out vec4 v_blend;       // t, mirror sign, texel, unused
flat out vec2 v_weights;
#if FLAT_PAIRS > 0
flat out vec4 v_lines[6 * FLAT_PAIRS];
#endif

void main() {
    v_crops = in_crops;
    v_sizes = in_sizes;
    v_info = in_info;
    v_blend = vec4(in_blend, u_texel, 0.0);
    v_weights = u_weights;
    vec2 local;
    if (in_info.z == -1) {
        float texel = u_texel;
        local = in_rect.xy - texel + in_corner * (in_rect.zw + 2.0 * texel);
        v_point = (local - in_rect.xy) / texel;
    } else {
        local = mix(in_rect.xy, in_rect.zw, in_corner);
        v_point = local;
#if FLAT_PAIRS > 0
        for (int i = 0; i < FLAT_PAIRS; ++i) {
            if (i < in_info.z) {
                int g = in_info.w + i;
                ivec2 at = ivec2(6 * (g % 64), g / 64);
                for (int k = 0; k < 6; ++k) {
                    v_lines[6 * i + k] = texelFetch(u_lines, at + ivec2(k, 0), 0);
                }
            }
        }
#endif
    }
    vec2 world = in_place.xy + in_place.z * vec2(in_place.w * local.x, local.y);
    gl_Position = vec4(2.0 * world.x / u_target_size.x - 1.0,
                       1.0 - 2.0 * world.y / u_target_size.y, 0.0, 1.0);
}
