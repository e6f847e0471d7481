#include "hida/core/error.hpp"
#include "sources.hpp"
namespace hida::sensor {
std::unique_ptr<FrameSource> open_camera(const std::string& w) { fail("%s: live cameras land in the next commit", w.c_str()); }
}
