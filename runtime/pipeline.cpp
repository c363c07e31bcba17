// Pipeline creation from embedded SPIR-V and the on-disk pipeline cache.
#include "runtime/pipeline.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "runtime/context.h"
#include "runtime/device_requirements.h"
#include "runtime/shader_registry.h"
#include "runtime/spirv_reflect.h"
#include "runtime/vk_check.h"

#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace lightloc::rt {

VkDescriptorType descriptorType(BindingKind kind) {
  switch (kind) {
    case BindingKind::Storage: return VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    case BindingKind::Uniform: return VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    default: return VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
  }
}

VkFormat texelFormat(BindingKind kind) {
  switch (kind) {
    case BindingKind::TexelVec4: return VK_FORMAT_R32G32B32A32_SFLOAT;
    case BindingKind::TexelFloat: return VK_FORMAT_R32_SFLOAT;
    case BindingKind::TexelUint: return VK_FORMAT_R32_UINT;
    case BindingKind::TexelInt: return VK_FORMAT_R32_SINT;
    case BindingKind::TexelUvec4: return VK_FORMAT_R32G32B32A32_UINT;
    case BindingKind::TexelIvec2: return VK_FORMAT_R32G32_SINT;
    default: return VK_FORMAT_UNDEFINED;
  }
}

uint32_t texelBytes(BindingKind kind) {
  switch (kind) {
    case BindingKind::TexelVec4:
    case BindingKind::TexelUvec4: return 16;
    case BindingKind::TexelIvec2: return 8;
    case BindingKind::TexelFloat:
    case BindingKind::TexelUint:
    case BindingKind::TexelInt: return 4;
    default: return 0;
  }
}

static std::string keyOf(const PipelineDesc& d) {
  std::string key = d.shader + "|" + std::to_string(d.push_constant_bytes) + "|";
  for (BindingKind b : d.bindings) key += std::to_string(static_cast<int>(b)) + ",";
  key += "|";
  for (uint32_t s : d.spec_constants) key += std::to_string(s) + ",";
  return key;
}

// The launcher's bindings and push-constant struct must match what the shader declares.
static void checkInterface(const PipelineDesc& desc, const ShaderInterface& iface) {
  const std::string who = "shader '" + desc.shader + "': ";
  if (iface.push_constant_bytes != desc.push_constant_bytes) {
    throw Error(who + "the GLSL push-constant block is " + std::to_string(iface.push_constant_bytes) +
                " bytes but the C++ struct is " + std::to_string(desc.push_constant_bytes));
  }
  if (iface.bindings.size() != desc.bindings.size()) {
    throw Error(who + "declares " + std::to_string(iface.bindings.size()) + " bindings, the launcher " +
                std::to_string(desc.bindings.size()));
  }
  for (uint32_t i = 0; i < desc.bindings.size(); ++i) {
    auto it = iface.bindings.find(i);
    if (it == iface.bindings.end() || it->second != descriptorType(desc.bindings[i])) {
      throw Error(who + "binding " + std::to_string(i) + " has a different type in GLSL than in the launcher");
    }
  }
}

