# Each lightloc/<part>/ folder (data, model, train, localize, slam) adds its sources to the
# `lightloc` library in its own CMakeLists.txt; folders are picked up when they exist.
foreach(part data model train localize slam)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
