#include "pipescan/core/memory.hpp"

#include <cstdlib>  // defines __GLIBC__ (without a libc header first, the test below was always false)

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace pipescan::core {

void reuse_frame_buffers() {
#if defined(__GLIBC__)
  // Blocks up to 64 MB come from the heap, and up to 256 MB of free heap top is kept.
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
}

}  // namespace pipescan::core
