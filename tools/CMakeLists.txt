find_package(CLI11 REQUIRED)
# The CLI: main.cpp plus every commands/*_command.cpp (each registers itself).
file(GLOB LIGHTLOC_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/lightloc/commands/*.cpp)
add_executable(lightloc_cli lightloc/main.cpp lightloc/progress_bar.cpp lightloc/rank_job.cpp lightloc/sequence_options.cpp ${LIGHTLOC_COMMAND_SOURCES})
set_target_properties(lightloc_cli PROPERTIES OUTPUT_NAME lightloc RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
target_link_libraries(lightloc_cli PRIVATE lightloc lightloc_headers CLI11::CLI11)
# The shipped data (demo encoder, scenes) for defaults.
target_compile_definitions(lightloc_cli PRIVATE LIGHTLOC_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()
