// glibc malloc serves blocks above M_MMAP_THRESHOLD (128 KiB by default) with mmap and
// returns them on free, so every 256x256 activation buffer is page-faulted again on each
// use. Raising the mmap and trim thresholds keeps them in the heap (88 -> 270 TD3+BC
// steps/s in the field notes). Call once at start-up of any training program.
#pragma once

namespace hipode::nn {

// Returns false if glibc rejected a setting (the program still works, only slower).
bool tune_malloc_for_training();

}  // namespace hipode::nn
