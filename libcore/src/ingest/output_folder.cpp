// ingest's output folder (ingest/output_folder.hpp).
#include "pipescan/ingest/output_folder.hpp"

#include "pipescan/core/error.hpp"

namespace pipescan::ingest {
namespace fs = std::filesystem;

OutputFolder::~OutputFolder() {
  std::error_code ec;
  if (!published && !part.empty()) fs::remove_all(part, ec);
}

void prepare_output(OutputFolder& f, const std::string& out_dir, bool force) {
  fs::path p = fs::absolute(out_dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  if (p.filename().empty() || p == p.root_path()) throw DataError(out_dir, "not a usable output folder");
  std::error_code ec;
  if (fs::exists(p, ec)) {
    if (!fs::is_directory(p, ec)) throw DataError(out_dir, "exists and is not a folder");
    if (!fs::is_empty(p, ec) && !force)
      throw DataError(out_dir, "is not empty; refusing to overwrite it (--force replaces it)");
  }
  f.out = p;
  f.part = p.parent_path() / (p.filename().string() + ".partial");
  fs::remove_all(f.part, ec);
  for (const char* d : {"frames/left", "frames/right", "frames/rgb", "calib", "odometry", "rfid"})
    fs::create_directories(f.part / d, ec);
  if (ec) throw DataError(f.part.string(), "cannot create the folder: " + ec.message());
  f.P = f.part.string() + "/";
}

void publish(OutputFolder& f, const std::string& out_dir) {
  // Parts the run did not have leave no empty folder behind.
  std::error_code ec;
  for (const char* d : {"frames/left", "frames/right", "frames/rgb", "frames", "calib", "odometry", "rfid"})
    if (fs::is_empty(f.part / d, ec)) fs::remove(f.part / d, ec);
  if (fs::exists(f.out, ec)) fs::remove_all(f.out, ec);
  fs::rename(f.part, f.out, ec);
  if (ec) throw DataError(out_dir, "cannot move the finished deployment into place from " + f.part.string() + ": " + ec.message());
  f.published = true;
}

}  // namespace pipescan::ingest
