// The contract's CSV logs: every validation rule is checked by its exact message, and every
// writer is checked against its reader.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>

#include "pipescan/core/error.hpp"
#include "pipescan/deploy/deployment.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan::deploy;
using pipescan::test::read_file;
using pipescan::test::TempDir;
using pipescan::test::data_error;
using pipescan::test::write_file;

namespace {

constexpr double kTwoPi = 6.283185307179586;
const std::string kReadsHeader = "t_s,epc,antenna,rssi_dbm,phase_rad\n";

// Writes `content` to <dir>/<name> and returns the path.
struct Files {
  TempDir dir;
  std::string put(const std::string& name, const std::string& content) {
    std::string p = dir.file(name);
    write_file(p, content);
    return p;
  }
};

}  // namespace

// ---------- frames.csv ----------

TEST(LogsFrames, Reads) {
  Files f;
  auto p = f.put("frames.csv", "frame,t_s\n0,0\n1,0.0333\n5,0.0333\n");
  auto rows = read_frames_csv(p);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].frame, 0);
  EXPECT_EQ(rows[1].t_s, 0.0333);
  EXPECT_EQ(rows[2].frame, 5);  // gaps are fine, equal stamps too
}

TEST(LogsFrames, HeaderOnlyIsEmpty) {
  Files f;
  EXPECT_TRUE(read_frames_csv(f.put("frames.csv", "frame,t_s\n")).empty());
}

TEST(LogsFrames, MissingAndEmpty) {
  Files f;
  const std::string missing = f.dir.file("frames.csv");
  EXPECT_EQ(data_error([&] { read_frames_csv(missing); }), missing + ": cannot open: No such file or directory");
  auto p = f.put("empty.csv", "");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ": empty file, expected header 'frame,t_s'");
}

TEST(LogsFrames, HeaderMismatch) {
  Files f;
  auto p = f.put("frames.csv", "frame_id,time\n0,0\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }),
            p + ":1: expected header starting with 'frame,t_s', got 'frame_id,time'");
}

