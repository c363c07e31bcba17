// Split-K finish of shaders/gemm_tiled.comp: C = epilogue(sum over slices s = 0, 1, ... of
// Partials[s]), one thread per vec4 of C, the slices added in increasing order (deterministic);
// the first M threads also add the slices' reduction sums of op(A) into ASums.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(constant_id = 1) const bool WITH_MASK = false;
layout(constant_id = 2) const bool WITH_ASUMS = false;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GemmReduceParams {
  uint M, N;
  uint ldc, ldp, ldmask;  // row strides in floats of C, of a slab of Partials, of Mask
  uint flags;             // 1: add bias[n], 2: ReLU, 4: accumulate into C (and ASums)
  uint slices;
} p;

layout(binding = 0) uniform samplerBuffer Partials;  // slices x M rows of ldp floats
layout(binding = 1) uniform samplerBuffer Bias;
layout(binding = 2) buffer COut { vec4 C[]; };
layout(binding = 3) uniform samplerBuffer Mask;
layout(binding = 4) uniform samplerBuffer ASumPartials;  // slices x M floats
layout(binding = 5) buffer ASumsOut { float ASums[]; };

const uint FLAG_BIAS = 1u, FLAG_RELU = 2u, FLAG_ACCUMULATE = 4u;

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  uint N4 = (p.N + 3) / 4;
  if (WITH_ASUMS && e < p.M) {
    float s = 0.0;
    for (uint t = 0; t < p.slices; ++t) s += texelFetch(ASumPartials, int(t * p.M + e)).x;
    ASums[e] = (p.flags & FLAG_ACCUMULATE) != 0 ? ASums[e] + s : s;
  }
  if (e >= p.M * N4) return;
  uint row = e / N4, n4 = e % N4;
  vec4 v = vec4(0);
  for (uint t = 0; t < p.slices; ++t) v += texelFetch(Partials, int((t * p.M + row) * (p.ldp / 4) + n4));
  if (WITH_MASK) v *= vec4(greaterThan(texelFetch(Mask, int(row * (p.ldmask / 4) + n4)), vec4(0)));
  uint i = row * (p.ldc / 4) + n4;
  if ((p.flags & FLAG_ACCUMULATE) != 0) v += C[i];
  if ((p.flags & FLAG_BIAS) != 0) v += texelFetch(Bias, int(n4));
  if ((p.flags & FLAG_RELU) != 0) v = max(v, vec4(0));
  C[i] = mix(vec4(0), v, lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.N)));
}
