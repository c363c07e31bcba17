// Softmax cross-entropy with label smoothing eps (paper Eq. 2), as PyTorch's
// CrossEntropyLoss(label_smoothing=eps) with mean reduction:
//   loss_r = (1 - eps) * (lse_r - z_r[y_r]) + eps * (lse_r - mean_c z_r[c]),  lse = log sum exp z
//   d mean / d z_r[c] = (softmax_r[c] - (1 - eps) * [c == y_r] - eps / K) / rows
// plus the number of rows whose argmax (first index on ties) equals the label. A label outside
// [0, K) makes the loss NaN (so training notices) and gives its row a zero gradient.
// Deterministic two-pass reduction as in l1_loss.comp: PASS 1 sums fixed runs of rows, PASS 2 (one
// subgroup) sums fixed blocks of partials per lane and combines the lanes with a fixed butterfly.
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;  // PASS 2: the subgroup size
layout(local_size_x_id = 0) in;

layout(push_constant) uniform CrossEntropyParams {
  uint rows;
  uint cols;  // classes K
  uint stride4;
  uint rows_per_invocation;
  uint partials;
  uint flags;  // 1: write the gradient
  float smoothing;
} p;

struct Partial {
  float loss;
  uint correct;
};

#if PASS == 1
layout(binding = 0) uniform samplerBuffer Logits;
layout(binding = 1) uniform isamplerBuffer Labels;
layout(binding = 2) buffer Grad { vec4 grad[]; };
layout(binding = 3) buffer Partials { Partial partial[]; };

float logitAt(uint r, uint c) { return texelFetch(Logits, int(r * p.stride4 + c / 4u))[c % 4u]; }

void main() {
  uint j = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (j >= p.partials) return;
  uint r0 = j * p.rows_per_invocation, r1 = min(r0 + p.rows_per_invocation, p.rows);
  float inv_rows = 1.0 / float(p.rows), k = float(p.cols);
  float keep = 1.0 - p.smoothing, spread = p.smoothing / k;
  bool want_grad = (p.flags & 1u) != 0u;
  float sum = 0.0;
  uint correct = 0u;
  for (uint r = r0; r < r1; ++r) {
    float zmax = logitAt(r, 0u);
    uint arg = 0u;
    for (uint c = 1u; c < p.cols; ++c) {
      float z = logitAt(r, c);
      if (z > zmax) { zmax = z; arg = c; }
    }
    float sum_exp = 0.0, sum_z = 0.0;
    for (uint c4 = 0; c4 < p.stride4; ++c4) {
      vec4 z = texelFetch(Logits, int(r * p.stride4 + c4));
      bvec4 valid = lessThan(uvec4(c4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols));
      vec4 e = mix(vec4(0), exp(z - zmax), valid);
      sum_exp += (e.x + e.y) + (e.z + e.w);
      sum_z += (z.x + z.y) + (z.z + z.w);  // padding is zero
    }
    float lse = zmax + log(sum_exp);
    int label = texelFetch(Labels, int(r)).x;
    bool label_ok = label >= 0 && label < int(p.cols);
    float loss = uintBitsToFloat(0x7fc00000u);  // NaN for a bad label
    if (label_ok) {
      loss = keep * (lse - logitAt(r, uint(label))) + p.smoothing * (lse - sum_z / k);
      correct += arg == uint(label) ? 1u : 0u;
    }
    sum += loss;
    if (want_grad) {
      for (uint c4 = 0; c4 < p.stride4; ++c4) {
        vec4 z = texelFetch(Logits, int(r * p.stride4 + c4));
        uvec4 c = uvec4(c4 * 4) + uvec4(0, 1, 2, 3);
        vec4 target = vec4(spread) + mix(vec4(0), vec4(keep), equal(c, uvec4(uint(label))));
        vec4 g = (exp(z - lse) - target) * inv_rows;
        grad[r * p.stride4 + c4] = label_ok ? mix(vec4(0), g, lessThan(c, uvec4(p.cols))) : vec4(0);
      }
    }
  }
  partial[j] = Partial(sum, correct);
}
#else
layout(binding = 0) buffer Partials { Partial partial[]; };
layout(binding = 1) buffer Loss { float mean_loss[]; };
layout(binding = 2) buffer Correct { uint correct_count[]; };

void main() {
  uint lane = gl_LocalInvocationID.x, block = (p.partials + WG - 1u) / WG;
  float sum = 0.0;
  uint correct = 0u;
  for (uint j = lane * block; j < min((lane + 1u) * block, p.partials); ++j) {
    sum += partial[j].loss;
    correct += partial[j].correct;
  }
  for (uint o = WG / 2u; o > 0u; o /= 2u) {
    sum += subgroupShuffleXor(sum, o);
    correct += subgroupShuffleXor(correct, o);
  }
  if (lane == 0u) {
    mean_loss[0] = sum / float(p.rows);
    correct_count[0] = correct;
  }
}
#endif
