# lightloc_nn: the network layer on the operators: Module and Parameter (ops/nn/module.h), the
# layers (linear, residual blocks), the flat parameter arena and the learning-rate schedule. It
# uses ops/ and ops/ never uses it (the linker enforces it: lightloc_ops does not link this).
file(GLOB LIGHTLOC_NN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lightloc_nn STATIC ${LIGHTLOC_NN_SOURCES})
target_link_libraries(lightloc_nn PUBLIC lightloc_ops nlohmann_json::nlohmann_json)
target_link_libraries(lightloc INTERFACE lightloc_nn)
