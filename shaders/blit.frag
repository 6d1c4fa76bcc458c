#version 330 core
// A plain textured blit: the texture stretched over the target, filtered by
// the sampler (premultiplied RGBA in, premultiplied out).

uniform sampler2D u_image;

in vec2 v_uv;

out vec4 f_color;

void main() {
    f_color = texture(u_image, v_uv);
}
