"""GLSL sources of lipstim's draw path (text only; compiled by :mod:`stimuli.render.renderer`).

Two passes per frame:

1. **Shading** (``SHADE_VS``/``SHADE_FS``, the equation in ``LIGHTING_FN``): Blinn-Phong in
   linear light::

       L = exposure * ( albedo * (ambient + sum_i E_i * max(0, n.l_i))
                        + sum_i E_i * ks * (s + 8) / 8 * max(0, n.h_i)^s * max(0, n.l_i) )

   with per-vertex albedo (the face's linear colours), specular reflectance ``ks`` and
   shininess ``s`` (:mod:`stimuli.render.materials`), lights from :mod:`stimuli.render.scene`.
   Glossy parts (eyes, teeth: ``per_pixel`` materials) evaluate it per fragment, from the
   interpolated normal, so their small highlights are sharp; the rest (``VERTEX_LIT``) per
   vertex, the colour interpolated (Gouraud); in the 8-bit fast path that colour is encoded
   at the vertex and interpolated as code values (across a triangle a few pixels wide the
   difference from interpolating linear light is below a tenth of a code value).  With such
   small triangles this looks the same as per-pixel shading, and on Mesa's llvmpipe, whose
   multisampling shades far more fragments than pixels, it is what keeps 4x MSAA affordable.
   The result goes to the working buffer either as linear light (float16/float32) or, when
   every output is 8-bit in one transfer function, already encoded by that output's table
   (``CODED``), so the 8-bit buffer spends its precision perceptually.

2. **Resolve and encode** (``RESOLVE_FS``), once per output: each pixel averages its samples
   (MSAA samples, or the k x k block of a supersampled buffer) *in linear light* (coded
   samples are decoded first, through the exact 256-entry inverse table), flips the image so
   row 0 is the top, and writes the output's encoding: a transfer table (built by
   colour-science, see :mod:`stimuli.encode.colour`) sampled at L = (k / (N - 1))^2 and
   interpolated linearly, or linear light unchanged.  The first output's pass also writes
   the pixel's relative luminance (clipped to [0, 1]) to a second attachment.  It runs only
   over the tiles the drawn triangles can touch (:mod:`stimuli.render.resolve`).  The tables
   are uniform buffers (std140 ``vec4`` arrays): on llvmpipe a uniform read costs far less
   than a texel fetch.

The transfer functions are never written as formulas here: tables carry them.
"""

from __future__ import annotations

LIGHTING_FN = """
uniform vec3 u_eye;
uniform vec3 u_ambient;
uniform vec3 u_light_dir[N_LIGHTS];
uniform vec3 u_light_rad[N_LIGHTS];
uniform float u_exposure;
vec3 shade(vec3 p, vec3 n, vec3 albedo, vec2 material) {
    n = normalize(n);
    vec3 v = normalize(u_eye - p);
    float ks = material.x;
    float s = material.y;
    float norm = (s + 8.0) / 8.0;
    vec3 c = u_ambient * albedo;
    for (int i = 0; i < N_LIGHTS; ++i) {
        float ndl = max(dot(n, u_light_dir[i]), 0.0);
        vec3 h = normalize(u_light_dir[i] + v);
        float spec = ndl > 0.0 ? ks * norm * pow(max(dot(n, h), 0.0), s) : 0.0;
        c += u_light_rad[i] * (albedo * ndl + spec * ndl);
    }
    return c * u_exposure;
}
"""

SHADE_VS = """
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec3 a_albedo;
layout(location = 3) in vec2 a_material;
uniform mat4 u_view_proj;
#ifdef VERTEX_LIT
LIGHTING_FN
#ifdef CODED
ENCODE_FN
#endif
out vec3 v_colour;
#else
out vec3 v_position;
out vec3 v_normal;
out vec3 v_albedo;
out vec2 v_material;
#endif
void main() {
#ifdef VERTEX_LIT
#ifdef CODED
    v_colour = encode(shade(a_position, a_normal, a_albedo, a_material));
#else
    v_colour = shade(a_position, a_normal, a_albedo, a_material);
#endif
#else
    v_position = a_position;
    v_normal = a_normal;
    v_albedo = a_albedo;
    v_material = a_material;
#endif
    gl_Position = u_view_proj * vec4(a_position, 1.0);
}
"""

