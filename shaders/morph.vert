#version 330 core
// One quad per morphing sprite, covering u_rect (relative to the feet, in
// source pixels) placed like sprite.vert places a frame.

in vec2 in_corner;           // unit quad corner, (0,0) to (1,1)

uniform vec2 u_target_size;  // target width, height in pixels
uniform vec4 u_place;        // world x, world y, scale, flip sign (+1 or -1)
uniform vec4 u_rect;         // x0, y0, x1, y1 relative to the feet

out vec2 v_local;            // this point relative to the feet, source pixels

void main() {
    vec2 local = mix(u_rect.xy, u_rect.zw, in_corner);
    vec2 world = u_place.xy + u_place.z * vec2(u_place.w * local.x, local.y);
    v_local = local;
    gl_Position = vec4(2.0 * world.x / u_target_size.x - 1.0,
                       1.0 - 2.0 * world.y / u_target_size.y, 0.0, 1.0);
}
