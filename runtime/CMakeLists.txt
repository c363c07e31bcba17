# runtime/: Vulkan devices, memory, pipelines, command streams and sync. Knows nothing of ML.
add_library(lightloc_runtime STATIC
  allocator.cpp
  host_pages.cpp
  memory_types.cpp
  memory_budget.cpp
  barrier.cpp
  buffer.cpp
  context.cpp
  context_adopt.cpp
  device_info.cpp
  device_requirements.cpp
  env.cpp
  kernel_profile.cpp
  lavapipe_width.cpp
  pipeline.cpp
  shader_registry.cpp
  spirv_reflect.cpp
  stream.cpp
  transfer.cpp
  vk_check.cpp)
target_link_libraries(lightloc_runtime PUBLIC lightloc_headers Vulkan::Vulkan lightloc_shaders)
target_link_libraries(lightloc INTERFACE lightloc_runtime)
