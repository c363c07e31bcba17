// Compute pipelines built from embedded SPIR-V, specialized per device, and cached: in memory by
// (shader, specialization constants) and on disk through a VkPipelineCache (LIGHTLOC_PIPELINE_CACHE).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace lightloc::rt {

class Context;

// How a shader binding is declared in GLSL; the runtime creates the matching descriptor.
enum class BindingKind {
  Storage,     // buffer { ... }           storage buffer, read/write
  TexelVec4,   // uniform samplerBuffer    RGBA32F texels (bulk float reads, fast on lavapipe)
  TexelFloat,  // uniform samplerBuffer    R32F texels
  TexelUint,   // uniform usamplerBuffer   R32UI texels
  TexelInt,    // uniform isamplerBuffer   R32I texels
  TexelUvec4,  // uniform usamplerBuffer   RGBA32UI texels
  TexelIvec2,  // uniform isamplerBuffer   RG32I texels (pairs of indices in one fetch)
  Uniform,     // uniform { ... }          small uniform buffer (per-step values)
};

// Everything that identifies a pipeline.
struct PipelineDesc {
  std::string shader;                    // name in shaders/CMakeLists.txt
  std::vector<BindingKind> bindings;     // binding i of set 0
  uint32_t push_constant_bytes = 0;      // size of the push-constant block (<= 128)
  std::vector<uint32_t> spec_constants;  // values of constant_id 0, 1, ... (tile and workgroup sizes)
};

// One compute pipeline with its layouts; owned by the PipelineCache.
struct Pipeline {
  PipelineDesc desc;
  VkDescriptorSetLayout set_layout = VK_NULL_HANDLE;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkPipeline pipeline = VK_NULL_HANDLE;
};

// Descriptor type used for a binding kind.
VkDescriptorType descriptorType(BindingKind kind);
// Texel format used for a texel binding kind (VK_FORMAT_UNDEFINED for buffers).
VkFormat texelFormat(BindingKind kind);
// Bytes per texel of a texel binding kind (0 for buffers).
uint32_t texelBytes(BindingKind kind);

class PipelineCache {
 public:
  // Loads the on-disk cache for the context's device, when enabled.
  explicit PipelineCache(Context& context);
  // Writes the on-disk cache (atomically) and destroys every pipeline.
  ~PipelineCache();
  PipelineCache(const PipelineCache&) = delete;
  PipelineCache& operator=(const PipelineCache&) = delete;

  // Returns the pipeline for `desc`, creating it on first use; the reference stays valid.
  const Pipeline& get(const PipelineDesc& desc);

 private:
  std::string cacheFile() const;

  Context& context_;
  VkPipelineCache vk_cache_ = VK_NULL_HANDLE;
  std::map<std::string, std::unique_ptr<Pipeline>> pipelines_;
  std::mutex mutex_;
};

}  // namespace lightloc::rt
