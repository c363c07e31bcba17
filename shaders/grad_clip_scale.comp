// Global gradient-norm clipping, pass 3 (optional; AdamW can fuse it): grad *= factor in place for
// up to SLOTS tensors per dispatch; workgroup column x is the slot, logical row y the vec4 block.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GradClipScaleParams {
  uint count4[8];  // vec4s of each slot's tensor (0: slot unused)
} p;

layout(binding = 0) uniform samplerBuffer State;  // [norm, factor]
#define GRAD_SLOT(i, b) layout(binding = b) buffer Grad##i { vec4 grad##i[]; };
GRAD_SLOT(0, 1)
#if SLOTS > 1
GRAD_SLOT(1, 2)
GRAD_SLOT(2, 3)
GRAD_SLOT(3, 4)
GRAD_SLOT(4, 5)
GRAD_SLOT(5, 6)
GRAD_SLOT(6, 7)
GRAD_SLOT(7, 8)
#endif

void main() {
  uint slot = gl_WorkGroupID.x;
  uint i = logicalGroupY() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4[slot]) return;
  float factor = texelFetch(State, 1).x;
  switch (slot) {
    case 0u: grad0[i] *= factor; break;
#if SLOTS > 1
    case 1u: grad1[i] *= factor; break;
    case 2u: grad2[i] *= factor; break;
    case 3u: grad3[i] *= factor; break;
    case 4u: grad4[i] *= factor; break;
    case 5u: grad5[i] *= factor; break;
    case 6u: grad6[i] *= factor; break;
    default: grad7[i] *= factor; break;
#endif
  }
}
