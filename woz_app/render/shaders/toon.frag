#version 330 core
// MToon approximation for woz_app (woz_app/render/toon.py): fragment stage.
// Uniform names of lights and of the glTF material are the ones pyrender's renderer binds;
// the mtoon_* uniforms are bound by woz_app.render.toon before each toon primitive.

struct DirectionalLight {
    vec3 color;
    float intensity;
    vec3 direction;
#ifdef DIRECTIONAL_LIGHT_SHADOWS
    sampler2D shadow_map;
    mat4 light_matrix;
#endif
};
struct PointLight {
    vec3 color;
    float intensity;
    float range;
    vec3 position;
};
struct SpotLight {
    vec3 color;
    float intensity;
    float range;
    vec3 position;
    vec3 direction;
    float light_angle_scale;
    float light_angle_offset;
};
struct Material {
    vec3 emissive_factor;
    vec4 base_color_factor;
    float metallic_factor;
    float roughness_factor;
#ifdef HAS_EMISSIVE_TEX
    sampler2D emissive_texture;
#endif
#ifdef HAS_BASE_COLOR_TEX
    sampler2D base_color_texture;
#endif
};
// packed to keep the per-draw uniform calls few (woz_app.render.toon.ToonMaterial.bind)
uniform vec4 mtoon_shade;    // rgb: shade colour; a: shading shift
uniform vec4 mtoon_params;   // shading toony, rim fresnel power, rim lift, rim lighting mix
uniform vec4 mtoon_rim;      // rgb: parametric rim colour
uniform vec4 mtoon_outline;  // rgb: outline colour; a: outline lighting mix
#ifdef TOON_SHADE_TEX
uniform sampler2D mtoon_shade_texture;
#endif

uniform Material material;
uniform DirectionalLight directional_lights[MAX_DIRECTIONAL_LIGHTS];
uniform int n_directional_lights;
uniform PointLight point_lights[MAX_POINT_LIGHTS];
uniform int n_point_lights;
uniform SpotLight spot_lights[MAX_SPOT_LIGHTS];
uniform int n_spot_lights;
uniform vec3 cam_pos;
uniform vec3 ambient_light;

in vec3 frag_position;
in vec3 frag_normal;
#ifdef TEXCOORD_0_LOC
in vec2 uv_0;
#endif
#ifdef COLOR_0_LOC
in vec4 color_multiplier;
#endif

out vec4 frag_color;

const float PI = 3.141592653589793;

vec3 to_linear(vec3 c)
{
    vec3 hi = pow((c + vec3(0.055)) / vec3(1.055), vec3(2.4));
    return mix(c / vec3(12.92), hi, step(vec3(0.04045), c));
}

// the lit share of one light: MToon's ramp over N.L, shifted and narrowed by toony
float ramp(float nl)
{
    float lo = -1.0 + mtoon_params.x;
    float hi = 1.0 - mtoon_params.x;
    return clamp((nl + mtoon_shade.a - lo) / max(hi - lo, 1e-4), 0.0, 1.0);
}

#ifdef DIRECTIONAL_LIGHT_SHADOWS
float lit_fraction(mat4 light_matrix, sampler2D shadow_map, float nl)
{
    vec4 p = light_matrix * vec4(frag_position, 1.0);
    vec3 c = p.xyz / p.w * 0.5 + 0.5;
    if (c.z > 1.0) {
        return 1.0;
    }
    float bias = max(0.001 * (1.0 - nl), 0.0001) / p.w;
    vec2 texel = 1.0 / vec2(textureSize(shadow_map, 0));
    float lit = 0.0;
    for (int x = -1; x <= 1; x++) {
        for (int y = -1; y <= 1; y++) {
            float depth = texture(shadow_map, c.xy + vec2(x, y) * texel).r;
            lit += (c.z - bias > depth) ? 0.0 : 1.0;
        }
    }
    return lit / 9.0;
}
#endif

