#version 330 core
// One asset frame, premultiplied RGBA, sampled bilinearly with a transparent outside.

#include "bilinear.glsl"

uniform sampler2DArray u_frames;

in vec2 v_crop;
flat in ivec2 v_size;
flat in int v_layer;

out vec4 f_color;

void main() {
    f_color = sample_bilinear(u_frames, v_crop, v_size, v_layer);
}
