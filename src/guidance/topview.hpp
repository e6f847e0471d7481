// The top view's label layout, apart from the drawing so that it can be tested.
#pragma once

#include <optional>
#include <vector>

namespace hida::guidance {

struct LabelBox {
  int x = 0, y = 0, w = 0, h = 0;  // pixels, top-left corner
};
// Moves each wanted label (in order: earlier ones have first choice) to the nearest place around
// its anchor, within the image, where it overlaps no label placed before it; nullopt when there
// is none within four label heights.
std::vector<std::optional<LabelBox>> place_labels(const std::vector<LabelBox>& wanted, int width,
                                                  int height);

}  // namespace hida::guidance
