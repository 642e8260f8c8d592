// ingest's parts: the .msg parser and the bounded ROS 1 / CDR decoder, image decoding, the
// stereo pairing, RFID reads by field name and the topic map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "pipescan/core/error.hpp"
#include "pipescan/ingest/decode.hpp"
#include "pipescan/ingest/frames.hpp"
#include "pipescan/ingest/message.hpp"
#include "pipescan/ingest/stereo_info.hpp"
#include "pipescan/ingest/topics.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
using namespace pipescan::ingest;

namespace {

// Little-endian CDR with its encapsulation header, aligned as ROS 2 writes it.
struct CdrOut {
  std::vector<uint8_t> b{0, 1, 0, 0};
  void align(size_t n) {
    while ((b.size() - 4) % n) b.push_back(0);
  }
  template <class T>
  void put(T v) {
    align(sizeof v);
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    b.insert(b.end(), p, p + sizeof v);
  }
  void str(const std::string& s) {
    put(uint32_t(s.size() + 1));
    b.insert(b.end(), s.begin(), s.end());
    b.push_back(0);
  }
};

std::vector<uint8_t> cdr_image(const std::string& enc, uint32_t w, uint32_t h, uint32_t step, size_t bytes) {
  CdrOut c;
  c.put(int32_t(12));
  c.put(uint32_t(500));
  c.str("cam");
  c.put(h);
  c.put(w);
  c.str(enc);
  c.put(uint8_t(0));
  c.put(step);
  c.put(uint32_t(bytes));
  for (size_t i = 0; i < bytes; ++i) c.b.push_back(uint8_t(i));
  return c.b;
}

}  // namespace

TEST(IngestMessage, CdrImageDecodesAndEveryLengthIsBounded) {
  const auto schema = Schema::known("sensor_msgs/msg/Image", Encoding::Cdr);
  ASSERT_TRUE(schema);
  const auto b = cdr_image("mono8", 4, 2, 4, 8);
  const Fields f = decode(*schema, Encoding::Cdr, b.data(), b.size(), "m");
  EXPECT_EQ(f.number("header.stamp.sec"), 12);
  EXPECT_EQ(f.number("header.stamp.nanosec"), 500);
  EXPECT_EQ(message_stamp_ns(f, 7), 12000000500);
  EXPECT_EQ(f.find("encoding")->text, "mono8");
  EXPECT_EQ(f.find("data")->size, 8u);
  const cv::Mat m = decode_image(image_data(f, false, "m"), true, "m");
  EXPECT_EQ(m.size(), cv::Size(4, 2));
  EXPECT_EQ(m.at<uint8_t>(1, 3), 7);
  // The data sequence claims more bytes than the message holds.
  std::vector<uint8_t> cut(b.begin(), b.end() - 3);
  EXPECT_EQ(test::data_error([&] { decode(*schema, Encoding::Cdr, cut.data(), cut.size(), "bag: /left message 3"); }),
            "bag: /left message 3: message truncated: data (8 elements) needs 8 bytes at byte 48, 5 left");
  // Not little-endian CDR.
  std::vector<uint8_t> be = b;
  be[1] = 0;
  EXPECT_EQ(test::data_error([&] { decode(*schema, Encoding::Cdr, be.data(), be.size(), "m"); }),
            "m: CDR little-endian data (encapsulation 00 01), got 00 00");
}

TEST(IngestMessage, Ros1DefinitionWithConstantsCommentsArraysAndNestedTypes) {
  const std::string def =
      "# a reader's report\n"
      "uint8 MODE_FAST=1\n"
      "Header header\n"
      "Read[] reads   # one per tag\n"
      "float32[2] gains\n"
      "================================================================================\n"
      "MSG: std_msgs/Header\n"
      "uint32 seq\ntime stamp\nstring frame_id\n"
      "================================================================================\n"
      "MSG: acme_rfid/Read\n"
      "uint8[] epc\nint16 antenna\nfloat64 rssi\n";
  const auto schema = Schema::parse("acme_rfid/Report", def, "def");
  std::vector<uint8_t> b;
  auto put = [&](const void* p, size_t n) { b.insert(b.end(), (const uint8_t*)p, (const uint8_t*)p + n); };
  const uint32_t seq = 1, sec = 100, nsec = 5, frame = 0, n = 2, epc_n = 2;
  put(&seq, 4), put(&sec, 4), put(&nsec, 4), put(&frame, 4), put(&n, 4);
  for (int i = 0; i < 2; ++i) {
    const uint8_t epc[2] = {0xE2, uint8_t(0x10 + i)};
    const int16_t ant = int16_t(i + 1);
    const double rssi = -60.5 - i;
    put(&epc_n, 4), put(epc, 2), put(&ant, 2), put(&rssi, 8);
  }
  const float g[2] = {1.5f, 2.5f};
  put(g, 8);
  const Fields f = decode(*schema, Encoding::Ros1, b.data(), b.size(), "m");
  EXPECT_EQ(message_stamp_ns(f, 0), 100000000005);
  ASSERT_EQ(f.find("gains")->numbers.size(), 2u);
  EXPECT_EQ(f.find("gains")->numbers[1], 2.5);
  TopicMap map;
  map.rfid_fields["phase"] = "antenna";  // this reader reports no phase: any number stands in
  bool freq = false;
  const auto reads = rfid_reads(f, map, 1.25, &freq, "m");
  ASSERT_EQ(reads.size(), 2u);
  EXPECT_EQ(reads[1].epc, "E211");
  EXPECT_EQ(reads[1].antenna, 2);
  EXPECT_EQ(reads[1].rssi_dbm, -61.5);
  EXPECT_TRUE(std::isnan(reads[0].freq_khz));
  EXPECT_FALSE(freq);
  // A type the text does not define and no built-in knows.
  EXPECT_EQ(test::data_error([] { Schema::parse("a/B", "c/D inner\n", "def"); }),
            "def: the definition of c/D (used by a/B), not in the bag");
}

