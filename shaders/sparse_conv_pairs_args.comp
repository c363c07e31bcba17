// The workgroup counts of the pair-list convolution's dispatches (ops/sparse/sparse_conv_pairs.cpp),
// from the pair list's offsets on the device: offset k gets ceil(pairs / TM) tiles, y folded into z
// past the device's limit (shaders/common.glsl, logicalGroupY). Exact grids matter on lavapipe,
// which hands each thread one contiguous range of a dispatch's workgroups: a grid padded with
// empty tiles leaves the busy ones to the first thread.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PairArgsParams {
  uint volume;    // kernel offsets
  uint tm;        // pairs per workgroup
  uint groups_x;  // workgroups across the output columns
  uint max_y;     // the device's maxComputeWorkGroupCount[1]
  uint stride;    // uints per args row
} p;

layout(binding = 0) readonly buffer Offsets { int offsets[]; };
layout(binding = 1) writeonly buffer Args { uint args[]; };

void main() {
  uint k = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (k >= p.volume) return;
  uint pairs = uint(max(offsets[k + 1] - offsets[k], 0));
  uint tiles = (pairs + p.tm - 1) / p.tm;
  uint y = min(tiles, p.max_y);
  uint z = y == 0u ? 0u : (tiles + y - 1) / y;
  args[k * p.stride + 0] = tiles == 0u ? 0u : p.groups_x;
  args[k * p.stride + 1] = y;
  args[k * p.stride + 2] = z;
}
