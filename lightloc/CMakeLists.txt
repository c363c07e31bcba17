# Each lightloc/<part>/ folder builds its own static library lightloc_<part> and appends it to
# the umbrella target: target_link_libraries(lightloc INTERFACE lightloc_<part>).
foreach(part data data/sim model train localize slam)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
