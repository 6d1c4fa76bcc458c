#version 330 core
// One quad per morphing sprite, covering u_rect (relative to the feet, in
// source pixels) placed like sprite.vert places a frame. The values morph.frag
// needs per draw are handed on to it as flat inputs (software GL reads those
// faster than uniforms; see morph.frag).

in vec2 in_corner;           // unit quad corner, (0,0) to (1,1)

uniform vec2 u_target_size;  // target width, height in pixels
uniform vec4 u_place;        // world x, world y, scale, flip sign (+1 or -1)
uniform vec4 u_rect;         // x0, y0, x1, y1 relative to the feet
uniform vec4 u_crops;        // see morph.frag's v_crops, v_sizes, v_layers, v_blend, v_weights
uniform ivec4 u_sizes;
uniform ivec2 u_layers;
uniform vec3 u_blend;
uniform vec3 u_weights;

out vec2 v_local;            // this point relative to the feet, source pixels
flat out vec4 v_crops;
flat out ivec4 v_sizes;
flat out ivec2 v_layers;
flat out vec3 v_blend;
flat out vec3 v_weights;

#ifdef LINES_FLAT
uniform vec4 u_lines[LINE_VEC4S];  // see morph.frag
flat out vec4 v_lines[LINE_VEC4S];
#endif

void main() {
#ifdef LINES_FLAT
    for (int k = 0; k < LINE_VEC4S; ++k) {
        v_lines[k] = u_lines[k];
    }
#endif
    v_crops = u_crops;
    v_sizes = u_sizes;
    v_layers = u_layers;
    v_blend = u_blend;
    v_weights = u_weights;
    vec2 local = mix(u_rect.xy, u_rect.zw, in_corner);
    vec2 world = u_place.xy + u_place.z * vec2(u_place.w * local.x, local.y);
    v_local = local;
    gl_Position = vec4(2.0 * world.x / u_target_size.x - 1.0,
                       1.0 - 2.0 * world.y / u_target_size.y, 0.0, 1.0);
}
