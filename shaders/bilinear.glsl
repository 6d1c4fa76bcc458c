// Bilinear sampling of one RGBA layer of a texture array, by hand, premultiplied.
//
// The same arithmetic as tests/reference_morph.py:sample_bilinear. Texel
// (i, j) of a crop of `size` pixels has its centre at (i + 0.5, j + 0.5) in
// crop coordinates, row 0 at the top; texels outside the crop count as
// transparent zero, so nothing outside a frame is ever smeared in. The
// fetches are texelFetch, not the hardware filter, so results do not depend
// on the driver's filtering precision or on what else is stored in the slot.
// The texture holds straight-alpha texels as the asset decodes them; each
// fetched texel is premultiplied here, before the interpolation, exactly as
// tests/reference_morph.py:premultiplied does in numpy.

vec4 fetch_texel(sampler2DArray frames, ivec2 p, ivec2 size, int layer) {
    if (p.x < 0 || p.y < 0 || p.x >= size.x || p.y >= size.y) {
        return vec4(0.0);
    }
    vec4 t = texelFetch(frames, ivec3(p, layer), 0);
    return vec4(t.rgb * t.a, t.a);
}

vec4 sample_bilinear(sampler2DArray frames, vec2 c, ivec2 size, int layer) {
    // Far outside (also keeps the int conversion below in range).
    if (c.x <= -1.0 || c.y <= -1.0 || c.x >= float(size.x) + 1.0 || c.y >= float(size.y) + 1.0) {
        return vec4(0.0);
    }
    vec2 f = c - 0.5;
    vec2 f0 = floor(f);
    vec2 w = f - f0;
    ivec2 p = ivec2(f0);
    vec4 top = mix(fetch_texel(frames, p, size, layer),
                   fetch_texel(frames, p + ivec2(1, 0), size, layer), w.x);
    vec4 bottom = mix(fetch_texel(frames, p + ivec2(0, 1), size, layer),
                      fetch_texel(frames, p + ivec2(1, 1), size, layer), w.x);
    return mix(top, bottom, w.y);
}
