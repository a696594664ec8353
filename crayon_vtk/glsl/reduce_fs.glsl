//VTK::System::Dec
//VTK::Output::Dec
//CRAYON::Defines

// 2x2 sum: texel (x, y) of the half-size target is the sum of source texels (2x + i, 2y + j).
// Float targets do not clamp; summing pairs first keeps the tree balanced (paper 5.1).
// The host defines TARGETS (1 or 7): the textures summed at once, one render target each.

in vec2 texCoord;  // texel centre of the half-size target

uniform sampler2D u_source0;
#if TARGETS > 1
uniform sampler2D u_source1;
uniform sampler2D u_source2;
uniform sampler2D u_source3;
uniform sampler2D u_source4;
uniform sampler2D u_source5;
uniform sampler2D u_source6;
#endif

vec4 sum4(sampler2D source, ivec2 ij)
{
  vec4 lower = texelFetch(source, ij, 0) + texelFetch(source, ij + ivec2(1, 0), 0);
  vec4 upper = texelFetch(source, ij + ivec2(0, 1), 0) + texelFetch(source, ij + ivec2(1, 1), 0);
  return lower + upper;
}

void main()
{
  ivec2 ij = 2 * ivec2(texCoord * vec2(textureSize(u_source0, 0) / 2));
  gl_FragData[0] = sum4(u_source0, ij);
#if TARGETS > 1
  gl_FragData[1] = sum4(u_source1, ij);
  gl_FragData[2] = sum4(u_source2, ij);
  gl_FragData[3] = sum4(u_source3, ij);
  gl_FragData[4] = sum4(u_source4, ij);
  gl_FragData[5] = sum4(u_source5, ij);
  gl_FragData[6] = sum4(u_source6, ij);
#endif
}
