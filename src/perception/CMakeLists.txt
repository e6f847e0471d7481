# Perception: pre-processing (PCL for the floor plane only), PointGroup clustering, ScoreNet/NMS
# selection, ScanNet evaluation, cloud readers; `hida segment`, `hida eval`, `hida bench segment`.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common sample_consensus segmentation filters)

hida_add_module(perception
  SOURCES preprocess.cpp cluster.cpp segment.cpp cloud_io.cpp pcd.cpp npy.cpp scannet_eval.cpp
          pcl_stages.cpp
  PUBLIC_LIBS hida::core Eigen3::Eigen
  PRIVATE_LIBS nlohmann_json::nlohmann_json Threads::Threads ${PCL_LIBRARIES})
# PCL's headers and definitions reach pcl_stages.cpp only.
# (/usr/include must not be named: it breaks libstdc++'s #include_next <math.h>.)
set(_pcl_inc ${PCL_INCLUDE_DIRS})
list(REMOVE_ITEM _pcl_inc /usr/include)
string(REPLACE "-D" "" _pcl_defs "${PCL_DEFINITIONS}")
set_source_files_properties(pcl_stages.cpp PROPERTIES
  INCLUDE_DIRECTORIES "${_pcl_inc}" COMPILE_DEFINITIONS "${_pcl_defs}")
target_link_libraries(hida_perception PUBLIC hida::nn)

hida_add_command(segment SOURCES segment_command.cpp LIBS hida::perception hida::config nlohmann_json::nlohmann_json)
hida_add_command(eval SOURCES eval_command.cpp LIBS hida::perception)
hida_add_bench(segment SOURCES bench_segment.cpp LIBS hida::perception)
target_include_directories(hida_bench_segment PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hida_bench_segment PUBLIC hida::sim)
