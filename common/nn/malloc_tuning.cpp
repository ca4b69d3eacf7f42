#include "nn/malloc_tuning.hpp"

#include <malloc.h>

namespace hipode::nn {

bool tune_malloc_for_training() {
  // 32 MiB is the largest mmap threshold glibc accepts on 64-bit (HEAP_MAX_SIZE / 2).
  const int mmap_ok = mallopt(M_MMAP_THRESHOLD, 32 * 1024 * 1024);
  const int trim_ok = mallopt(M_TRIM_THRESHOLD, 512 * 1024 * 1024);
  return mmap_ok == 1 && trim_ok == 1;
}

}  // namespace hipode::nn