TEST(LogsFrames, TimeGoesBackwards) {
  Files f;
  auto p = f.put("frames.csv", "frame,t_s\n0,1.0\n1,2.0\n2,1.5\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":4:t_s: time goes backwards: t_s 1.5 after 2.0");
}

TEST(LogsFrames, FrameNumbersMustIncrease) {
  Files f;
  auto p = f.put("frames.csv", "frame,t_s\n4,0\n5,0.1\n5,0.2\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":4:frame: frame numbers must increase: 5 after 5");
  p = f.put("frames2.csv", "frame,t_s\n4,0\n3,0.1\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":3:frame: frame numbers must increase: 3 after 4");
}

TEST(LogsFrames, FrameNumberRange) {
  Files f;
  auto p = f.put("frames.csv", "frame,t_s\n-1,0\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":2:frame: frame number must be 0..999999 (6 digits), got -1");
  p = f.put("frames2.csv", "frame,t_s\n1000000,0\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }),
            p + ":2:frame: frame number must be 0..999999 (6 digits), got 1000000");
  p = f.put("frames3.csv", "frame,t_s\n1.0,0\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":2:frame: expected an integer, got '1.0'");
}

TEST(LogsFrames, NonFiniteTime) {
  Files f;
  auto p = f.put("frames.csv", "frame,t_s\n0,0\n1,nan\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":3:t_s: expected a finite number, got 'nan'");
  p = f.put("frames2.csv", "frame,t_s\n0,inf\n");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":2:t_s: expected a finite number, got 'inf'");
}

TEST(LogsFrames, BomCrlfBlankLinesAndExtraColumns) {
  Files f;
  auto p = f.put("frames.csv", "\xEF\xBB\xBF" "frame,t_s,exposure_us\r\n0,0,800\r\n\r\n1,0.5,810\r\n");
  auto rows = read_frames_csv(p);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1].frame, 1);
  EXPECT_EQ(rows[1].t_s, 0.5);
}

TEST(LogsFrames, TruncatedLastLine) {
  Files f;
  auto p = f.put("frames.csv", "frame,t_s\n0,0\n1");
  EXPECT_EQ(data_error([&] { read_frames_csv(p); }), p + ":3: truncated line: expected 2 fields, got 1");
}

TEST(LogsFrames, WriterRoundTrip) {
  Files f;
  const std::string p = f.dir.file("out/frames/frames.csv");
  std::vector<FrameStamp> rows = {{0, 0.0}, {1, 1.0 / 30}, {2, 2.0 / 30}, {7, 7.0 / 30}};
  write_frames_csv(p, rows);
  EXPECT_EQ(read_file(p).substr(0, 14), "frame,t_s\n0,0\n");
  auto back = read_frames_csv(p);
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(back[i].frame, rows[i].frame);
    EXPECT_EQ(back[i].t_s, rows[i].t_s);  // bit-exact
  }
}

TEST(LogsFrames, WriterRefusesWhatReaderRejects) {
  Files f;
  const std::string p = f.dir.file("frames.csv");
  EXPECT_EQ(data_error([&] { write_frames_csv(p, {{0, 2.0}, {1, 1.5}}); }),
            p + ":3:t_s: time goes backwards: t_s 1.5 after 2 (nothing written)");
  EXPECT_EQ(data_error([&] { write_frames_csv(p, {{3, 0}, {3, 1}}); }),
            p + ":3:frame: frame numbers must increase: 3 after 3 (nothing written)");
  EXPECT_EQ(data_error([&] { write_frames_csv(p, {{0, std::nan("")}}); }),
            p + ":2:t_s: expected a finite number, got 'nan' (nothing written)");
  EXPECT_FALSE(std::filesystem::exists(p));
  EXPECT_TRUE(std::filesystem::is_empty(f.dir.path()));  // no temp files left behind
}

// ---------- encoder.csv / laser.csv ----------

TEST(LogsOdometry, Reads) {
  Files f;
  auto p = f.put("encoder.csv", "t_s,distance_m\n0,0\n0.01,0.002\n0.01,0.002\n0.02,-0.001\n");
  auto rows = read_odometry_csv(p);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[3].distance_m, -0.001);  // signed travel: reversing is allowed
  EXPECT_EQ(rows[2].t_s, 0.01);
}

TEST(LogsOdometry, Errors) {
  Files f;
  auto p = f.put("encoder.csv", "t_s,distance_m\n0,0\n1,abc\n");
  EXPECT_EQ(data_error([&] { read_odometry_csv(p); }), p + ":3:distance_m: expected a number, got 'abc'");
  p = f.put("laser.csv", "t_s,distance_m\n0,0\n1,-inf\n");
  EXPECT_EQ(data_error([&] { read_odometry_csv(p); }), p + ":3:distance_m: expected a finite number, got '-inf'");
  p = f.put("e2.csv", "t_s,distance_m\n5,0\n4.999,1\n");
  EXPECT_EQ(data_error([&] { read_odometry_csv(p); }), p + ":3:t_s: time goes backwards: t_s 4.999 after 5");
  p = f.put("e3.csv", "t,d\n");
  EXPECT_EQ(data_error([&] { read_odometry_csv(p); }),
            p + ":1: expected header starting with 't_s,distance_m', got 't,d'");
}

TEST(LogsOdometry, WriterRoundTrip) {
  Files f;
  const std::string p = f.dir.file("odometry/encoder.csv");
  std::vector<OdomSample> rows;
  for (int i = 0; i < 1000; ++i) rows.push_back({i * 0.01, std::sin(i * 0.1) * 0.3 + i * 0.002});
  write_odometry_csv(p, rows);
  auto back = read_odometry_csv(p);
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(back[i].t_s, rows[i].t_s);
    ASSERT_EQ(back[i].distance_m, rows[i].distance_m);
  }
  write_odometry_csv(p, {{0, 0.1}, {0.5, 1e-7}});
  EXPECT_EQ(read_file(p), "t_s,distance_m\n0,0.1\n0.5,1e-07\n");
}

// ---------- cmd.csv ----------

TEST(LogsCmd, ReadsAndChecksSpeed) {
  Files f;
  auto p = f.put("cmd.csv", "t_s,speed_mps\n0,0.2\n10,-0.2\n20,9.99\n");
  auto rows = read_cmd_csv(p);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1].speed_mps, -0.2);
  p = f.put("cmd2.csv", "t_s,speed_mps\n0,0.2\n1,12\n");
  EXPECT_EQ(data_error([&] { read_cmd_csv(p); }),
            p + ":3:speed_mps: implausible speed: 12 m/s (expected |speed| < 10)");
  p = f.put("cmd3.csv", "t_s,speed_mps\n0,-10\n");
  EXPECT_EQ(data_error([&] { read_cmd_csv(p); }),
            p + ":2:speed_mps: implausible speed: -10 m/s (expected |speed| < 10)");
  p = f.put("cmd4.csv", "t_s,speed_mps\n1,0\n0,0\n");
  EXPECT_EQ(data_error([&] { read_cmd_csv(p); }), p + ":3:t_s: time goes backwards: t_s 0 after 1");
}

