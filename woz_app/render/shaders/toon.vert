#version 330 core
// MToon approximation for woz_app (woz_app/render/toon.py): vertex stage.
// Attribute locations follow the defines pyrender's renderer passes (position at 0).

layout(location = 0) in vec3 position;
#ifdef NORMAL_LOC
layout(location = NORMAL_LOC) in vec3 normal;
#endif
#ifdef TEXCOORD_0_LOC
layout(location = TEXCOORD_0_LOC) in vec2 texcoord_0;
#endif
#ifdef COLOR_0_LOC
layout(location = COLOR_0_LOC) in vec4 color_0;
#endif
layout(location = INST_M_LOC) in mat4 inst_m;

uniform mat4 M;
uniform mat4 V;
uniform mat4 P;
#ifdef TOON_OUTLINE
// x: width (metres for world mode, fraction of the viewport height for screen mode)
// y: 1 = world, 2 = screen; z: viewport aspect (width / height)
uniform vec3 outline_params;
#endif

out vec3 frag_position;
out vec3 frag_normal;
#ifdef TEXCOORD_0_LOC
out vec2 uv_0;
#endif
#ifdef COLOR_0_LOC
out vec4 color_multiplier;
#endif

void main()
{
    mat4 model = M * inst_m;
    vec4 world = model * vec4(position, 1.0);
#ifdef NORMAL_LOC
    vec3 n = normalize(mat3(transpose(inverse(model))) * normal);
#else
    vec3 n = vec3(0.0, 0.0, 1.0);
#endif
#ifdef TOON_OUTLINE
    if (outline_params.y < 1.5) {
        world.xyz += n * outline_params.x;
        gl_Position = P * V * world;
    } else {
        gl_Position = P * V * world;
        vec3 n_clip = mat3(P) * (mat3(V) * n);
        vec2 d = n_clip.xy;
        float len = length(d);
        if (len > 1e-6) {
            d /= len;
            // NDC spans 2 over the viewport height: a width of w heights is 2w in NDC y
            gl_Position.xy += vec2(d.x / outline_params.z, d.y) * 2.0 * outline_params.x
                * gl_Position.w;
        }
    }
#else
    gl_Position = P * V * world;
#endif
    frag_position = world.xyz;
    frag_normal = n;
#ifdef TEXCOORD_0_LOC
    uv_0 = texcoord_0;
#endif
#ifdef COLOR_0_LOC
    color_multiplier = color_0;
#endif
}
