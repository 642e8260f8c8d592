#pragma once
// Items worked on by a pool of threads in any order and handed to the calling thread in order.
// Why not batches with cv::parallel_for_: a batch waits for its slowest item and the in-order
// writing between batches leaves the other cores idle (triangulate used 1.83 of 2 cores, the
// decode floor 1.91). Here workers take the next item as soon as they are free, and the caller
// writes item i while the workers go on with i + 1, ...; at most `window` items are done ahead
// of the writing, so memory stays bounded whatever the number of items.
#include <condition_variable>
#include <cstddef>
#include <exception>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace pipescan::core {

// work(i) -> R on `threads` worker threads (at least 1), consume(i, R&) on the calling thread
// for i = 0, 1, ..., n - 1 in that order. An exception thrown by work(i) is rethrown on the
// calling thread when item i's turn comes (items before it are consumed first, as a serial
// loop would); one thrown by consume stops the workers and propagates. Output written by
// consume does not depend on `threads`.
template <class R, class Work, class Consume>
void ordered_parallel(size_t n, int threads, size_t window, Work&& work, Consume&& consume) {
  if (n == 0) return;
  if (threads < 1) threads = 1;
  if (window < size_t(threads)) window = size_t(threads);
  struct Slot {
    std::optional<R> value;
    std::exception_ptr error;
    bool done() const { return value.has_value() || error; }
  };
  std::vector<Slot> slots(window);
  std::mutex m;
  std::condition_variable cv_done, cv_space;
  size_t next = 0, consumed = 0;
  bool stop = false;
  auto worker = [&] {
    for (;;) {
      size_t i;
      {
        std::unique_lock<std::mutex> lk(m);
        cv_space.wait(lk, [&] { return stop || next >= n || next < consumed + window; });
        if (stop || next >= n) return;
        i = next++;
      }
      Slot s;
      try {
        s.value.emplace(work(i));
      } catch (...) {
        s.error = std::current_exception();
      }
      {
        std::lock_guard<std::mutex> lk(m);
        slots[i % window] = std::move(s);
      }
      cv_done.notify_all();
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(size_t(threads));
  auto finish = [&] {
    {
      std::lock_guard<std::mutex> lk(m);
      stop = true;
    }
    cv_space.notify_all();
    for (auto& t : pool) t.join();
  };
  try {
    for (int t = 0; t < threads; ++t) pool.emplace_back(worker);
    for (size_t i = 0; i < n; ++i) {
      Slot s;
      {
        std::unique_lock<std::mutex> lk(m);
        cv_done.wait(lk, [&] { return slots[i % window].done(); });
        s = std::move(slots[i % window]);
        slots[i % window] = Slot();
      }
      if (s.error) std::rethrow_exception(s.error);
      consume(i, *s.value);
      {
        std::lock_guard<std::mutex> lk(m);
        consumed = i + 1;
      }
      cv_space.notify_all();
    }
  } catch (...) {
    finish();
    throw;
  }
  finish();
}

}  // namespace pipescan::core
