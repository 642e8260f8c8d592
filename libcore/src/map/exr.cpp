// heatmap.exr: the grid as float32 image channels (rows = chainage, columns = clock), for
// numeric use (Python OpenEXR, ImageJ, Nuke); geometry in header attributes.
#include <ImfChannelList.h>
#include <ImfDoubleAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfIntAttribute.h>
#include <ImfOutputFile.h>
#include <ImfStringAttribute.h>

#include <ImfThreading.h>

#include <exception>
#include <thread>

#include <algorithm>

#include "pipescan/core/error.hpp"
#include "pipescan/io/atomic_file.hpp"
#include "pipescan/map/heatmap.hpp"

namespace pipescan::map {

namespace {
constexpr int kExrBlockRows = 512;  // rows read and handed to OpenEXR at a time
}  // namespace

void write_exr(const Grid& g, const std::string& path, const std::string& reference) {
  write_exr(WholeGrid(g), path, reference);
}

void write_exr(const GridRows& rows, const std::string& path, const std::string& reference) {
  const Grid& g = rows.header();
  if (rows.rows() < 1 || g.rays < 1) throw DataError(path, "a non-empty grid");
  io::ensure_parent_dir(path);
  Imf::Header h(g.rays, rows.rows());
  h.compression() = Imf::ZIP_COMPRESSION;
  for (const char* c : {"confidence", "deviation_mm", "radius_mm"}) h.channels().insert(c, Imf::Channel(Imf::FLOAT));
  h.insert("chainage0_m", Imf::DoubleAttribute(g.chainage0_m));
  h.insert("chainage_step_mm", Imf::DoubleAttribute(g.step_mm));
  h.insert("clock0_deg", Imf::DoubleAttribute(0.0));
  h.insert("clock_step_deg", Imf::DoubleAttribute(g.clock_step_deg()));
  h.insert("nominal_radius_mm", Imf::DoubleAttribute(g.nominal_radius_mm));
  h.insert("reference_radius_mm", Imf::DoubleAttribute(g.reference_radius_mm));
  h.insert("direction", Imf::IntAttribute(g.direction));
  h.insert("pipe_id", Imf::StringAttribute(g.pipe_id));
  h.insert("date", Imf::StringAttribute(g.date));
  h.insert("stage", Imf::StringAttribute(g.stage));
  h.insert("reference", Imf::StringAttribute(reference));
  h.insert("units", Imf::StringAttribute("mm (deviation_mm, radius_mm); confidence 0..1; NaN = no data"));
  h.insert("layout", Imf::StringAttribute("row y: chainage chainage0_m + y * chainage_step_mm / 1000; column x: clock "
                                          "x * clock_step_deg (0 = crown, clockwise looking toward increasing chainage)"));
  // ZIP compression of independent line blocks: threads change the time, not the bytes.
  Imf::setGlobalThreadCount(int(std::max(1u, std::thread::hardware_concurrency())));
  io::write_atomically(path, [&](const std::string& tmp) {
    try {
      Imf::OutputFile out(tmp.c_str(), h);
      // A block of rows at a time, in order: OpenEXR gathers the scan lines into the same
      // compressed line blocks whatever the calls, so the file is as from one call.
      for (int a = 0; a < rows.rows(); a += kExrBlockRows) {
        const Grid w = rows.window(a, a + kExrBlockRows);
        Imf::FrameBuffer fb;
        auto slice = [&](const char* name, const cv::Mat1f& m) {
          // Rows of the window's Mats are contiguous (row ranges of full-width matrices); the
          // slice's origin is row 0 of the file, a rows before the window's first.
          fb.insert(name, Imf::Slice(Imf::FLOAT, (char*)m.ptr<float>(0) - ptrdiff_t(a) * ptrdiff_t(m.step[0]), sizeof(float),
                                     m.step[0]));
        };
        slice("deviation_mm", w.deviation_mm);
        slice("radius_mm", w.radius_mm);
        slice("confidence", w.confidence);
        out.setFrameBuffer(fb);
        out.writePixels(w.rows());
      }
    } catch (const DataError&) {
      throw;
    } catch (const std::exception& e) {
      throw DataError(path, std::string("cannot write the OpenEXR file: ") + e.what());
    }
  });
}

}  // namespace pipescan::map
