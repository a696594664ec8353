//VTK::System::Dec
//VTK::Output::Dec
//CRAYON::Defines

// Value and gradient of the smoothed data terms, summed over a u_block x u_block tile of
// vertex texels per output texel (the first level of the sum), for lights
// [0, u_m) of a chunk of at most GRAD_LIGHTS (3): crayon_vtk.model.shading.shade(weights=...) per
// vertex, as numpy_backend.NumpyBackend.data_terms_and_grad. GRAD_LIGHTS must be 3: seven
// RGBA render targets,
//   0: w v(c) in R (group 0, hit) or G (group 1, V_other), v = sqrt(r^2 + eps^2) - eps
//   1 + 2j: dF/dp_j (xyz), dF/dI_j (w)        2 + 2j: dF/da_j (xyz), dF/dpsi_j (w)
// with F = sum_i w_i v(c_i). c comes from the shading pass (u_c), which has seen all lights,
// or, with FUSED (a rig of at most GRAD_LIGHTS lights), from this pass's own lights.

in vec2 texCoord;

uniform sampler2D u_points;   // xyz position, w target t
uniform sampler2D u_normals;  // xyz unit normal, w weight
uniform sampler2D u_extra;    // xyz reflect(V, N), w group
uniform sampler2D u_expo;     // r over-exposure gain, g its cap (Problem.exposure_gain)
#ifndef FUSED
uniform sampler2D u_c;        // r: unclamped intensity from every light
#endif

uniform int u_n;
uniform int u_side;           // side of the vertex textures
uniform int u_block;          // 1 or 2: vertex texels summed per output texel, per axis
uniform int u_m;              // lights in this chunk, <= GRAD_LIGHTS
uniform vec3 u_pos[GRAD_LIGHTS];
uniform vec3 u_dir[GRAD_LIGHTS];
uniform vec3 u_att[GRAD_LIGHTS];
uniform float u_int[GRAD_LIGHTS];
uniform float u_cos[GRAD_LIGHTS];
uniform float u_sin[GRAD_LIGHTS];  // sin(cone half-angle): d cos(psi) / d psi = -sin(psi)
uniform float u_exp[GRAD_LIGHTS];
uniform float u_eslope[GRAD_LIGHTS];  // d(exponent)/d(psi) of a soft spot, else 0
uniform float u_spot[GRAD_LIGHTS];
uniform float u_ambient;          // FUSED: c's constant term (a uniform material)
uniform float u_diffuse;
uniform float u_specular;
uniform float u_power;
uniform float u_softness;
uniform float u_eps;               // smoothing of |r|; 0 = exact |r| with sign(r)
#ifdef SHADOWS
uniform sampler2D u_shadow0;       // VTK's shadow-map factor of lights 0, 1, 2 (rgb)
#endif
#ifdef PER_VERTEX
uniform sampler2D u_diffuse_rgb;   // xyz diffuse RGB * luminance weights, w base luminance
uniform sampler2D u_specular_rgb;  // xyz specular RGB * luminance weights, w specular power
uniform vec3 u_chroma[GRAD_LIGHTS];
#endif
//CRAYON::CosPower

// this vertex's coefficients, set in main(): the material's, or its own colours'
vec3 g_kdw;
vec3 g_ksw;
float g_power;