ENCODE_FN = """
layout(std140) uniform EncodeTable { vec4 u_table[(TABLE_N + 3) / 4]; };
float table_at(int i) { return u_table[i >> 2][i & 3]; }
float encode1(float L) {
    float x = sqrt(clamp(L, 0.0, 1.0)) * float(TABLE_N - 1);
    int i = min(int(x), TABLE_N - 2);
    float t = x - float(i);
    return mix(table_at(i), table_at(i + 1), t);
}
vec3 encode(vec3 c) { return vec3(encode1(c.r), encode1(c.g), encode1(c.b)); }
"""

SHADE_FS = """
#ifdef VERTEX_LIT
in vec3 v_colour;
#else
in vec3 v_position;
in vec3 v_normal;
in vec3 v_albedo;
in vec2 v_material;
LIGHTING_FN
#endif
out vec4 o_colour;
#if defined(CODED) && !defined(VERTEX_LIT)
ENCODE_FN
#endif
void main() {
#ifdef VERTEX_LIT
    o_colour = vec4(v_colour, 1.0);  // linear light, or already encoded (CODED)
#else
    vec3 c = shade(v_position, v_normal, v_albedo, v_material);
#ifdef CODED
    o_colour = vec4(encode(c), 1.0);
#else
    o_colour = vec4(c, 1.0);
#endif
#endif
}
"""

RESOLVE_VS = """
layout(location = 0) in vec2 a_ndc;  // the corners of the covered tiles' quads
void main() {
    gl_Position = vec4(a_ndc, 0.0, 1.0);
}
"""

RESOLVE_FS = """
#if SAMPLES > 1
uniform sampler2DMS u_source;
#else
uniform sampler2D u_source;
#endif
uniform int u_height;
uniform vec3 u_luminance_weights;
#ifdef CODED_SOURCE
layout(std140) uniform DecodeTable { vec4 u_decode[64]; };
#endif
#ifdef ENCODE
ENCODE_FN
#endif
layout(location = 0) out vec4 o_colour;
#ifdef LUMINANCE
layout(location = 1) out float o_luminance;
#endif
vec3 fetch(ivec2 p, int s) {
#if SAMPLES > 1
    vec3 c = texelFetch(u_source, p, s).rgb;
#else
    vec3 c = texelFetch(u_source, p, 0).rgb;
#endif
#ifdef CODED_SOURCE
    ivec3 k = ivec3(c * 255.0 + 0.5);
    c = vec3(u_decode[k.r >> 2][k.r & 3], u_decode[k.g >> 2][k.g & 3],
             u_decode[k.b >> 2][k.b & 3]);
#endif
    return c;
}
void main() {
    ivec2 q = ivec2(int(gl_FragCoord.x), u_height - 1 - int(gl_FragCoord.y));
    vec3 c = vec3(0.0);
#if SAMPLES > 1
    for (int s = 0; s < SAMPLES; ++s) c += fetch(q, s);
    c /= float(SAMPLES);
#else
    for (int dy = 0; dy < SCALE; ++dy)
        for (int dx = 0; dx < SCALE; ++dx) c += fetch(q * SCALE + ivec2(dx, dy), 0);
    c /= float(SCALE * SCALE);
#endif
#ifdef LUMINANCE
    o_luminance = dot(clamp(c, 0.0, 1.0), u_luminance_weights);
#endif
#ifdef ENCODE
    o_colour = vec4(encode(c), 1.0);
#else
    o_colour = vec4(c, 1.0);
#endif
}
"""


def source(body: str, defines: dict[str, object]) -> str:
    """A complete shader: ``#version 330 core``, the ``#define``s, then ``body`` with the
    shared encode function pasted in."""
    lines = ["#version 330 core"]
    for key, value in defines.items():
        lines.append(f"#define {key}" if value is True else f"#define {key} {value}")
    body = body.replace("ENCODE_FN", ENCODE_FN).replace("LIGHTING_FN", LIGHTING_FN)
    return "\n".join(lines) + "\n" + body
