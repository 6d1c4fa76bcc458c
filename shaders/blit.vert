#version 330 core
// A full-target triangle from gl_VertexID (draw 3 vertices, no buffers).
// v_uv runs from (0,0) at the target's top-left to (1,1) at its bottom-right,
// so texture row 0 (an image's top row) lands on the top of the target.

out vec2 v_uv;

void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));  // (0,0) (2,0) (0,2)
    v_uv = p;
    gl_Position = vec4(2.0 * p.x - 1.0, 1.0 - 2.0 * p.y, 0.0, 1.0);
}
