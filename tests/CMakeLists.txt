# Shared test support: main(), the GPU fixture and small helpers (random data, comparisons).
file(GLOB LIGHTLOC_TEST_SUPPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(lightloc_test_support STATIC ${LIGHTLOC_TEST_SUPPORT_SOURCES})
target_link_libraries(lightloc_test_support PUBLIC lightloc GTest::gtest)
target_compile_definitions(lightloc_test_support PUBLIC
  LIGHTLOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# tests/ mirrors the source tree; each folder with a CMakeLists.txt builds one test executable.
foreach(dir runtime ops ops/sparse lightloc/data lightloc/model lightloc/train lightloc/localize lightloc/slam tools)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
