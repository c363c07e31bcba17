# lightloc_sim: the LiDAR simulator behind `lightloc simulate` (procedural street world along a
# real route, spinning-LiDAR models, Embree 3 ray casting). CPU only, like lightloc_data.
find_package(embree 3 REQUIRED)

add_library(lightloc_sim STATIC
  arc_path.cpp
  dataset_writer.cpp
  drive_plan.cpp
  embree_scene.cpp
  lidar_scanner.cpp
  object_meshes.cpp
  roadside_layout.cpp
  route_check.cpp
  route_file.cpp
  scene_config.cpp
  sensor_model.cpp
  simulation.cpp
  street_layout.cpp
  street_mesh.cpp
  traffic.cpp
  triangle_mesh.cpp
  world.cpp)
target_link_libraries(lightloc_sim PUBLIC lightloc_base lightloc_data embree)
# The shipped scenes (data/scenes/) are found through this path unless LIGHTLOC_SCENES_DIR is set.
target_compile_definitions(lightloc_sim PRIVATE LIGHTLOC_SCENES_DIR="${PROJECT_SOURCE_DIR}/data/scenes")
target_link_libraries(lightloc INTERFACE lightloc_sim)
