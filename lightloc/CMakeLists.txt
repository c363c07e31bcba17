# Each lightloc/<part>/ folder builds its own static library lightloc_<part> and appends it to
# the umbrella target: target_link_libraries(lightloc INTERFACE lightloc_<part>).
set(LIGHTLOC_PARTS "data;sim;model;train;localize;slam" CACHE STRING
    "lightloc/ parts to build (a developer may build a subset while others edit the rest)")
# A build folder configured before the simulator moved out of data/ (session 11) keeps the old path.
list(TRANSFORM LIGHTLOC_PARTS REPLACE "^data/sim$" "sim")
# parallel/ (the ranks of a training job) is always built: the trainers link it.
add_subdirectory(parallel)
foreach(part ${LIGHTLOC_PARTS})
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
