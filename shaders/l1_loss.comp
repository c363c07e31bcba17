// L1 regression loss (paper Eq. 1): per row l = sum over the columns of |pred - target|, the mean
// of l over rows, and d mean / d pred = sign(pred - target) / rows (0 where they are equal).
// Deterministic two-pass reduction: PASS 1 gives each invocation a fixed run of rows_per_invocation
// consecutive rows and stores the in-order sum of their losses as one partial; PASS 2 (one
// subgroup) lets each lane sum a fixed block of partials in order and combines the lanes with a
// fixed shuffle butterfly. The launcher keeps every lane under lavapipe's 65,535 loop iterations.
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;  // PASS 2: the subgroup size
layout(local_size_x_id = 0) in;

layout(push_constant) uniform L1LossParams {
  uint rows;
  uint cols;
  uint stride4;
  uint rows_per_invocation;
  uint partials;  // number of PASS 1 invocations
  uint flags;     // 1: write the gradient
} p;

#if PASS == 1
layout(binding = 0) uniform samplerBuffer Pred;
layout(binding = 1) uniform samplerBuffer Target;
layout(binding = 2) buffer RowLoss { float row_loss[]; };
layout(binding = 3) buffer Grad { vec4 grad[]; };
layout(binding = 4) buffer Partials { float partial[]; };

void main() {
  uint j = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (j >= p.partials) return;
  uint r0 = j * p.rows_per_invocation, r1 = min(r0 + p.rows_per_invocation, p.rows);
  float inv_rows = 1.0 / float(p.rows);
  bool want_grad = (p.flags & 1u) != 0u;
  float sum = 0.0;
  for (uint r = r0; r < r1; ++r) {
    vec4 acc = vec4(0);
    for (uint c4 = 0; c4 < p.stride4; ++c4) {
      uint k = r * p.stride4 + c4;
      vec4 d = texelFetch(Pred, int(k)) - texelFetch(Target, int(k));  // padding: 0 - 0
      acc += abs(d);
      if (want_grad) grad[k] = sign(d) * inv_rows;
    }
    float l = (acc.x + acc.y) + (acc.z + acc.w);
    row_loss[r] = l;
    sum += l;
  }
  partial[j] = sum;
}
#else
layout(binding = 0) buffer Partials { float partial[]; };
layout(binding = 1) buffer Mean { float mean_loss[]; };

void main() {
  uint lane = gl_LocalInvocationID.x, block = (p.partials + WG - 1u) / WG;
  float sum = 0.0;
  for (uint j = lane * block; j < min((lane + 1u) * block, p.partials); ++j) sum += partial[j];
  for (uint o = WG / 2u; o > 0u; o /= 2u) sum += subgroupShuffleXor(sum, o);
  if (lane == 0u) mean_loss[0] = sum / float(p.rows);
}
#endif