TEST(LogsCmd, WriterRoundTrip) {
  Files f;
  const std::string p = f.dir.file("cmd.csv");
  write_cmd_csv(p, {{0, 0.2}, {3.5, 0}, {7, -0.15}});
  EXPECT_EQ(read_file(p), "t_s,speed_mps\n0,0.2\n3.5,0\n7,-0.15\n");
  auto back = read_cmd_csv(p);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].speed_mps, -0.15);
  EXPECT_EQ(data_error([&] { write_cmd_csv(p, {{0, 11}}); }),
            p + ":2:speed_mps: implausible speed: 11 m/s (expected |speed| < 10) (nothing written)");
  EXPECT_EQ(read_cmd_csv(p).size(), 3u);  // the earlier file is untouched
}

// ---------- reads.csv ----------

TEST(LogsReads, ReadsAndNormalisesEpc) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "0.1,e2801160600002084a1b2c3d,1,-61.5,3.25\n0.1,DEADBEEF,2,-70,0\n");
  auto rows = read_reads_csv(p);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].epc, "E2801160600002084A1B2C3D");
  EXPECT_EQ(rows[0].antenna, 1);
  EXPECT_EQ(rows[0].rssi_dbm, -61.5);
  EXPECT_EQ(rows[0].phase_rad, 3.25);
  EXPECT_TRUE(std::isnan(rows[0].freq_khz));  // no freq_khz column
  EXPECT_EQ(rows[1].epc, "DEADBEEF");         // stray tags are just reads
  EXPECT_EQ(rows[1].antenna, 2);
}

TEST(LogsReads, OptionalFrequencyColumn) {
  Files f;
  auto p = f.put("reads.csv",
                 "t_s,epc,antenna,rssi_dbm,phase_rad,freq_khz\n"
                 "0,AB,1,-60,1,902750\n"
                 "0.01,AB,1,-60,1,\n"        // channel not reported for this read
                 "0.02,AB,1,-60,1\n");       // cell left off entirely
  auto rows = read_reads_csv(p);
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0].freq_khz, 902750.0);
  EXPECT_TRUE(std::isnan(rows[1].freq_khz));
  EXPECT_TRUE(std::isnan(rows[2].freq_khz));
}

TEST(LogsReads, FrequencyChecks) {
  Files f;
  const std::string h = "t_s,epc,antenna,rssi_dbm,phase_rad,freq_khz\n";
  auto p = f.put("r1.csv", h + "0,AB,1,-60,1,915\n");  // MHz by mistake
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }),
            p + ":2:freq_khz: implausible carrier frequency: 915 kHz (expected 100000..10000000 kHz, e.g. 915250)");
  p = f.put("r2.csv", h + "0,AB,1,-60,1,nan\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:freq_khz: expected a finite number, got 'nan'");
  p = f.put("r3.csv", h + "0,AB,1,-60,1,2.4e7\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }),
            p + ":2:freq_khz: implausible carrier frequency: 2.4e7 kHz (expected 100000..10000000 kHz, e.g. 915250)");
}

TEST(LogsReads, BadEpc) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "0,E200-34G1,1,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:epc: expected the EPC as hex text, got 'E200-34G1'");
  p = f.put("reads2.csv", kReadsHeader + "0,,1,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:epc: empty EPC, expected hex text");
  p = f.put("reads3.csv", kReadsHeader + "0,0xE200,1,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:epc: expected the EPC as hex text, got '0xE200'");
}

TEST(LogsReads, Antenna) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "0,AB,1,-60,1\n0,AB,0,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":3:antenna: antenna (reader port) must be >= 1, got 0");
  p = f.put("reads2.csv", kReadsHeader + "0,AB,-2,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:antenna: antenna (reader port) must be >= 1, got -2");
  p = f.put("reads3.csv", kReadsHeader + "0,AB,1.5,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:antenna: expected an integer, got '1.5'");
  p = f.put("reads4.csv", kReadsHeader + "0,AB,3000000000,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }),
            p + ":2:antenna: antenna (reader port) out of range, got 3000000000");
}

