#version 330 core
// Instanced sprite quads: one instance per sprite showing one asset frame.
//
// World coordinates are target pixels, origin top-left, y down. A sprite at
// world position P with scale s maps a source offset d from its frame's feet
// point to P + s * (flip ? -d.x : d.x, d.y). The frame may be held at a
// detail level, each texel covering `texel` x `texel` crop pixels (the crop's
// sides divided by it, rounded up). The quad covers the crop plus a one-texel
// margin, where the bilinear fade-out of the border lies.

in vec2 in_corner;        // unit quad corner, (0,0) to (1,1)
in vec4 in_place;         // world x, world y, scale, flip sign (+1 or -1)
in vec4 in_crop;          // crop top-left relative to the feet (x, y), crop width, height
in vec2 in_texture;       // texture array layer holding the frame, crop pixels per texel

uniform vec2 u_target_size;  // target width, height in pixels

out vec2 v_crop;             // texel coordinates of this point in the frame
flat out ivec2 v_size;
flat out int v_layer;

void main() {
    float texel = in_texture.y;
    vec2 local = in_crop.xy - texel + in_corner * (in_crop.zw + 2.0 * texel);
    vec2 world = in_place.xy + in_place.z * vec2(in_place.w * local.x, local.y);
    v_crop = (local - in_crop.xy) / texel;
    v_size = ivec2(ceil(in_crop.zw / texel) + 0.5);
    v_layer = int(in_texture.x + 0.5);
    gl_Position = vec4(2.0 * world.x / u_target_size.x - 1.0,
                       1.0 - 2.0 * world.y / u_target_size.y, 0.0, 1.0);
}