// A shader with subgroup operations gets a required subgroup size and full subgroups; its
// workgroup must then be whole subgroups, which the launcher guarantees (checked here).
static bool needsFullSubgroups(const Context& context, const PipelineDesc& desc, const ShaderInterface& iface) {
  const DeviceFeatures& f = context.description().features;
  if (iface.subgroup_operations == 0 || !f.subgroup_size_control || !f.compute_full_subgroups) return false;
  const std::string who = "shader '" + desc.shader + "': ";
  if (const uint32_t lacking = iface.subgroup_operations & ~f.subgroup_operations) {
    throw DeviceError(who + "device '" + context.description().name + "' lacks subgroup operations " +
                      subgroupOperationNames(lacking));
  }
  const uint32_t sg = context.limits().subgroup_size;
  const uint32_t x = workgroupSize(iface, 0, desc.spec_constants);
  const uint32_t total =
      x * workgroupSize(iface, 1, desc.spec_constants) * workgroupSize(iface, 2, desc.spec_constants);
  if (x % sg != 0) {
    throw Error(who + "workgroup width " + std::to_string(x) + " is not a multiple of the subgroup size " +
                std::to_string(sg) + " (a launcher bug)");
  }
  if (f.max_compute_workgroup_subgroups && total > uint64_t(f.max_compute_workgroup_subgroups) * sg) {
    throw DeviceError(who + "workgroup of " + std::to_string(total) + " invocations exceeds " +
                      std::to_string(f.max_compute_workgroup_subgroups) + " subgroups of " + std::to_string(sg) +
                      " on device '" + context.description().name + "'");
  }
  return true;
}

std::string PipelineCache::cacheFile() const {
  const std::string& dir = context_.options().pipeline_cache;
  if (dir.empty() || dir == "off" || dir == "0") return "";
  const auto& d = context_.description();
  char uuid[2 * VK_UUID_SIZE + 1];
  for (uint32_t i = 0; i < VK_UUID_SIZE; ++i) std::snprintf(uuid + 2 * i, 3, "%02x", d.pipeline_cache_uuid[i]);
  char ids[32];
  std::snprintf(ids, sizeof(ids), "%04x-%04x", d.vendor_id, d.device_id);
  return (std::filesystem::path(dir) / ("pipelines-" + std::string(ids) + "-" + uuid + ".bin")).string();
}

PipelineCache::PipelineCache(Context& context) : context_(context) {
  std::vector<char> data;
  const std::string file = cacheFile();
  if (!file.empty()) {
    std::ifstream in(file, std::ios::binary);
    if (in) data.assign(std::istreambuf_iterator<char>(in), {});
  }
  VkPipelineCacheCreateInfo info{VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO};
  info.initialDataSize = data.size();
  info.pInitialData = data.empty() ? nullptr : data.data();
  // A stale or foreign cache is ignored by the driver (its header names the device and driver).
  if (vkCreatePipelineCache(context.device(), &info, nullptr, &vk_cache_) != VK_SUCCESS) {
    info.initialDataSize = 0;
    info.pInitialData = nullptr;
    LL_VK_CHECK(vkCreatePipelineCache(context.device(), &info, nullptr, &vk_cache_));
  }
}

PipelineCache::~PipelineCache() {
  VkDevice dev = context_.device();
  const std::string file = cacheFile();
  if (!file.empty() && !pipelines_.empty()) {
    size_t size = 0;
    if (vkGetPipelineCacheData(dev, vk_cache_, &size, nullptr) == VK_SUCCESS && size > 0) {
      std::vector<char> data(size);
      if (vkGetPipelineCacheData(dev, vk_cache_, &size, data.data()) == VK_SUCCESS) {
        std::error_code ec;
        std::filesystem::create_directories(std::filesystem::path(file).parent_path(), ec);
        try {
          writeFileAtomically(file, std::string_view(data.data(), size));
        } catch (const Error&) {
          // A cache is an optimisation: never fatal, least of all in a destructor.
        }
      }
    }
  }
  for (auto& [key, p] : pipelines_) {
    vkDestroyPipeline(dev, p->pipeline, nullptr);
    vkDestroyPipelineLayout(dev, p->layout, nullptr);
    vkDestroyDescriptorSetLayout(dev, p->set_layout, nullptr);
  }
  vkDestroyPipelineCache(dev, vk_cache_, nullptr);
}

