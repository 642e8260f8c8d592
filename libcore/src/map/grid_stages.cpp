// load_grid's row stages (grid_stages.hpp): the binning window and the fill between rings.
#include "grid_stages.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace pipescan::map::detail {

namespace {
constexpr float kNaNf = std::numeric_limits<float>::quiet_NaN();
constexpr long kNone = std::numeric_limits<long>::min();
}  // namespace

void CellRow::reset(long r, int rays) {
  row = r;
  const size_t n = size_t(rays);
  radius.assign(n, kNaNf);
  deviation.assign(n, kNaNf);
  confidence.assign(n, 0.f);
  weight.assign(n, 0.f);
  rgb.assign(n, cv::Vec3b(128, 128, 128));
  missed.assign(n, 0);
  binned.assign(n, 0);
  occluded.assign(n, 0);
}

RowPtr RowPool::take(long row) {
  RowPtr r;
  if (spare_.empty()) {
    r = std::make_unique<CellRow>();
  } else {
    r = std::move(spare_.back());
    spare_.pop_back();
  }
  r->reset(row, rays_);
  return r;
}

void RowWindow::init(RowPool* pool, long nrows, int order) {
  pool_ = pool;
  nrows_ = nrows;
  order_ = order > 0 ? 1 : -1;
  next_ = order_ > 0 ? 0 : nrows - 1;
  rows_.clear();
}

CellRow& RowWindow::at(long row) {
  if (order_ > 0 ? row < next_ : row > next_)
    throw std::logic_error("grid: a ring reached row " + std::to_string(row) + " after it was handed on");
  if (rows_.empty()) {
    base_ = row;
    rows_.push_back(pool_->take(row));
  }
  while (row < base_) rows_.push_front(pool_->take(--base_));
  while (row >= base_ + long(rows_.size())) rows_.push_back(pool_->take(base_ + long(rows_.size())));
  return *rows_[size_t(row - base_)];
}

void RowWindow::release(long bound, const std::function<void(RowPtr)>& out) {
  if (order_ > 0) {
    for (; next_ < std::min(bound, nrows_); ++next_) {
      if (!rows_.empty() && base_ == next_) {
        out(std::move(rows_.front()));
        rows_.pop_front();
        ++base_;
      } else {
        out(pool_->take(next_));
      }
    }
  } else {
    for (; next_ > std::max(bound, -1L); --next_) {
      if (!rows_.empty() && base_ + long(rows_.size()) - 1 == next_) {
        out(std::move(rows_.back()));
        rows_.pop_back();
      } else {
        out(pool_->take(next_));
      }
    }
  }
}

void mean_confidence(CellRow& r) {
  for (size_t j = 0; j < r.confidence.size(); ++j)
    if (r.confidence[j] > 0) {
      r.confidence[j] = r.weight[j] / r.confidence[j];
      r.binned[j] = 1;
    }
}

FillStage::FillStage(int rays, long max_gap_rows, int order, std::function<void(RowPtr)> out)
    : rays_(rays), max_gap_(max_gap_rows), order_(order > 0 ? 1 : -1),
      hold_(max_gap_rows < 2 ? 1 : size_t(max_gap_rows) + 1), out_(std::move(out)),
      prev_(size_t(rays), kNone), last_missed_(size_t(rays), kNone) {}

CellRow& FillStage::at(long row) {
  const long back = buf_.back()->row;
  return *buf_[buf_.size() - 1 - size_t(order_ * (back - row))];
}

void FillStage::push(RowPtr r) {
  buf_.push_back(std::move(r));
  if (max_gap_ >= 2) {
    CellRow& cur = *buf_.back();
    const long i = cur.row, t = order_ * i;
    for (int j = 0; j < rays_; ++j) {
      const size_t jj = size_t(j);
      const bool m = cur.binned[jj];
      if (cur.missed[jj] && !m) last_missed_[jj] = t;
      if (!m) continue;
      const long p0 = prev_[jj];
      prev_[jj] = t;
      if (p0 == kNone || t - p0 < 2 || t - p0 > max_gap_) continue;
      // The gap's rows from its lower end to its upper, whichever came first.
      const long lo = std::min(i, order_ * p0), hi = std::max(i, order_ * p0);
      if (last_missed_[jj] > p0) {
        for (long k = lo + 1; k < hi; ++k) at(k).occluded[jj] = 1;
        occluded += hi - lo - 1;
        continue;
      }
      const CellRow &a = at(lo), &b = at(hi);
      const float r0 = a.radius[jj], r1 = b.radius[jj];
      const float d0 = a.deviation[jj], d1 = b.deviation[jj];
      const float c0 = a.confidence[jj], c1 = b.confidence[jj];
      const cv::Vec3b k0 = a.rgb[jj], k1 = b.rgb[jj];
      for (long k = lo + 1; k < hi; ++k) {
        CellRow& x = at(k);
        const float f = float(k - lo) / float(hi - lo);
        x.radius[jj] = r0 + f * (r1 - r0);
        x.deviation[jj] = d0 + f * (d1 - d0);
        // An interpolated cell is only as trustworthy as its worse end: a low-confidence ray's
        // wrong radius (a dark or grazing spot) must not reach confident cells.
        x.confidence[jj] = std::min(c0, c1);
        cv::Vec3b& c = x.rgb[jj];
        for (int q = 0; q < 3; ++q) c[q] = cv::saturate_cast<uint8_t>(k0[q] + f * (float(k1[q]) - k0[q]));
        ++filled;
      }
    }
  }
  while (buf_.size() > hold_) {
    out_(std::move(buf_.front()));
    buf_.pop_front();
  }
}

void FillStage::flush() {
  while (!buf_.empty()) {
    out_(std::move(buf_.front()));
    buf_.pop_front();
  }
}

}  // namespace pipescan::map::detail
