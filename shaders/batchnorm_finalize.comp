// BatchNorm statistics of one batch, one lane per vec4 of features. Writes Stats (4 rows: mean,
// invstd, scale = gamma * invstd, shift = beta - mean * scale); padding columns are written 0.
//   training: mean and biased variance from the column sums; the running statistics move by
//             `momentum` towards the mean and the UNBIASED variance, as PyTorch does.
//   inference: mean and variance are the running statistics (Sum and SqSum are not read).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform BatchNormFinalizeParams {
  uint stride4;    // vec4 per feature row
  uint cols;       // features
  float count;     // rows of the batch
  float momentum;
  float eps;
  uint training;
} p;

layout(binding = 0) uniform samplerBuffer Sum;    // column sums of x
layout(binding = 1) uniform samplerBuffer SqSum;  // column sums of (x - mean)^2
layout(binding = 2) uniform samplerBuffer Gamma;
layout(binding = 3) uniform samplerBuffer Beta;
layout(binding = 4) buffer RunningMean { vec4 running_mean[]; };
layout(binding = 5) buffer RunningVar { vec4 running_var[]; };
layout(binding = 6) buffer Stats { vec4 stats[]; };

void main() {
  uint n4 = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (n4 >= p.stride4) return;
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols));
  vec4 mean, var;
  if (p.training != 0u) {
    mean = texelFetch(Sum, int(n4)) / p.count;
    vec4 sq = texelFetch(SqSum, int(n4));
    var = sq / p.count;
    vec4 unbiased = sq / (p.count - 1.0);
    running_mean[n4] = mix(vec4(0), (1.0 - p.momentum) * running_mean[n4] + p.momentum * mean, valid);
    running_var[n4] = mix(vec4(0), (1.0 - p.momentum) * running_var[n4] + p.momentum * unbiased, valid);
  } else {
    mean = running_mean[n4];
    var = running_var[n4];
  }
  vec4 invstd = 1.0 / sqrt(var + p.eps);
  vec4 scale = texelFetch(Gamma, int(n4)) * invstd;
  stats[n4] = mix(vec4(0), mean, valid);
  stats[p.stride4 + n4] = mix(vec4(0), invstd, valid);
  stats[2 * p.stride4 + n4] = mix(vec4(0), scale, valid);
  stats[3 * p.stride4 + n4] = mix(vec4(0), texelFetch(Beta, int(n4)) - mean * scale, valid);
}
