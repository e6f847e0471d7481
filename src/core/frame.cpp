#include "hida/core/frame.hpp"

namespace hida {

void DepthFrame::resize(int w, int h, bool with_rgb) {
  width = w;
  height = h;
  depth.resize(size_t(w) * h);
  rgb.resize(with_rgb ? size_t(w) * h * 3 : 0);
}

}  // namespace hida
