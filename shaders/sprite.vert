#version 330 core
// Instanced sprite quads: one instance per sprite showing one asset frame.
//
// World coordinates are target pixels, origin top-left, y down. A sprite at
// world position P with scale s maps a source offset d from its frame's feet
// point to P + s * (flip ? -d.x : d.x, d.y). The quad covers the crop plus a
// one-source-pixel margin, where the bilinear fade-out of the border lies.

in vec2 in_corner;        // unit quad corner, (0,0) to (1,1)
in vec4 in_place;         // world x, world y, scale, flip sign (+1 or -1)
in vec4 in_crop;          // crop top-left relative to the feet (x, y), crop width, height
in float in_layer;        // texture array layer holding the frame

uniform vec2 u_target_size;  // target width, height in pixels

out vec2 v_crop;             // crop pixel coordinates of this point
flat out ivec2 v_size;
flat out int v_layer;

void main() {
    vec2 local = in_crop.xy - 1.0 + in_corner * (in_crop.zw + 2.0);
    vec2 world = in_place.xy + in_place.z * vec2(in_place.w * local.x, local.y);
    v_crop = local - in_crop.xy;
    v_size = ivec2(in_crop.zw + 0.5);
    v_layer = int(in_layer + 0.5);
    gl_Position = vec4(2.0 * world.x / u_target_size.x - 1.0,
                       1.0 - 2.0 * world.y / u_target_size.y, 0.0, 1.0);
}
