hida_add_module(tracking
  SOURCES pyramid.cpp icp.cpp pose_graph.cpp voxel_map.cpp motion_model.cpp inertial.cpp
          keyframe_graph.cpp tracker.cpp relocalise.cpp evaluate.cpp
  PUBLIC_LIBS hida::core Eigen3::Eigen)

hida_add_command(track SOURCES track_command.cpp LIBS hida::tracking hida::sensor hida::config)
hida_add_bench(track SOURCES bench_track.cpp LIBS hida::tracking hida::sensor hida::sim)