void main()
{
    vec4 base = material.base_color_factor;
#ifdef HAS_BASE_COLOR_TEX
    vec4 texel = texture(material.base_color_texture, uv_0);
    base *= vec4(to_linear(texel.rgb), texel.a);
#endif
#ifdef COLOR_0_LOC
    base *= color_multiplier;
#endif
    vec3 shade = mtoon_shade.rgb;
#ifdef TOON_SHADE_TEX
    shade *= to_linear(texture(mtoon_shade_texture, uv_0).rgb);
#endif
#ifdef TOON_SHADE_USES_BASE_TEX
    shade *= to_linear(texel.rgb);
#endif

    vec3 n = normalize(frag_normal);
    if (!gl_FrontFacing) {
        n = -n;  // the back of a double-sided surface is lit as its own front
    }
    vec3 v = normalize(cam_pos - frag_position);

    vec3 direct = vec3(0.0);
    vec3 incoming = vec3(0.0);
    float key_share = -1.0;  // the first directional light's lit share (-1: none)
    for (int i = 0; i < n_directional_lights; i++) {
        vec3 l = normalize(-directional_lights[i].direction);
        vec3 radiance = directional_lights[i].color * directional_lights[i].intensity / PI;
        float nl = dot(n, l);
#ifdef DIRECTIONAL_LIGHT_SHADOWS
        // as MToon: the shadow darkens N.L before the ramp (lerp(-1, 1, (N.L + 1) / 2 * lit))
        float lit = lit_fraction(directional_lights[i].light_matrix,
                                 directional_lights[i].shadow_map, clamp(nl, 0.0, 1.0));
        nl = mix(-1.0, 1.0, (nl + 1.0) * 0.5 * lit);
#endif
        float s = ramp(nl);
        if (key_share < 0.0) {
            key_share = s;
        }
        direct += mix(shade, base.rgb, s) * radiance;
        incoming += radiance;
    }
    for (int i = 0; i < n_point_lights; i++) {
        vec3 to_light = point_lights[i].position - frag_position;
        float dist2 = max(dot(to_light, to_light), 1e-6);
        vec3 radiance = point_lights[i].color * point_lights[i].intensity / (dist2 * PI);
        float s = key_share >= 0.0 ? key_share : ramp(dot(n, normalize(to_light)));
        direct += base.rgb * s * radiance;  // fill lights: the key's lit side (see toon.py)
        incoming += radiance;
    }
    for (int i = 0; i < n_spot_lights; i++) {
        vec3 to_light = spot_lights[i].position - frag_position;
        float dist2 = max(dot(to_light, to_light), 1e-6);
        vec3 l = normalize(to_light);
        float cd = clamp(dot(spot_lights[i].direction, -l), 0.0, 1.0);
        float cone = clamp(cd * spot_lights[i].light_angle_scale
                           + spot_lights[i].light_angle_offset, 0.0, 1.0);
        vec3 radiance = spot_lights[i].color * spot_lights[i].intensity * cone * cone
            / (dist2 * PI);
        direct += base.rgb * (key_share >= 0.0 ? key_share : ramp(dot(n, l))) * radiance;
        incoming += radiance;
    }
    // uniform ambient: equalised or not, the same everywhere (giEqualizationFactor moot)
    vec3 gi = ambient_light;
    vec3 color = direct + gi * base.rgb;

    float rim_base = clamp(1.0 - dot(n, v) + mtoon_params.z, 0.0, 1.0);
    vec3 rim = mtoon_rim.rgb * pow(rim_base, max(mtoon_params.y, 1e-5));
    rim *= mix(vec3(1.0), incoming + gi, mtoon_params.w);
    color += rim;

    vec3 emissive = material.emissive_factor;
#ifdef HAS_EMISSIVE_TEX
    emissive *= to_linear(texture(material.emissive_texture, uv_0).rgb);
#endif
    color += emissive;

#ifdef TOON_OUTLINE
    color = mtoon_outline.rgb * mix(vec3(1.0), incoming + gi, mtoon_outline.a);
#endif

    frag_color = clamp(vec4(pow(color, vec3(1.0 / 2.2)), base.a), 0.0, 1.0);
}
