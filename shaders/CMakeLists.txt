# Every shader variant the library embeds (cmake/Shaders.cmake compiles and validates them).
lightloc_shader(elementwise SOURCE elementwise.comp)
lightloc_shader(reduce_cols SOURCE reduce_cols.comp)
lightloc_shader(reduce_rows SOURCE reduce_rows.comp)
lightloc_shader(gemm_nn SOURCE gemm.comp DEFINES TRANS_A=0 TRANS_B=0)
lightloc_shader(gemm_nt SOURCE gemm.comp DEFINES TRANS_A=0 TRANS_B=1)
lightloc_shader(gemm_tn SOURCE gemm.comp DEFINES TRANS_A=1 TRANS_B=0)
lightloc_shader(gemm_tiled_nn SOURCE gemm_tiled.comp DEFINES TRANS_A=0 TRANS_B=0)
lightloc_shader(gemm_tiled_nt SOURCE gemm_tiled.comp DEFINES TRANS_A=0 TRANS_B=1)
lightloc_shader(gemm_tiled_tn SOURCE gemm_tiled.comp DEFINES TRANS_A=1 TRANS_B=0)
lightloc_shader(gemm_tiled_reduce SOURCE gemm_tiled_reduce.comp)

# Shaders added by later operator folders register themselves here too.
file(GLOB LIGHTLOC_EXTRA_SHADER_LISTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.shaders.cmake)
foreach(list_file ${LIGHTLOC_EXTRA_SHADER_LISTS})
  include(${list_file})
endforeach()

lightloc_finish_shaders()