TEST(LogsReads, AbsurdRssi) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "0,AB,1,45,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:rssi_dbm: absurd RSSI: 45 dBm (expected -150..30)");
  p = f.put("reads2.csv", kReadsHeader + "0,AB,1,-150.5,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:rssi_dbm: absurd RSSI: -150.5 dBm (expected -150..30)");
  p = f.put("reads3.csv", kReadsHeader + "0,AB,1,-150,1\n0,AB,1,30,1\n");  // bounds included
  EXPECT_EQ(read_reads_csv(p).size(), 2u);
  p = f.put("reads4.csv", kReadsHeader + "0,AB,1,NaN,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:rssi_dbm: expected a finite number, got 'NaN'");
}

TEST(LogsReads, PhaseRange) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "0,AB,1,-60,7\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":2:phase_rad: phase out of range: 7 rad (expected 0..2*pi)");
  p = f.put("reads2.csv", kReadsHeader + "0,AB,1,-60,-0.1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }),
            p + ":2:phase_rad: phase out of range: -0.1 rad (expected 0..2*pi)");
  p = f.put("reads3.csv", kReadsHeader + "0,AB,1,-60,6.2832\n");  // 2 pi + 7e-6: beyond rounding
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }),
            p + ":2:phase_rad: phase out of range: 6.2832 rad (expected 0..2*pi)");
}

TEST(LogsReads, TwoPiWrapsToZero) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "0,AB,1,-60,6.283185307179586\n0,AB,1,-60,6.2831853072\n"
                                             "0,AB,1,-60,6.28318530717\n0,AB,1,-60,-0\n");
  auto rows = read_reads_csv(p);
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[0].phase_rad, 0.0);
  EXPECT_EQ(rows[1].phase_rad, 0.0);  // 2 pi rounded up in the 10th decimal
  EXPECT_EQ(rows[2].phase_rad, 6.28318530717);  // just below 2 pi: kept
  EXPECT_EQ(rows[3].phase_rad, 0.0);
  EXPECT_FALSE(std::signbit(rows[3].phase_rad));
}

TEST(LogsReads, TimeOrder) {
  Files f;
  auto p = f.put("reads.csv", kReadsHeader + "1.25,AB,1,-60,1\n1.25,CD,2,-61,2\n1.2,AB,1,-60,1\n");
  EXPECT_EQ(data_error([&] { read_reads_csv(p); }), p + ":4:t_s: time goes backwards: t_s 1.2 after 1.25");
}

TEST(LogsReads, WriterRoundTripWithFrequency) {
  Files f;
  const std::string p = f.dir.file("rfid/reads.csv");
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> phase(0, kTwoPi);
  std::uniform_int_distribution<int> chan(0, 49);
  std::vector<RfidRead> rows;
  for (int i = 0; i < 300; ++i) {
    RfidRead r;
    r.t_s = i / 70.0;
    r.epc = i % 3 ? "E28011606000020A" : "e28011606000020b";
    r.antenna = 1 + i % 2;
    r.rssi_dbm = -40 - 0.5 * (i % 60);
    r.phase_rad = phase(rng);
    r.freq_khz = i % 10 == 9 ? std::nan("") : 902750 + 500.0 * chan(rng);
    rows.push_back(r);
  }
  write_reads_csv(p, rows, true);
  EXPECT_EQ(read_file(p).substr(0, 46), "t_s,epc,antenna,rssi_dbm,phase_rad,freq_khz\n0,");
  auto back = read_reads_csv(p);
  ASSERT_EQ(back.size(), rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    ASSERT_EQ(back[i].t_s, rows[i].t_s);
    ASSERT_EQ(back[i].epc, i % 3 ? "E28011606000020A" : "E28011606000020B");  // written upper case
    ASSERT_EQ(back[i].antenna, rows[i].antenna);
    ASSERT_EQ(back[i].rssi_dbm, rows[i].rssi_dbm);
    ASSERT_EQ(back[i].phase_rad, rows[i].phase_rad);
    if (std::isnan(rows[i].freq_khz))
      ASSERT_TRUE(std::isnan(back[i].freq_khz)) << i;
    else
      ASSERT_EQ(back[i].freq_khz, rows[i].freq_khz) << i;
  }
}

TEST(LogsReads, WriterWithoutFrequency) {
  Files f;
  const std::string p = f.dir.file("reads.csv");
  write_reads_csv(p, {{0.5, "ab12", 2, -61.5, kTwoPi, 915250}}, false);
  EXPECT_EQ(read_file(p), kReadsHeader + "0.5,AB12,2,-61.5,0\n");  // 2 pi written as 0
  auto back = read_reads_csv(p);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_TRUE(std::isnan(back[0].freq_khz));
}

