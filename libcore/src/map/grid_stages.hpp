#pragma once
// load_grid's row stages (grid.cpp): the window of rows being binned, and the fill between
// rings over the rows handed on from it. Each row is one CellRow; a row leaves the window once
// no ring still to be read can reach it, and the fill once no later row can fill into it, so
// what is held is a few hundred rows whatever the pipe's length.
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

namespace pipescan::map::detail {

// One grid row while it is built. While binning, `confidence` counts the rays and `weight` sums
// their confidences (mean_confidence turns them into the mean); `missed` marks where a ring's
// missing ray would have been; `binned` and `occluded` are set by the later stages.
struct CellRow {
  long row = 0;
  std::vector<float> radius, deviation, confidence, weight;
  std::vector<cv::Vec3b> rgb;
  std::vector<uint8_t> missed, binned, occluded;
  void reset(long r, int rays);
};
using RowPtr = std::unique_ptr<CellRow>;

// Spare rows, reused so that a long run allocates a window's worth once.
class RowPool {
 public:
  explicit RowPool(int rays = 0) : rays_(rays) {}
  RowPtr take(long row);
  void give(RowPtr r) { spare_.push_back(std::move(r)); }

 private:
  int rays_;
  std::vector<RowPtr> spare_;
};

// The rows rays are binned into: contiguous, from the first row not yet handed on. order +1:
// rows are handed on in increasing order (rings of increasing chainage), -1 decreasing.
class RowWindow {
 public:
  void init(RowPool* pool, long nrows, int order);
  CellRow& at(long row);  // extends the window; a row already handed on is a logic error
  // Hands on, in order, every row before `bound` (below it for order +1, above for -1), those
  // no ray fell in as empty rows.
  void release(long bound, const std::function<void(RowPtr)>& out);
  void release_all(const std::function<void(RowPtr)>& out) { release(order_ > 0 ? nrows_ : -1, out); }

 private:
  RowPool* pool_ = nullptr;
  std::deque<RowPtr> rows_;  // ascending rows from base_
  long base_ = 0, nrows_ = 0, next_ = 0;
  int order_ = 1;
};

// Per-cell mean confidence; `binned` where rays fell.
void mean_confidence(CellRow& r);

// The fill between rings (docs/heatmap.md): per column, rows between two binned cells at most
// max_gap_rows apart are interpolated, unless a ring between them missed that column (its
// shadow: those rows are marked occluded and stay unmeasured). Rows arrive in the window's
// order; each is handed on once no later row can fill into it.
class FillStage {
 public:
  FillStage(int rays, long max_gap_rows, int order, std::function<void(RowPtr)> out);
  void push(RowPtr r);
  void flush();
  long filled = 0, occluded = 0;

 private:
  CellRow& at(long row);  // a buffered row
  int rays_;
  long max_gap_;
  int order_;
  size_t hold_;
  std::function<void(RowPtr)> out_;
  std::deque<RowPtr> buf_;  // in order; back: the row pushed last
  std::vector<long> prev_, last_missed_;  // per column, in order coordinates (order x row)
};

}  // namespace pipescan::map::detail
