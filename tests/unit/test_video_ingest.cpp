// ingest's video helpers: the container sniffing, the overlay box and the counter's parsing,
// and the plausibility filter over OCR readings (ingest/video.hpp, ingest/overlay_ocr.hpp).
#include <gtest/gtest.h>

#include "pipescan/core/error.hpp"
#include "pipescan/ingest/overlay_ocr.hpp"
#include "pipescan/ingest/video.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::ingest;

TEST(VideoIngest, ContainersToldByTheirFirstBytes) {
  test::TempDir tmp;
  const std::string mp4 = tmp.file("a.bin"), avi = tmp.file("b.bin"), mkv = tmp.file("c.bin"), bag = tmp.file("d.bag");
  test::write_file(mp4, std::string("\0\0\0\x20" "ftypisom\0\0\0\0", 16));
  test::write_file(avi, std::string("RIFF\0\0\0\0AVI LIST", 16));
  test::write_file(mkv, std::string("\x1A\x45\xDF\xA3\0\0\0\0\0\0\0\0", 12));
  test::write_file(bag, "#ROSBAG V2.0\nxxxxxxxx");
  EXPECT_TRUE(is_video_file(mp4));
  EXPECT_TRUE(is_video_file(avi));
  EXPECT_TRUE(is_video_file(mkv));
  EXPECT_FALSE(is_video_file(bag));
  EXPECT_FALSE(is_video_file(tmp.file("missing")));
}

TEST(VideoIngest, OverlayBoxAndDistanceText) {
  EXPECT_EQ(parse_overlay_box("0,0,198,33", {960, 540}), cv::Rect(0, 0, 198, 33));
  EXPECT_THROW(parse_overlay_box("0,0,198", {960, 540}), UsageError);
  EXPECT_THROW(parse_overlay_box("900,0,100,33", {960, 540}), UsageError);
  double d = 0;
  EXPECT_TRUE(parse_distance("0.101 m", &d));
  EXPECT_DOUBLE_EQ(d, 0.101);
  EXPECT_TRUE(parse_distance("12,5O m", &d));  // a decimal comma, O for 0
  EXPECT_DOUBLE_EQ(d, 12.50);
  EXPECT_FALSE(parse_distance("m --", &d));
}

TEST(VideoIngest, PlausibilityFilterDropsMisreadDigitsAndJumps) {
  // 0.2 m/s at 15 Hz: 13.3 mm a frame; frame 5 misread (3 -> 5), frame 8 a wild jump, frame 10 unread.
  std::vector<OverlayReading> r(14);
  for (size_t i = 0; i < r.size(); ++i) {
    r[i].t_s = double(i) / 15;
    r[i].distance_m = 0.100 + 0.2 * r[i].t_s;
    r[i].parsed = true;
  }
  r[5].distance_m += 0.020;
  r[8].distance_m = 9.0;
  r[10].parsed = false;
  filter_plausible(r, 1.0, 0.002, false);
  for (size_t i = 0; i < r.size(); ++i) EXPECT_EQ(r[i].accepted, i != 5 && i != 8 && i != 10) << i;
  // A counter running backwards is refused unless reversing is allowed.
  std::vector<OverlayReading> back(6);
  for (size_t i = 0; i < back.size(); ++i) back[i] = {double(i) / 15, "", true, 1.0 - 0.01 * double(i), false};
  filter_plausible(back, 1.0, 0.002, false);
  size_t kept = 0;
  for (const auto& x : back) kept += x.accepted;
  EXPECT_EQ(kept, 1u);
  filter_plausible(back, 1.0, 0.002, true);
  for (const auto& x : back) EXPECT_TRUE(x.accepted);
}

}}  // namespace PIPESCAN_TEST_UNIT