TEST(LogsReads, WriterRefusesBadReads) {
  Files f;
  const std::string p = f.dir.file("reads.csv");
  const double nan = std::nan("");
  EXPECT_EQ(data_error([&] { write_reads_csv(p, {{0, "xyz", 1, -60, 1, nan}}, false); }),
            p + ":2:epc: expected the EPC as hex text, got 'xyz' (nothing written)");
  EXPECT_EQ(data_error([&] { write_reads_csv(p, {{0, "AB", 0, -60, 1, nan}}, false); }),
            p + ":2:antenna: antenna (reader port) must be >= 1, got 0 (nothing written)");
  EXPECT_EQ(data_error([&] { write_reads_csv(p, {{0, "AB", 1, 31, 1, nan}}, false); }),
            p + ":2:rssi_dbm: absurd RSSI: 31 dBm (expected -150..30) (nothing written)");
  EXPECT_EQ(data_error([&] { write_reads_csv(p, {{0, "AB", 1, -60, 1, 915}}, true); }),
            p + ":2:freq_khz: implausible carrier frequency: 915 kHz (expected 100000..10000000 kHz, e.g. 915250)"
                " (nothing written)");
  // Without the column, freq_khz is not written and so not checked.
  write_reads_csv(p, {{0, "AB", 1, -60, 1, 915}}, false);
  EXPECT_EQ(read_reads_csv(p).size(), 1u);
}

// ---------- tags.csv ----------

TEST(LogsTags, Reads) {
  Files f;
  auto p = f.put("tags.csv", "epc,chainage_m,side\ne2001,1.0,crown\nE2002,2.05,left\n");
  auto rows = read_tags_csv(p);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].epc, "E2001");
  EXPECT_EQ(rows[0].chainage_m, 1.0);
  EXPECT_EQ(rows[1].chainage_m, 2.05);
}

TEST(LogsTags, DuplicateTag) {
  Files f;
  auto p = f.put("tags.csv", "epc,chainage_m\nE200AB,1\nE200AC,2\n\nE200AB,3\n");
  EXPECT_EQ(data_error([&] { read_tags_csv(p); }), p + ":5:epc: duplicate tag E200AB, already on line 2");
  // Case does not make a different tag.
  p = f.put("tags2.csv", "epc,chainage_m\ne200ab,1\nE200AB,3\n");
  EXPECT_EQ(data_error([&] { read_tags_csv(p); }), p + ":3:epc: duplicate tag E200AB, already on line 2");
}

TEST(LogsTags, Errors) {
  Files f;
  auto p = f.put("tags.csv", "epc,chainage_m\nE2 00,1\n");
  EXPECT_EQ(data_error([&] { read_tags_csv(p); }), p + ":2:epc: expected the EPC as hex text, got 'E2 00'");
  p = f.put("tags2.csv", "epc,chainage_m\nE200,1m\n");
  EXPECT_EQ(data_error([&] { read_tags_csv(p); }), p + ":2:chainage_m: expected a number, got '1m'");
  p = f.put("tags3.csv", "epc,chainage_m\nE200,inf\n");
  EXPECT_EQ(data_error([&] { read_tags_csv(p); }), p + ":2:chainage_m: expected a finite number, got 'inf'");
  p = f.put("tags4.csv", "chainage_m,epc\n");
  EXPECT_EQ(data_error([&] { read_tags_csv(p); }),
            p + ":1: expected header starting with 'epc,chainage_m', got 'chainage_m,epc'");
}

TEST(LogsTags, WriterRoundTrip) {
  Files f;
  const std::string p = f.dir.file("rfid/tags.csv");
  write_tags_csv(p, {{"e2001", 0.95}, {"E2002", 2.1}, {"E2003", -0.5}});
  EXPECT_EQ(read_file(p), "epc,chainage_m\nE2001,0.95\nE2002,2.1\nE2003,-0.5\n");
  auto back = read_tags_csv(p);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[2].epc, "E2003");
  EXPECT_EQ(back[2].chainage_m, -0.5);
  EXPECT_EQ(data_error([&] { write_tags_csv(p, {{"AA", 1}, {"BB", 2}, {"aa", 3}}); }),
            p + ":4:epc: duplicate tag AA, already on line 2 (nothing written)");
  EXPECT_EQ(read_tags_csv(p).size(), 3u);  // previous file still intact
}

}}  // namespace PIPESCAN_TEST_UNIT
