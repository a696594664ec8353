// Powers of cosines near 1 in float32, shared by shade_fs and grad_fs.
// pow(c, e) = exp2(e log2(c)) loses the digits of log2(c) to cancellation just below 1,
// and a spot exponent up to 128 (or a specular power) multiplies that loss: f then steps by
// about 1e-6 relative as a light moves, more than the solver's stopping test resolves.

// 1 - a.b for unit a and b, from their cross product: no cancellation where a.b is near 1
float one_minus_dot(vec3 a, vec3 b, float ab)
{
  vec3 k = cross(a, b);
  return dot(k, k) / (1.0 + ab);
}

// ln(c) for c in (0, 1] given u = 1 - c: below u = 0.3 the series of
// ln(1 - u) = -2 atanh(z), z = u / (2 - u) <= 0.18 (seven terms: below 1e-12)
float log_cos(float c, float u)
{
  if (u < 0.3)
  {
    float z = u / (2.0 - u);
    float z2 = z * z;
    float s = (z2 / 13.0 + 1.0 / 11.0) * z2 + 1.0 / 9.0;
    s = ((s * z2 + 1.0 / 7.0) * z2 + 1.0 / 5.0) * z2 + 1.0 / 3.0;
    return -2.0 * z * (s * z2 + 1.0);
  }
  return log(c);
}

// c^e for c = a.b > 0 (unit a and b), e > 0
float cos_power(vec3 a, vec3 b, float c, float e)
{
  return exp(e * log_cos(c, one_minus_dot(a, b, c)));
}
