// heatmap's grid a window of rows at a time (heatmap.hpp, GridRows): views of a grid in memory,
// or the rows stream_grid hands on kept in an unlinked temporary file, so that a long pipe's
// sheets, EXR and sections are written holding a window, not the grid.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "pipescan/core/error.hpp"
#include "pipescan/map/heatmap.hpp"

namespace fs = std::filesystem;

namespace pipescan::map {

namespace {
constexpr double kBinMm = 0.01;
constexpr size_t kBins = 1000000;  // |deviation| up to 10 m

// The grid's geometry, metadata and statistics without its cells or ring list (a window's header).
Grid header_of(const Grid& g) {
  Grid h;
  h.chainage0_m = g.chainage0_m, h.step_mm = g.step_mm, h.rays = g.rays;
  h.nominal_radius_mm = g.nominal_radius_mm, h.reference_radius_mm = g.reference_radius_mm, h.direction = g.direction;
  h.pipe_id = g.pipe_id, h.date = g.date, h.stage = g.stage;
  h.rings = g.rings, h.rays_used = g.rays_used, h.cells_measured = g.cells_measured;
  h.cells_interpolated = g.cells_interpolated, h.cells_occluded = g.cells_occluded;
  h.ring_spacing_mm = g.ring_spacing_mm, h.ahead_mm = g.ahead_mm, h.camera_offset_mm = g.camera_offset_mm;
  return h;
}
}  // namespace

Grid WholeGrid::window(int begin, int end) const {
  const int a = std::clamp(begin, 0, g_.rows()), b = std::clamp(end, a, g_.rows());
  Grid w = header_of(g_);
  w.row0 = g_.row0 + a;
  w.radius_mm = g_.radius_mm.rowRange(a, b);
  w.deviation_mm = g_.deviation_mm.rowRange(a, b);
  w.confidence = g_.confidence.rowRange(a, b);
  w.rgb = g_.rgb.rowRange(a, b);
  if (!g_.binned.empty()) w.binned = g_.binned.rowRange(a, b);
  if (!g_.occluded.empty()) w.occluded = g_.occluded.rowRange(a, b);
  return w;
}

CellStats::CellStats(double min_conf)
    : min_confidence(min_conf), hist(kBins, 0), dmin(INFINITY), dmax(-INFINITY), lmin(INFINITY), lmax(-INFINITY) {}

void CellStats::add_row(const float* r, const float* d, const float* c, int rays) {
  covered += covered_cells(r, c, rays, min_confidence);
  for (int j = 0; j < rays; ++j) {
    const double v = d[j];
    if (!std::isfinite(v)) continue;
    if (c[j] >= min_confidence) {
      hist[std::min(kBins - 1, size_t(std::abs(double(d[j])) / kBinMm))]++;
      ++confident;
      dmin = std::min(dmin, v), dmax = std::max(dmax, v);
    } else {
      lmin = std::min(lmin, v), lmax = std::max(lmax, v);
      ++low_cells;
    }
  }
}

double CellStats::range_mm(double percentile) const {
  if (!confident) return 1;
  const uint64_t want = std::max<uint64_t>(1, uint64_t(std::ceil(percentile / 100 * double(confident))));
  uint64_t acc = 0;
  size_t b = 0;
  for (; b < kBins; ++b) {
    acc += hist[b];
    if (acc >= want) break;
  }
  // The bin's lower edge: an exact 20 mm stays 20, not 20.01 -> 30.
  return std::max(0.1, range_ceil(double(b) * kBinMm));
}

GridRowFile::GridRowFile(const std::string& dir, double min_confidence) : stats_(min_confidence) {
  // The folders this creates, removed again if the run leaves them empty (bad input writes nothing).
  fs::path top = fs::absolute(dir).lexically_normal();
  if (top.filename().empty()) top = top.parent_path();  // "out/" is "out"
  for (fs::path p = top; !p.empty() && !fs::exists(p); p = p.parent_path()) {
    created_.push_back(p.string());
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir);
  static int count = 0;  // a process's files apart (each is unlinked as soon as it is open)
  path_ = dir + "/.heatmap_rows." + std::to_string(::getpid()) + "." + std::to_string(count++) + ".tmp";
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd_ < 0) throw DataError(path_, std::string("cannot create the grid's row file: ") + std::strerror(errno));
  ::unlink(path_.c_str());  // gone with the process, however it ends
}

GridRowFile::~GridRowFile() {
  if (fd_ >= 0) ::close(fd_);
  std::error_code ec;
  for (const std::string& d : created_)  // innermost first
    if (fs::is_empty(d, ec) && !ec) fs::remove(d, ec);
}

void GridRowFile::begin(const Grid& header, long rows) {
  begun_ = header_of(header);
  begun_rows_ = rows;
  rays_ = header.rays;
  record_ = size_t(rays_) * (3 * sizeof(float) + 3 + 2);
  buf_.resize(record_);
}

void GridRowFile::row(long row, const GridRow& c) {
  const size_t N = size_t(rays_), F = N * sizeof(float);
  unsigned char* p = buf_.data();
  std::memcpy(p, c.radius_mm, F), std::memcpy(p + F, c.deviation_mm, F), std::memcpy(p + 2 * F, c.confidence, F);
  std::memcpy(p + 3 * F, c.rgb, 3 * N), std::memcpy(p + 3 * F + 3 * N, c.binned, N);
  std::memcpy(p + 3 * F + 4 * N, c.occluded, N);
  const off_t at = off_t(row) * off_t(record_);
  for (size_t done = 0; done < record_;) {
    const ssize_t n = ::pwrite(fd_, p + done, record_ - done, at + off_t(done));
    if (n <= 0) throw DataError(path_, std::string("cannot write the grid's row file: ") + std::strerror(errno));
    done += size_t(n);
  }
  stats_.add_row(c.radius_mm, c.deviation_mm, c.confidence, rays_);
}

void GridRowFile::finish(const StreamedGrid& s) {
  header_ = header_of(s.header);
  first_ = s.first_row;
  rows_ = s.rows;
}

void GridRowFile::finish_whole() {
  header_ = begun_;
  first_ = 0;
  rows_ = begun_rows_;
}

Grid GridRowFile::window(int begin, int end) const {
  const int a = std::clamp(begin, 0, rows()), b = std::clamp(end, a, rows());
  Grid w = header_;
  w.row0 = a;
  const int n = b - a, N = rays_;
  w.radius_mm.create(n, N), w.deviation_mm.create(n, N), w.confidence.create(n, N);
  w.rgb.create(n, N), w.binned.create(n, N), w.occluded.create(n, N);
  const size_t F = size_t(N) * sizeof(float), B = size_t(N);
  unsigned char* p = buf_.data();
  for (int i = 0; i < n; ++i) {
    const off_t at = off_t(first_ + a + i) * off_t(record_);
    for (size_t done = 0; done < record_;) {
      const ssize_t k = ::pread(fd_, p + done, record_ - done, at + off_t(done));
      if (k <= 0) throw DataError(path_, std::string("cannot read the grid's row file: ") + std::strerror(errno));
      done += size_t(k);
    }
    std::memcpy(w.radius_mm[i], p, F), std::memcpy(w.deviation_mm[i], p + F, F), std::memcpy(w.confidence[i], p + 2 * F, F);
    std::memcpy(w.rgb.ptr<unsigned char>(i), p + 3 * F, 3 * B), std::memcpy(w.binned[i], p + 3 * F + 3 * B, B);
    std::memcpy(w.occluded[i], p + 3 * F + 4 * B, B);
  }
  return w;
}

}  // namespace pipescan::map
