#pragma once
// Frame-sized buffers (a decoded 1280x720 RGB image is 2.7 MB) are above glibc's mmap threshold:
// each would be mapped, page-faulted in and unmapped again, frame after frame. Keeping freed
// blocks in the heap instead lets the next frame reuse the pages (measured: ~6 % of
// triangulate's CPU time was the kernel's page faults). No effect off glibc.
namespace pipescan::core {
void reuse_frame_buffers();
}