TEST(IngestDecode, ImageEncodings) {
  ImageData img;
  img.encoding = "mono16";
  img.width = 2, img.height = 1, img.step = 4, img.big_endian = true;
  img.bytes = {0x01, 0x02, 0x03, 0x04};
  cv::Mat m = decode_image(img, true, "m");
  EXPECT_EQ(m.type(), CV_16UC1);
  EXPECT_EQ(m.at<uint16_t>(0, 0), 0x0102);
  img.encoding = "rgb8";
  img.width = 1, img.step = 3, img.big_endian = false;
  img.bytes = {10, 20, 30};
  m = decode_image(img, false, "m");
  EXPECT_EQ(m.at<cv::Vec3b>(0, 0), cv::Vec3b(30, 20, 10));
  img.encoding = "yuv422";
  EXPECT_EQ(test::data_error([&] { decode_image(img, false, "bag: /rgb message 2"); }),
            "bag: /rgb message 2: an image encoding among mono8, mono16, bgr8, rgb8, bgra8, rgba8, "
            "bayer_{rggb,bggr,gbrg,grbg}8, got 'yuv422'");
  img.encoding = "mono8";
  img.width = 4, img.height = 4, img.step = 4;
  img.bytes.assign(10, 0);
  EXPECT_EQ(test::data_error([&] { decode_image(img, true, "m"); }), "m: image data of 16 bytes (4x4 mono8), got 10");
  img.bytes.assign(16, 9);
  img.encoding = "bayer_rggb8";
  EXPECT_EQ(decode_image(img, false, "m").type(), CV_8UC3);
  EXPECT_EQ(decode_image(img, true, "m").type(), CV_8UC1);
}

TEST(IngestFrames, PairsByStampAndCountsTheUnmatched) {
  // Left at 0, 33, 66, 100 ms; right misses 33 and is 2 ms late at 66; RGB misses 100.
  std::array<std::vector<int64_t>, kCameras> st;
  st[0] = {0, 33000000, 66000000, 100000000};
  st[1] = {0, 68000000, 100000000, 150000000};
  st[2] = {1000000, 34000000, 66000000};
  const FrameMatch m = match_frames(st, 5000000);
  ASSERT_EQ(m.frames.size(), 3u);
  EXPECT_EQ(m.frames[1].left, 2);
  EXPECT_EQ(m.frames[1].right, 1);
  EXPECT_EQ(m.frames[1].rgb, 2);
  EXPECT_EQ(m.frames[0].rgb, 0);
  EXPECT_EQ(m.frames[2].rgb, -1);
  EXPECT_EQ(m.left_unmatched, 1);
  EXPECT_EQ(m.right_unmatched, 1);
  EXPECT_EQ(m.without_rgb, 1);
  EXPECT_EQ(m.rgb_unmatched, 1);
}

TEST(IngestTopics, MapAndRules) {
  test::TempDir d;
  test::write_file(d.file("map.yml"),
                   "%YAML:1.0\nleft: /cam0/image\nrfid_fields: { epc: tag_id }\nrfid_phase_unit: deg\n");
  const TopicMap map = read_topic_map(d.file("map.yml"));
  EXPECT_EQ(map.topic[size_t(Role::Left)], "/cam0/image");
  EXPECT_EQ(map.rfid_fields.at("epc"), "tag_id");
  Connection c;
  c.topic = "/reader/tags";
  c.type = "acme/Tag";
  c.definition = "string tag_id\nint8 port\n";
  EXPECT_EQ(rule_role(c, map), Role::Rfid);
  c.type = "sensor_msgs/msg/Image";
  c.topic = "/stereo/right/image_raw";
  EXPECT_EQ(rule_role(c, map), Role::Right);
  c.type = "std_msgs/Float64";
  c.topic = "/battery";
  EXPECT_EQ(rule_role(c, map), std::nullopt);
  test::write_file(d.file("bad.yml"), "%YAML:1.0\nleft_camera: /x\n");
  EXPECT_NE(test::data_error([&] { read_topic_map(d.file("bad.yml")); })
                .find("bad.yml:2: unknown key 'left_camera' (expected one of: left, right, rgb"),
            std::string::npos);
}

