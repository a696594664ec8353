//VTK::System::Dec
//VTK::Output::Dec

// 2x2 sum: texel (x, y) of the half-size target is the sum of source texels (2x + i, 2y + j).
// Float targets do not clamp; summing pairs first keeps the tree balanced (paper 5.1).

in vec2 texCoord;  // texel centre of the half-size target

uniform sampler2D u_source;

void main()
{
  ivec2 ij = 2 * ivec2(texCoord * vec2(textureSize(u_source, 0) / 2));
  vec4 lower = texelFetch(u_source, ij, 0) + texelFetch(u_source, ij + ivec2(1, 0), 0);
  vec4 upper = texelFetch(u_source, ij + ivec2(0, 1), 0) + texelFetch(u_source, ij + ivec2(1, 1), 0);
  gl_FragData[0] = lower + upper;
}
