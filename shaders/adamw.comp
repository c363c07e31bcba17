// AdamW (PyTorch semantics, decoupled weight decay) fused over up to SLOTS parameter tensors per
// dispatch; workgroup column x is the slot, logical row y the vec4 block. Per element:
//   g = grad * clip_factor                          (fused global-norm clipping, 1 without it)
//   p *= 1 - lr * weight_decay
//   m += (1 - beta1) * (g - m)                      (exp_avg.lerp_)
//   v = beta2 * v + (1 - beta2) * g * g
//   p -= lr / bias_correction1 * m / (sqrt(v) / sqrt(bias_correction2) + eps)
// Hyper-parameters come from a uniform buffer that the host rewrites before each step, so the
// recorded commands read the current learning rate and bias corrections when they execute.
// Padding stays zero: g = m = v = p = 0 there gives p = 0.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform AdamWParams {
  uint count4[8];  // vec4s of each slot's tensor (0: slot unused)
} p;

layout(binding = 0) uniform AdamWHyper {
  float lr;
  float beta1;
  float beta2;
  float eps;
  float weight_decay;
  float bias_correction1;       // 1 - beta1^step
  float bias_correction2_sqrt;  // sqrt(1 - beta2^step)
  float step;                   // for inspection only
} h;
layout(binding = 1) uniform samplerBuffer ClipState;  // [norm, factor]

#define PARAM_SLOT(i, b)                                              \
  layout(binding = b) buffer Param##i { vec4 param##i[]; };           \
  layout(binding = b + 1) uniform samplerBuffer Grad##i;              \
  layout(binding = b + 2) buffer FirstMoment##i { vec4 m##i[]; };     \
  layout(binding = b + 3) buffer SecondMoment##i { vec4 v##i[]; };
PARAM_SLOT(0, 2)
#if SLOTS > 1
PARAM_SLOT(1, 6)
PARAM_SLOT(2, 10)
PARAM_SLOT(3, 14)
PARAM_SLOT(4, 18)
PARAM_SLOT(5, 22)
PARAM_SLOT(6, 26)
PARAM_SLOT(7, 30)
#endif

void update(inout vec4 w, vec4 g, inout vec4 m, inout vec4 v) {
  g *= texelFetch(ClipState, 1).x;
  w *= 1.0 - h.lr * h.weight_decay;
  m += (1.0 - h.beta1) * (g - m);
  v = h.beta2 * v + (1.0 - h.beta2) * g * g;
  vec4 denom = sqrt(v) / h.bias_correction2_sqrt + h.eps;
  w -= (h.lr / h.bias_correction1) * m / denom;
}

#define UPDATE(i) update(param##i[e], texelFetch(Grad##i, int(e)), m##i[e], v##i[e])

void main() {
  uint slot = gl_WorkGroupID.x;
  uint e = logicalGroupY() * WG + gl_LocalInvocationID.x;
  if (e >= p.count4[slot]) return;
  switch (slot) {
    case 0u: UPDATE(0); break;
#if SLOTS > 1
    case 1u: UPDATE(1); break;
    case 2u: UPDATE(2); break;
    case 3u: UPDATE(3); break;
    case 4u: UPDATE(4); break;
    case 5u: UPDATE(5); break;
    case 6u: UPDATE(6); break;
    default: UPDATE(7); break;
#endif
  }
}
