# lightloc_base: below every other layer, standard C++ only: the error types (base/error.h), quoting
# file text for messages (base/message_text.h), the one atomic file writer and environment reading.
# data/, sim/ and slam/ link only this (and Eigen, nlohmann-json, their readers' libraries).
add_library(lightloc_base STATIC atomic_file.cpp env.cpp)
target_include_directories(lightloc_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightloc_base PUBLIC Threads::Threads Eigen3::Eigen nlohmann_json::nlohmann_json)
