//VTK::System::Dec
//VTK::Output::Dec
//CRAYON::Defines

// One texel per vertex: the intensity of crayon_vtk.model.shading.shade() for lights
// [0, u_m) and, unless OUTPUT_INTENSITY, the data terms w |seen(c, t) - t| in R (group 0,
// hit vertices) or G (group 1, V_other). SPECULAR, CONE and ATTENUATION are defined only
// when the scene has those terms, so absent terms cost nothing.
// The host defines MAX_LIGHTS; HAS_BASE adds the intensity of earlier light chunks.

in vec2 texCoord;              // texel centre (i + 0.5) / side of the full-screen quad

uniform sampler2D u_points;   // xyz position, w target t
uniform sampler2D u_normals;  // xyz unit normal, w weight
uniform sampler2D u_extra;    // xyz reflect(V, N) with V the unit vector to the eye, w group
uniform sampler2D u_expo;     // r over-exposure gain, g its cap (Problem.exposure_gain)
#ifdef HAS_BASE
uniform sampler2D u_base;     // r: intensity from earlier chunks (ambient included)
#endif

uniform int u_n;              // vertices; texels past it are padding and write 0
uniform int u_side;           // texture width
uniform int u_m;              // lights in this chunk, <= MAX_LIGHTS
uniform vec3 u_pos[MAX_LIGHTS];
uniform vec3 u_dir[MAX_LIGHTS];    // unit, used as given
uniform vec3 u_att[MAX_LIGHTS];    // c0, c1, c2
uniform float u_int[MAX_LIGHTS];   // grey intensity
uniform float u_cos[MAX_LIGHTS];   // cos(cone half-angle)
uniform float u_exp[MAX_LIGHTS];   // spot exponent
uniform float u_spot[MAX_LIGHTS];  // 1 where the cone test applies
uniform float u_ambient;
uniform float u_diffuse;
uniform float u_specular;
uniform float u_power;
uniform float u_softness;          // smoothstep width in cosine units; 0 = VTK's hard cut
#ifdef PER_VERTEX
// a user's scene: per-vertex colours (crayon_vtk.model.appearance.Appearance) and light colours
uniform sampler2D u_diffuse_rgb;   // xyz diffuse RGB * luminance weights, w base luminance
uniform sampler2D u_specular_rgb;  // xyz specular RGB * luminance weights, w specular power
uniform vec3 u_chroma[MAX_LIGHTS]; // light colour / its luminance
#endif
#ifdef SHADOWS
// VTK's shadow-map factor per light of this chunk, four lights per texture
uniform sampler2D u_shadow0;
uniform sampler2D u_shadow1;
uniform sampler2D u_shadow2;
uniform sampler2D u_shadow3;

float shadow_of(int j, ivec2 ij)
{
  vec4 v;
  if (j < 4)
    v = texelFetch(u_shadow0, ij, 0);
  else if (j < 8)
    v = texelFetch(u_shadow1, ij, 0);
  else if (j < 12)
    v = texelFetch(u_shadow2, ij, 0);
  else
    v = texelFetch(u_shadow3, ij, 0);
  return v[j % 4];
}
#endif

//CRAYON::CosPower

#ifdef CONE
// shading._spot_factor: gate(cd) * max(cd, 0)^e, with 0^0 = 1 as numpy's where(e == 0);
// cd = l . u_dir[j].
float spot_factor(vec3 l, int j)
{
  float cd = dot(l, u_dir[j]);
  if (u_spot[j] == 0.0)
  {
    return 1.0;
  }
  float gate;
  if (u_softness > 0.0)
  {
    float u = clamp((cd - u_cos[j]) / u_softness + 0.5, 0.0, 1.0);
    gate = u * u * (3.0 - 2.0 * u);
  }
  else
  {
    gate = cd >= u_cos[j] ? 1.0 : 0.0;
  }
  float e = u_exp[j];
  // GLSL's pow(0, e) is undefined: spell out the cases.
  float pe = e == 0.0 ? 1.0 : (cd > 0.0 ? cos_power(l, u_dir[j], cd, e) : 0.0);
  return gate * pe;
}
#endif

void main()
{
  ivec2 ij = ivec2(texCoord * float(u_side));
  if (ij.y * u_side + ij.x >= u_n)
  {
    gl_FragData[0] = vec4(0.0);
    return;
  }
  vec4 pt = texelFetch(u_points, ij, 0);
  vec4 nw = texelFetch(u_normals, ij, 0);
  vec3 x = pt.xyz;
  vec3 n = nw.xyz;
#ifdef SPECULAR
  vec3 vr = texelFetch(u_extra, ij, 0).xyz;
#endif
#ifdef PER_VERTEX
  vec4 kdw = texelFetch(u_diffuse_rgb, ij, 0);
  vec4 ksw = texelFetch(u_specular_rgb, ij, 0);
  float power = ksw.w;
#else
  float power = u_power;
#endif
  float diffuse = 0.0;
  float specular = 0.0;
  for (int j = 0; j < u_m; ++j)
  {
    vec3 dx = x - u_pos[j];
    float d = max(length(dx), 1e-12);
    vec3 l = dx / d;
    float att = 1.0;
#ifdef ATTENUATION
    att = 1.0 / (u_att[j].x + u_att[j].y * d + u_att[j].z * d * d);
#endif
#ifdef CONE
    att *= spot_factor(l, j);
#endif
#ifdef SHADOWS
    att *= shadow_of(j, ij);
#endif
    float g = -att * dot(n, l);
    if (g > 0.0)
    {
#ifdef PER_VERTEX
      diffuse += g * u_int[j] * dot(kdw.xyz, u_chroma[j]);
#else
      diffuse += g * u_int[j];
#endif
#ifdef SPECULAR
      // reflect(L, N) . V == L . reflect(V, N)
      float rv = dot(l, vr);
      float sf = att * (rv > 1e-5 ? cos_power(l, vr, rv, power) : pow(1e-5, power)) * u_int[j];
#ifdef PER_VERTEX
      specular += sf * dot(ksw.xyz, u_chroma[j]);
#else
      specular += sf;
#endif
#endif
    }
  }
#ifdef HAS_BASE
  float c = texelFetch(u_base, ij, 0).r;
#elif defined(PER_VERTEX)
  float c = kdw.w;
#else
  float c = u_ambient;
#endif
#ifdef PER_VERTEX
  c += diffuse + specular;
#else
  c += u_diffuse * diffuse + u_specular * specular;
#endif
#ifdef OUTPUT_INTENSITY
  gl_FragData[0] = vec4(c, 0.0, 0.0, 0.0);
#else
  // numpy_backend.seen(): VTK clamps at 1, so c is clamped only against a saturated target;
  // below an unsaturated one an over-exposed vertex keeps showing its distance.
  float seen = pt.w >= 1.0 ? min(c, 1.0) : c;
  vec2 expo = texelFetch(u_expo, ij, 0).rg;
  float r = nw.w * (abs(seen - pt.w) + expo.r * max(c - expo.g, 0.0));
  bool hit = texelFetch(u_extra, ij, 0).w < 0.5;
  gl_FragData[0] = hit ? vec4(r, 0.0, 0.0, 0.0) : vec4(0.0, r, 0.0, 0.0);
#endif
}
