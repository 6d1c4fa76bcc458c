#version 330 core
// One quad per morphing sprite, covering u_rect (relative to the feet, in
// source pixels) placed like sprite.vert places a frame.

in vec2 in_corner;           // unit quad corner, (0,0) to (1,1)

uniform vec2 u_target_size;  // target width, height in pixels
uniform vec4 u_place;        // world x, world y, scale, flip sign (+1 or -1)
uniform vec4 u_rect;         // x0, y0, x1, y1 relative to the feet

out vec2 v_local;            // this point relative to the feet, source pixels

#ifdef LINES_FLAT
// The line pairs (see morph.frag) handed on to the fragments as flat inputs: software GL reads
// those in the warp's loop faster than the same uniforms (about a third, measured).
uniform vec4 u_lines[3 * LINE_SLOTS];
flat out vec4 v_lines[3 * LINE_SLOTS];
#endif

void main() {
#ifdef LINES_FLAT
    for (int k = 0; k < 3 * LINE_COUNT; ++k) {
        v_lines[k] = u_lines[k];
    }
#endif
    vec2 local = mix(u_rect.xy, u_rect.zw, in_corner);
    vec2 world = u_place.xy + u_place.z * vec2(u_place.w * local.x, local.y);
    v_local = local;
    gl_Position = vec4(2.0 * world.x / u_target_size.x - 1.0,
                       1.0 - 2.0 * world.y / u_target_size.y, 0.0, 1.0);
}