// d(c)/d(light j) of one vertex (dF/d(light j) is k = dF/dc times it): (dc/dp, dc/dI) in a,
// (dc/da, dc/dpsi) in b.
// Called with constant j (no dynamically indexed arrays in the fragment program).
// sh: the light's shadow factor at the vertex, constant in the derivatives (shading.shade).
void light_grad(int j, vec3 x, vec3 n, vec3 vr, float sh, out vec4 a, out vec4 b)
{
  a = vec4(0.0);
  b = vec4(0.0);
  if (j >= u_m)
  {
    return;
  }
#ifdef PER_VERTEX
  float kd = dot(g_kdw, u_chroma[j]);
  float ks = dot(g_ksw, u_chroma[j]);
#else
  float kd = u_diffuse;
  float ks = u_specular;
#endif
  float power = g_power;
  vec3 dx = x - u_pos[j];
  float d = max(length(dx), 1e-12);
  vec3 l = dx / d;
  float ndl = -dot(n, l);
  float h = 1.0;
  float dh_dd = 0.0;
#ifdef ATTENUATION
  float q = u_att[j].x + u_att[j].y * d + u_att[j].z * d * d;
  h = 1.0 / q;
  dh_dd = -(u_att[j].y + 2.0 * u_att[j].z * d) * h * h;
#endif
  float cd = 0.0;
  float s = 1.0;
  float ds_dcd = 0.0;
  float ds_dpsi = 0.0;
#ifdef CONE
  cd = dot(l, u_dir[j]);
  if (u_spot[j] != 0.0)
  {
    float e = u_exp[j];
    float cdp = max(cd, 0.0);
    float lc = cdp > 0.0 ? log_cos(cdp, one_minus_dot(l, u_dir[j], cdp)) : 0.0;
    float pe = e == 0.0 ? 1.0 : (cdp > 0.0 ? exp(e * lc) : 0.0);
    float dpe = (cdp > 0.0 && e != 0.0) ? e * pe / cdp : 0.0;
    // a soft spot's exponent follows its cone: d(cd^e)/d(psi) = cd^e ln(cd) de/dpsi
    float dpe_dpsi = pe * lc * u_eslope[j];
    float gate;
    if (u_softness > 0.0)
    {
      float u = clamp((cd - u_cos[j]) / u_softness + 0.5, 0.0, 1.0);
      gate = u * u * (3.0 - 2.0 * u);
      float dgate = 6.0 * u * (1.0 - u) / u_softness;
      ds_dcd = gate * dpe + dgate * pe;
      ds_dpsi = dgate * u_sin[j] * pe + gate * dpe_dpsi;
    }
    else
    {
      gate = cd >= u_cos[j] ? 1.0 : 0.0;
      ds_dcd = gate * dpe;
      ds_dpsi = gate * dpe_dpsi;
    }
    s = gate * pe;
  }
#endif
  float att = h * s * sh;
  float lit = att * ndl;
  if (lit <= 0.0)
  {
    return;
  }
  float kI = u_int[j];
  float pw = 0.0;
  float a3 = 0.0;
  float rv = 0.0;
#ifdef SPECULAR
  rv = dot(l, vr);
  float mrv = max(rv, 1e-5);
  pw = rv > 1e-5 ? cos_power(l, vr, rv, power) : pow(mrv, power);
  a3 = rv > 1e-5 ? kI * ks * att * power * pw / rv : 0.0;
#endif
  float a1 = kI * (kd * ndl + ks * pw) * sh;  // coefficient of d(h s)
  float a2 = kI * kd * att;                   // coefficient of d(N.-L)
  float inv_d = 1.0 / d;
  float h_ds = h * ds_dcd;
  float alpha = a1 * (-s * dh_dd + h_ds * cd * inv_d) + a2 * ndl * inv_d + a3 * rv * inv_d;
  vec3 dp = alpha * l + (a2 * inv_d) * n - (a1 * h_ds * inv_d) * u_dir[j] - (a3 * inv_d) * vr;
  a = vec4(dp, kd * lit + ks * att * pw);
  b = vec4((a1 * h_ds) * l, a1 * h * ds_dpsi);
}

