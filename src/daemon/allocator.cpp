#include "allocator.hpp"

#include <malloc.h>

namespace hida::daemon {

void tune_allocator_for_scans() {
  ::mallopt(M_ARENA_MAX, 1);
  ::mallopt(M_MMAP_THRESHOLD, 32 << 20);
  ::mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

}  // namespace hida::daemon
