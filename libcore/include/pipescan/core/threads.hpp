#pragma once
// The one `--threads` convention: N workers, 0 (every tool's default) one per core the process
// may run on (its CPU affinity: taskset and cgroup cpusets count, as for OpenCV's own pool).
#include <sched.h>

#include <algorithm>
#include <thread>

namespace pipescan::core {

inline int worker_threads(int requested) {
  if (requested > 0) return requested;
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

}  // namespace pipescan::core
