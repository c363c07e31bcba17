// Walks the SPIR-V instruction stream once, collecting types, decorations and variables.
#include "runtime/spirv_reflect.h"

#include "base/error.h"

#include <algorithm>
#include <functional>
#include <unordered_map>
#include <vector>

namespace lightloc::rt {

namespace {

enum Op : uint32_t {
  OpExecutionMode = 16,
  OpCapability = 17,
  OpSpecConstant = 50,
  OpSpecConstantComposite = 51,
  OpTypeInt = 21,
  OpTypeFloat = 22,
  OpTypeVector = 23,
  OpTypeMatrix = 24,
  OpTypeImage = 25,
  OpTypeSampledImage = 27,
  OpTypeArray = 28,
  OpTypeRuntimeArray = 29,
  OpTypeStruct = 30,
  OpTypePointer = 32,
  OpConstant = 43,
  OpVariable = 59,
  OpDecorate = 71,
  OpMemberDecorate = 72,
};
enum Decoration : uint32_t {
  SpecId = 1,
  BuiltIn = 11,
  Block = 2,
  BufferBlock = 3,
  ArrayStride = 6,
  Binding = 33,
  DescriptorSet = 34,
  Offset = 35
};
enum StorageClass : uint32_t { UniformConstant = 0, Uniform = 2, PushConstant = 9, StorageBuffer = 12 };
constexpr uint32_t kDimBuffer = 5;
constexpr uint32_t kBuiltInWorkgroupSize = 25, kExecutionModeLocalSize = 17;

// The subgroup operation class (VkSubgroupFeatureFlagBits) a GroupNonUniform* capability needs.
uint32_t subgroupBit(uint32_t capability) {
  switch (capability) {
    case 61: return VK_SUBGROUP_FEATURE_BASIC_BIT;
    case 62: return VK_SUBGROUP_FEATURE_VOTE_BIT;
    case 63: return VK_SUBGROUP_FEATURE_ARITHMETIC_BIT;
    case 64: return VK_SUBGROUP_FEATURE_BALLOT_BIT;
    case 65: return VK_SUBGROUP_FEATURE_SHUFFLE_BIT;
    case 66: return VK_SUBGROUP_FEATURE_SHUFFLE_RELATIVE_BIT;
    case 67: return VK_SUBGROUP_FEATURE_CLUSTERED_BIT;
    case 68: return VK_SUBGROUP_FEATURE_QUAD_BIT;
    default: return 0;
  }
}

struct Type {
  uint32_t op = 0;
  std::vector<uint32_t> operands;  // the instruction's words after the result id
};

}  // namespace

ShaderInterface reflectShader(const uint32_t* words, size_t count, const std::string& name) {
  if (count < 5 || words[0] != 0x07230203u) throw Error("shader '" + name + "' is not SPIR-V");
  std::unordered_map<uint32_t, Type> types;
  std::unordered_map<uint32_t, uint32_t> constants, binding, set, array_stride;
  std::unordered_map<uint32_t, std::unordered_map<uint32_t, uint32_t>> member_offset;
  std::unordered_map<uint32_t, bool> block, buffer_block;
  struct Var {
    uint32_t type, storage, id;
  };
  std::vector<Var> vars;
  ShaderInterface out;
  std::unordered_map<uint32_t, uint32_t> spec_id, spec_default, builtin;
  std::unordered_map<uint32_t, std::vector<uint32_t>> composites;

  for (size_t i = 5; i < count;) {
    const uint32_t len = words[i] >> 16, op = words[i] & 0xffffu;
    if (len == 0 || i + len > count) throw Error("shader '" + name + "': truncated SPIR-V");
    const uint32_t* w = words + i;
    switch (op) {
      case OpTypeInt:
      case OpTypeFloat:
      case OpTypeVector:
      case OpTypeMatrix:
      case OpTypeImage:
      case OpTypeSampledImage:
      case OpTypeArray:
      case OpTypeRuntimeArray:
      case OpTypeStruct:
      case OpTypePointer: types[w[1]] = {op, std::vector<uint32_t>(w + 2, w + len)}; break;
      case OpConstant:
        if (len >= 4) constants[w[2]] = w[3];
        break;
      case OpSpecConstant:
        if (len >= 4) spec_default[w[2]] = w[3];
        break;
      case OpSpecConstantComposite: composites[w[2]] = std::vector<uint32_t>(w + 3, w + len); break;
      case OpCapability:
        if (len >= 2) {
          out.capabilities.push_back(w[1]);
          out.subgroup_operations |= subgroupBit(w[1]);
        }
        break;
      case OpExecutionMode:
        if (len >= 6 && w[2] == kExecutionModeLocalSize) {
          for (int d = 0; d < 3; ++d) out.local_size[d] = w[3 + d];
        }
        break;
      case OpVariable: vars.push_back({w[1], w[3], w[2]}); break;
      case OpDecorate:
        if (w[2] == Binding) binding[w[1]] = w[3];
        if (w[2] == DescriptorSet) set[w[1]] = w[3];
        if (w[2] == Block) block[w[1]] = true;
        if (w[2] == BufferBlock) buffer_block[w[1]] = true;
        if (w[2] == ArrayStride) array_stride[w[1]] = w[3];
        if (w[2] == SpecId) spec_id[w[1]] = w[3];
        if (w[2] == BuiltIn) builtin[w[1]] = w[3];
        break;
      case OpMemberDecorate:
        if (w[3] == Offset) member_offset[w[1]][w[2]] = w[4];
        break;
      default: break;
    }
    i += len;
  }

  // Byte size of a scalar, vector or fixed array type (enough for push-constant blocks).
  std::function<uint32_t(uint32_t)> sizeOf = [&](uint32_t id) -> uint32_t {
    const Type& t = types.at(id);
    switch (t.op) {
      case OpTypeInt:
      case OpTypeFloat: return t.operands[0] / 8;
      case OpTypeVector: return t.operands[1] * sizeOf(t.operands[0]);
      case OpTypeArray: return constants.at(t.operands[1]) * array_stride.at(id);
      default: throw Error("shader '" + name + "': unsupported type in a push-constant block");
    }
  };

  // A WorkgroupSize built-in (local_size_*_id) overrides the LocalSize execution mode.
  for (const auto& [id, parts] : composites) {
    auto b = builtin.find(id);
    if (b == builtin.end() || b->second != kBuiltInWorkgroupSize || parts.size() != 3) continue;
    for (int d = 0; d < 3; ++d) {
      if (auto c = constants.find(parts[d]); c != constants.end()) out.local_size[d] = c->second;
      if (auto c = spec_default.find(parts[d]); c != spec_default.end()) {
        out.local_size[d] = c->second;
        if (auto sid = spec_id.find(parts[d]); sid != spec_id.end())
          out.local_size_spec_id[d] = static_cast<int32_t>(sid->second);
      }
    }
  }

  for (const Var& v : vars) {
    if (!types.count(v.type) || types[v.type].op != OpTypePointer) continue;
    const uint32_t pointee = types[v.type].operands[1];
    if (v.storage == PushConstant) {
      const Type& s = types.at(pointee);
      for (uint32_t m = 0; m < s.operands.size(); ++m) {
        out.push_constant_bytes = std::max(out.push_constant_bytes, member_offset[pointee][m] + sizeOf(s.operands[m]));
      }
      continue;
    }
    if (!binding.count(v.id)) continue;
    if (set.count(v.id) && set[v.id] != 0) throw Error("shader '" + name + "' uses a descriptor set other than 0");
    VkDescriptorType type;
    uint32_t inner = pointee;
    while (types.count(inner) && (types[inner].op == OpTypeArray || types[inner].op == OpTypeRuntimeArray)) {
      inner = types[inner].operands[0];
    }
    const Type& t = types.at(inner);
    if (v.storage == StorageBuffer || (v.storage == Uniform && buffer_block[inner])) {
      type = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    } else if (v.storage == Uniform && block[inner]) {
      type = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    } else if (v.storage == UniformConstant && t.op == OpTypeSampledImage &&
               types.at(t.operands[0]).operands[1] == kDimBuffer) {
      type = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
    } else if (v.storage == UniformConstant && t.op == OpTypeImage && t.operands[1] == kDimBuffer) {
      type = VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
    } else {
      throw Error("shader '" + name + "': unsupported resource at binding " + std::to_string(binding[v.id]));
    }
    out.bindings[binding[v.id]] = type;
  }
  return out;
}

uint32_t workgroupSize(const ShaderInterface& iface, int dim, const std::vector<uint32_t>& spec_constants) {
  const int32_t id = iface.local_size_spec_id[dim];
  if (id >= 0 && static_cast<size_t>(id) < spec_constants.size()) return spec_constants[id];
  return iface.local_size[dim];
}

}  // namespace lightloc::rt
