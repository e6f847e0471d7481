# Guidance: top-view scene model, obstacle avoidance, object finding, requests, top-view PNG.
# What is said about them is hida::wording's.
# OpenCV is confined to topview.cpp; the PNG is written by libpng (imgcodecs pulls in GDAL).
find_package(OpenCV REQUIRED COMPONENTS core imgproc)
find_package(PNG REQUIRED)

hida_add_module(guidance
  SOURCES scene.cpp confidence.cpp query.cpp request.cpp json.cpp topview.cpp
  PUBLIC_LIBS hida::core Eigen3::Eigen
  PRIVATE_LIBS nlohmann_json::nlohmann_json opencv_core opencv_imgproc PNG::PNG)
target_include_directories(hida_guidance PRIVATE ${OpenCV_INCLUDE_DIRS})

# Synthetic scenes with known answers (boxes in a room, a wearer's pose): a fixture of the
# bench and the tests, not part of the library hidad links.
add_library(hida_guidance_synthetic STATIC synthetic.cpp)
hida_warnings(hida_guidance_synthetic)
target_include_directories(hida_guidance_synthetic PUBLIC ${HIDA_SOURCE_DIR}/src)
target_link_libraries(hida_guidance_synthetic PUBLIC hida::guidance)

hida_add_command(guide SOURCES guide_command.cpp LIBS hida::guidance hida::wording hida::config)
# The bench's second task runs on simulated rooms.
hida_add_bench(guide SOURCES bench_guide.cpp LIBS hida::guidance hida::wording hida_guidance_synthetic hida::sim)
# Is what it says as certain true? The shipped model's own segmentation of held-out rooms.
hida_add_bench(truth SOURCES bench_truth.cpp LIBS hida::guidance hida::perception hida::nn hida::config)
