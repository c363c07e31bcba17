// Global gradient-norm clipping, pass 2 (one subgroup): norm = sqrt(sum of all partials), each lane
// summing a fixed block in order and the lanes combined by a fixed shuffle butterfly; then
// factor = min(1, max_norm / (norm + 1e-6)) as torch.nn.utils.clip_grad_norm_. Writes
// state = [norm, factor] for the scale pass or the fused AdamW update (no host round trip).
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 8;  // the subgroup size
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GradClipFinishParams {
  uint partials;
  float max_norm;
} p;

layout(binding = 0) buffer Partials { float partial[]; };
layout(binding = 1) buffer State { float state[]; };  // [norm, factor]

void main() {
  uint lane = gl_LocalInvocationID.x, block = (p.partials + WG - 1u) / WG;
  float sum = 0.0;
  for (uint j = lane * block; j < min((lane + 1u) * block, p.partials); ++j) sum += partial[j];
  for (uint o = WG / 2u; o > 0u; o /= 2u) sum += subgroupShuffleXor(sum, o);
  if (lane == 0u) {
    float norm = sqrt(sum);
    state[0] = norm;
    state[1] = min(1.0, p.max_norm / (norm + 1e-6));
  }
}
