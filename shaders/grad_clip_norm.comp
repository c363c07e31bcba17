// Global gradient-norm clipping, pass 1: sums of squares of SLOTS (8 or 1) gradient tensors per
// dispatch. Workgroup column x is the slot, logical row y a block of partials; invocation j of a
// slot sums vec4s [j * chunk4, (j + 1) * chunk4) of its tensor in order and writes one partial at
// first_partial[slot] + j (deterministic: fixed chunks, fixed order). Padding is zero, so whole
// padded rows can be summed.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GradClipNormParams {
  uint count4[8];         // vec4s of each slot's tensor (0: slot unused)
  uint chunk4[8];         // vec4s per partial
  uint first_partial[8];  // where the slot's partials start
} p;

layout(binding = 0) buffer Partials { float partial[]; };
layout(binding = 1) uniform samplerBuffer Grad0;
#if SLOTS > 1
layout(binding = 2) uniform samplerBuffer Grad1;
layout(binding = 3) uniform samplerBuffer Grad2;
layout(binding = 4) uniform samplerBuffer Grad3;
layout(binding = 5) uniform samplerBuffer Grad4;
layout(binding = 6) uniform samplerBuffer Grad5;
layout(binding = 7) uniform samplerBuffer Grad6;
layout(binding = 8) uniform samplerBuffer Grad7;
#endif

vec4 gradAt(uint slot, int i) {
#if SLOTS > 1
  switch (slot) {
    case 0u: return texelFetch(Grad0, i);
    case 1u: return texelFetch(Grad1, i);
    case 2u: return texelFetch(Grad2, i);
    case 3u: return texelFetch(Grad3, i);
    case 4u: return texelFetch(Grad4, i);
    case 5u: return texelFetch(Grad5, i);
    case 6u: return texelFetch(Grad6, i);
    default: return texelFetch(Grad7, i);
  }
#else
  return texelFetch(Grad0, i);
#endif
}

void main() {
  uint slot = gl_WorkGroupID.x;
  uint j = logicalGroupY() * WG + gl_LocalInvocationID.x;
  uint begin = j * p.chunk4[slot];
  if (begin >= p.count4[slot]) return;
  uint end = min(begin + p.chunk4[slot], p.count4[slot]);
  vec4 acc = vec4(0);
  for (uint i = begin; i < end; ++i) {
    vec4 g = gradAt(slot, int(i));
    acc += g * g;
  }
  partial[p.first_partial[slot] + j] = (acc.x + acc.y) + (acc.z + acc.w);
}
