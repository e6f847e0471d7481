#pragma once

namespace hida::daemon {

// glibc malloc tuned for a process that needs hundreds of MB for each scan (maps, clouds, network
// outputs) and then the same again for the next:
// - one arena for every thread: glibc gives an allocating thread another arena whenever its own
//   is locked, and each arena keeps its own peak, so the resident size grew in random steps until
//   every arena had held a whole scan; with one it stays at a single scan's high-water mark;
// - blocks below 32 MB (glibc's largest mmap threshold) come from the heap, and the heap is not
//   trimmed: memory handed back to the kernel after a scan cost the next scan a page fault per
//   4 kB of it. The network keeps its own larger blocks (nn::Model).
// Call before any thread starts.
void tune_allocator_for_scans();

}  // namespace hida::daemon