// One vertex texel's value and gradient terms, added to the seven targets' sums. Every
// gradient term is linear in k = dF/dc, so the lights' terms are taken at k = 1 and scaled
// once c (and with it k) is known: with FUSED the pass's own lights are the whole rig and
// c is their sum (a.w at k = 1 is a light's contribution per unit intensity), so no shading
// pass is drawn; otherwise c comes from the shading pass (u_c).
void add_vertex(ivec2 ij, inout vec4 acc[7])
{
  if (ij.y * u_side + ij.x >= u_n)
  {
    return;  // padding
  }
  vec4 pt = texelFetch(u_points, ij, 0);
  vec4 nw = texelFetch(u_normals, ij, 0);
  vec4 ex = texelFetch(u_extra, ij, 0);
#ifdef PER_VERTEX
  vec4 kdw = texelFetch(u_diffuse_rgb, ij, 0);
  vec4 ksw = texelFetch(u_specular_rgb, ij, 0);
  g_kdw = kdw.xyz;
  g_ksw = ksw.xyz;
  g_power = ksw.w;
#else
  g_kdw = vec3(0.0);
  g_ksw = vec3(0.0);
  g_power = u_power;
#endif
  vec4 sh = vec4(1.0);
#ifdef SHADOWS
  sh = texelFetch(u_shadow0, ij, 0);
#endif
  vec4 a0, b0, a1, b1, a2, b2;
  light_grad(0, pt.xyz, nw.xyz, ex.xyz, sh.x, a0, b0);
  light_grad(1, pt.xyz, nw.xyz, ex.xyz, sh.y, a1, b1);
  light_grad(2, pt.xyz, nw.xyz, ex.xyz, sh.z, a2, b2);
#ifdef FUSED
#ifdef PER_VERTEX
  float c = kdw.w;
#else
  float c = u_ambient;
#endif
  c += (u_m > 0 ? u_int[0] * a0.w : 0.0) + (u_m > 1 ? u_int[1] * a1.w : 0.0)
    + (u_m > 2 ? u_int[2] * a2.w : 0.0);
#else
  float c = texelFetch(u_c, ij, 0).r;
#endif
  float t = pt.w;
  float w = nw.w;
  // numpy_backend.seen(): c is clamped at 1 only against a saturated target.
  bool clipped = c < 1.0 || t < 1.0;
  float r = (clipped ? c : 1.0) - t;
  float v;
  float slope;
  if (u_eps > 0.0)
  {
    float root = sqrt(r * r + u_eps * u_eps);
    v = r * r / (root + u_eps);  // = root - eps without the float32 cancellation
    slope = r / root;
  }
  else
  {
    v = abs(r);
    slope = sign(r);
  }
  float k = clipped ? w * slope : 0.0;  // dF / dc_i
  // over-exposure penalty, a smoothed hinge (|e| + e) / 2 as numpy_backend's
  vec2 expo = texelFetch(u_expo, ij, 0).rg;
  if (expo.r > 0.0)
  {
    float e = c - expo.g;
    float hinge;
    float dhinge;
    if (u_eps > 0.0)
    {
      float root = sqrt(e * e + u_eps * u_eps);
      hinge = 0.5 * (e * e / (root + u_eps) + e);  // = (root - eps + e) / 2
      dhinge = 0.5 * (e / root + 1.0);
    }
    else
    {
      hinge = max(e, 0.0);
      dhinge = e > 0.0 ? 1.0 : 0.0;
    }
    v += expo.r * hinge;
    k += w * expo.r * dhinge;
  }
  acc[0] += ex.w < 0.5 ? vec4(w * v, 0.0, 0.0, 0.0) : vec4(0.0, w * v, 0.0, 0.0);
  acc[1] += k * a0;
  acc[2] += k * b0;
  acc[3] += k * a1;
  acc[4] += k * b1;
  acc[5] += k * a2;
  acc[6] += k * b2;
}

void main()
{
  ivec2 tile = u_block * ivec2(texCoord * float(u_side / u_block));
  vec4 acc[7];
  for (int t = 0; t < 7; ++t)
  {
    acc[t] = vec4(0.0);
  }
  for (int dy = 0; dy < u_block; ++dy)
  {
    for (int dx = 0; dx < u_block; ++dx)
    {
      add_vertex(tile + ivec2(dx, dy), acc);
    }
  }
  gl_FragData[0] = acc[0];
  gl_FragData[1] = acc[1];
  gl_FragData[2] = acc[2];
  gl_FragData[3] = acc[3];
  gl_FragData[4] = acc[4];
  gl_FragData[5] = acc[5];
  gl_FragData[6] = acc[6];
}