const Pipeline& PipelineCache::get(const PipelineDesc& desc) {
  std::lock_guard<std::mutex> lock(mutex_);
  const std::string key = keyOf(desc);
  if (auto it = pipelines_.find(key); it != pipelines_.end()) return *it->second;

  if (desc.push_constant_bytes > context_.limits().max_push_constants) {
    throw Error("shader '" + desc.shader + "' needs " + std::to_string(desc.push_constant_bytes) +
                " bytes of push constants; the device allows " + std::to_string(context_.limits().max_push_constants));
  }
  const EmbeddedShader& shader = findShader(desc.shader);
  const ShaderInterface iface = reflectShader(shader.code, shader.words, desc.shader);
  checkInterface(desc, iface);
  const bool full_subgroups = needsFullSubgroups(context_, desc, iface);
  VkDevice dev = context_.device();
  auto p = std::make_unique<Pipeline>();
  p->desc = desc;

  std::vector<VkDescriptorSetLayoutBinding> bindings;
  for (uint32_t i = 0; i < desc.bindings.size(); ++i) {
    VkDescriptorSetLayoutBinding b{};
    b.binding = i;
    b.descriptorType = descriptorType(desc.bindings[i]);
    b.descriptorCount = 1;
    b.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    bindings.push_back(b);
  }
  VkDescriptorSetLayoutCreateInfo set_info{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  set_info.bindingCount = static_cast<uint32_t>(bindings.size());
  set_info.pBindings = bindings.data();
  LL_VK_CHECK(vkCreateDescriptorSetLayout(dev, &set_info, nullptr, &p->set_layout));

  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc.push_constant_bytes};
  VkPipelineLayoutCreateInfo layout_info{VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO};
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &p->set_layout;
  layout_info.pushConstantRangeCount = desc.push_constant_bytes ? 1 : 0;
  layout_info.pPushConstantRanges = desc.push_constant_bytes ? &range : nullptr;
  LL_VK_CHECK(vkCreatePipelineLayout(dev, &layout_info, nullptr, &p->layout));

  VkShaderModuleCreateInfo module_info{VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO};
  module_info.codeSize = shader.words * sizeof(uint32_t);
  module_info.pCode = shader.code;
  VkShaderModule module = VK_NULL_HANDLE;
  LL_VK_CHECK(vkCreateShaderModule(dev, &module_info, nullptr, &module));

  std::vector<VkSpecializationMapEntry> entries;
  for (uint32_t i = 0; i < desc.spec_constants.size(); ++i) {
    entries.push_back({i, i * static_cast<uint32_t>(sizeof(uint32_t)), sizeof(uint32_t)});
  }
  VkSpecializationInfo spec{};
  spec.mapEntryCount = static_cast<uint32_t>(entries.size());
  spec.pMapEntries = entries.data();
  spec.dataSize = desc.spec_constants.size() * sizeof(uint32_t);
  spec.pData = desc.spec_constants.data();

  VkComputePipelineCreateInfo info{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  info.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  info.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  info.stage.module = module;
  info.stage.pName = "main";
  info.stage.pSpecializationInfo = entries.empty() ? nullptr : &spec;
  // Subgroup shaders run as whole subgroups of the size the launchers tiled for (limits().subgroup_size).
  VkPipelineShaderStageRequiredSubgroupSizeCreateInfo required{
      VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_REQUIRED_SUBGROUP_SIZE_CREATE_INFO};
  if (full_subgroups) {
    required.requiredSubgroupSize = context_.limits().subgroup_size;
    info.stage.pNext = &required;
    info.stage.flags = VK_PIPELINE_SHADER_STAGE_CREATE_REQUIRE_FULL_SUBGROUPS_BIT;
  }
  info.layout = p->layout;
  VkResult r = vkCreateComputePipelines(dev, vk_cache_, 1, &info, nullptr, &p->pipeline);
  vkDestroyShaderModule(dev, module, nullptr);
  checkVk(r, ("vkCreateComputePipelines for shader '" + desc.shader + "'").c_str());
  const Pipeline& ref = *p;
  pipelines_.emplace(key, std::move(p));
  return ref;
}

}  // namespace lightloc::rt
