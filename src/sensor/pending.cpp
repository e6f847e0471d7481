#include "hida/core/error.hpp"
#include "sources.hpp"
namespace hida::sensor {
std::unique_ptr<FrameSource> open_sens_file(const std::string& p) { fail("%s: .sens replay lands in the next commit", p.c_str()); }
std::unique_ptr<FrameSource> open_camera(const std::string& w) { fail("%s: live cameras land in the next commit", w.c_str()); }
}
