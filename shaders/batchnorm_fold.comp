// Folds an inference BatchNorm into the Linear before it: with s = gamma / sqrt(running_var + eps),
//   part 0: W'[r][:] = s[r] * W[r][:]                      (one lane per vec4 of W)
//   part 1: b'[r] = s[r] * (b[r] - running_mean[r]) + beta[r]  (one lane per vec4 of b')
// The padding of W and of the 1 x out vectors is zero, so it stays zero.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform BatchNormFoldParams {
  uint count4;    // vec4 elements of the part's output
  uint stride4;   // vec4 per row of W
  uint part;      // 0: weights, 1: bias
  uint has_bias;  // the Linear has a bias (else b = 0)
  float eps;
} p;

layout(binding = 0) uniform samplerBuffer W;
layout(binding = 1) uniform samplerBuffer Bias;
layout(binding = 2) uniform samplerBuffer Gamma;
layout(binding = 3) uniform samplerBuffer Beta;
layout(binding = 4) uniform samplerBuffer RunningMean;
layout(binding = 5) uniform samplerBuffer RunningVar;
layout(binding = 6) buffer FoldedW { vec4 folded_w[]; };
layout(binding = 7) buffer FoldedBias { vec4 folded_bias[]; };

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  if (p.part == 0u) {
    uint row = i / p.stride4;
    float s = texelFetch(Gamma, int(row / 4))[row % 4] / sqrt(texelFetch(RunningVar, int(row / 4))[row % 4] + p.eps);
    folded_w[i] = s * texelFetch(W, int(i));
  } else {
    vec4 s = texelFetch(Gamma, int(i)) / sqrt(texelFetch(RunningVar, int(i)) + p.eps);
    vec4 b = p.has_bias != 0u ? texelFetch(Bias, int(i)) : vec4(0);
    folded_bias[i] = s * (b - texelFetch(RunningMean, int(i))) + texelFetch(Beta, int(i));
  }
}