TEST(IngestDecode, JointStateWheelAngleTimesTheRadius) {
  const auto schema = Schema::known("sensor_msgs/msg/JointState", Encoding::Cdr);
  ASSERT_TRUE(schema);
  CdrOut c;
  c.put(int32_t(1));
  c.put(uint32_t(0));
  c.str("base");
  c.put(uint32_t(2));
  c.str("wheel_l");
  c.str("wheel_r");
  c.put(uint32_t(2));
  c.put(2.0);
  c.put(3.0);
  c.put(uint32_t(0));
  c.put(uint32_t(0));
  const Fields f = decode(*schema, Encoding::Cdr, c.b.data(), c.b.size(), "m");
  TopicMap map;
  map.wheel_radius_mm = 100;
  EXPECT_EQ(test::data_error([&] { wheel_distance_m(f, map, "m"); }),
            "m: one joint, or encoder_joint in the topic map naming the wheel's; got 2");
  map.encoder_joint = "wheel_r";
  EXPECT_DOUBLE_EQ(wheel_distance_m(f, map, "m"), 0.3);
  Connection k;
  k.type = "sensor_msgs/msg/JointState";
  k.topic = "/joint_states";
  EXPECT_EQ(rule_role(k, map), Role::Encoder);
  map.wheel_radius_mm = 0;
  EXPECT_EQ(rule_role(k, map), std::nullopt);
}

TEST(IngestTf, PoseBetweenTwoFramesThroughTheirCommonParent) {
  // base -> cam_a: 90 deg about z, 1 m along x; base -> cam_b: identity, 2 m along y.
  std::map<std::string, TfLink> tf;
  tf["cam_a"] = {"base", cv::Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 1), {1, 0, 0}};
  tf["cam_b"] = {"base", cv::Matx33d::eye(), {0, 2, 0}};
  const auto b_from_a = tf_between(tf, "cam_b", "cam_a");
  ASSERT_TRUE(b_from_a);
  // The origin of cam_a is (1, 0, 0) in base, (1, -2, 0) in cam_b; cam_a's x is base's y.
  const cv::Vec3d o = b_from_a->R * cv::Vec3d(0, 0, 0) + b_from_a->t;
  EXPECT_LT(cv::norm(o - cv::Vec3d(1, -2, 0)), 1e-15);
  const cv::Vec3d x = b_from_a->R * cv::Vec3d(1, 0, 0) + b_from_a->t - o;
  EXPECT_LT(cv::norm(x - cv::Vec3d(0, 1, 0)), 1e-15);
  EXPECT_FALSE(tf_between(tf, "cam_b", "elsewhere"));
  tf["loop"] = {"loop", cv::Matx33d::eye(), {0, 0, 0}};
  EXPECT_FALSE(tf_between(tf, "cam_b", "loop"));
}

TEST(IngestMessage, MutatedMessagesDecodeOrFailCleanly) {
  // Every byte flip, truncation and length overwrite of a valid message either decodes or is a
  // DataError: never a read past the end (make test-asan checks the "never").
  const auto schema = Schema::known("sensor_msgs/msg/Image", Encoding::Cdr);
  const std::vector<uint8_t> good = cdr_image("mono8", 4, 2, 4, 8);
  uint64_t state = 12345;
  size_t failed = 0, decoded = 0;
  for (int i = 0; i < 3000; ++i) {
    std::vector<uint8_t> b = good;
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    const size_t at = size_t(state >> 33) % b.size();
    if (i % 3 == 0) b.resize(at);
    else if (i % 3 == 1) b[at] = uint8_t(state >> 13);
    else if (at + 4 <= b.size()) std::memset(&b[at], 0xff, 4);
    try {
      const Fields f = decode(*schema, Encoding::Cdr, b.data(), b.size(), "m");
      decode_image(image_data(f, false, "m"), true, "m");
      ++decoded;
    } catch (const DataError&) {
      ++failed;
    }
  }
  EXPECT_GT(failed, 1000u);
  EXPECT_GT(decoded, 100u);
}

}}  // namespace PIPESCAN_TEST_UNIT
