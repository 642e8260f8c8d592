// Outputs that must not be written, through the real executables (docs/quickstart.md, common
// behaviour): an output over a deployment's raw data or another input (exit 2, both paths named,
// nothing changed), an output that is a FIFO, a device, a symbolic link or a folder (exit 2, left
// as it was), stdout that cannot be written (exit 1), a full disk (exit 1, the previous outputs
// intact, no temp file left), and pipelines/nightly over folder names a shell or make would act
// on (reported failed, nothing run).
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <opencv2/imgproc.hpp>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/render.hpp"
#include "test_imgcodecs.hpp"
#include "test_support.hpp"

namespace { namespace PIPESCAN_TEST_UNIT {  // this source's own names in a unity batch

using namespace pipescan;
namespace fs = std::filesystem;

namespace {

// Single-quoted for sh (names here may hold quotes).
std::string q(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// A small valid deployment without frames (checkdeploy passes it; the pipeline makes
// checkdeploy.txt alone), plus placeholder frames and calibration: the path checks run before
// any input is read.
void make_deployment(const std::string& dir, bool placeholders = true) {
  deploy::DeploymentMeta m;
  m.pipe_id = "SW-000123";
  m.stage = "pre";
  m.date = "2026-11-03";
  m.nominal_diameter_mm = 445;
  deploy::write_deployment_yml(dir + "/deployment.yml", m);
  deploy::write_odometry_csv(dir + "/odometry/encoder.csv", {{0.0, 0.0}, {0.1, 0.02}, {0.2, 0.04}});
  deploy::write_reads_csv(dir + "/rfid/reads.csv",
                          {{0.0, "E2001", 1, -61.5, 1.0, 902750}, {0.05, "E2001", 2, -63.0, 2.0, 902750}}, true);
  deploy::write_tags_csv(dir + "/rfid/tags.csv", {{"E2001", 1.0}});
  if (!placeholders) return;
  test::write_file(dir + "/frames/frames.csv", "frame,t_s\n0,0\n");
  test::write_file(dir + "/frames/left/000000.png", "placeholder");
  test::write_file(dir + "/calib/stereo.yml", "placeholder");
}

// Every file under `dir` with its bytes (and every entry's kind).
std::map<std::string, std::string> snapshot(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const std::string rel = fs::relative(it->path(), dir).string();
    const auto st = it->symlink_status();
    if (fs::is_symlink(st)) out[rel] = "-> " + fs::read_symlink(it->path()).string();
    else if (fs::is_regular_file(st)) out[rel] = test::read_file(it->path().string());
    else out[rel] = "<" + std::to_string(int(st.type())) + ">";
  }
  return out;
}

size_t hidden_files(const std::string& dir) {
  size_t n = 0;
  for (auto& e : fs::recursive_directory_iterator(dir)) n += e.path().filename().string()[0] == '.';
  return n;
}

// A tmpfs of `size` mounted at `dir` for the test's life (root only; mounted() false otherwise).
class SmallDisk {
 public:
  SmallDisk(const std::string& dir, const std::string& size) : dir_(dir) {
    fs::create_directories(dir);
    ok_ = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
    if (!ok_) why_ = std::strerror(errno);
  }
  ~SmallDisk() {
    if (ok_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return ok_; }
  const std::string& why() const { return why_; }
  // Writes a filler file until the disk is full.
  void fill() const {
    std::FILE* f = std::fopen((dir_ + "/filler").c_str(), "wb");
    ASSERT_NE(f, nullptr);
    std::vector<char> block(4096, 'x');
    while (std::fwrite(block.data(), 1, block.size(), f) == block.size()) {
    }
    std::fclose(f);
  }
  void unfill() const { fs::remove(dir_ + "/filler"); }

 private:
  std::string dir_, why_;
  bool ok_ = false;
};

}  // namespace

// ---- an output that is an input ----

TEST(SafeOutputs, NoToolWritesOverADeploymentsRawData) {
  test::TempDir t;
  const std::string d = t.file("dep");
  make_deployment(d);
  fs::create_directories(d + "/derived");
  test::write_file(t.file("model.json"), "{}");
  const auto before = snapshot(d);
  struct Case {
    std::string tool, args, output, input;
  };
  const std::vector<Case> cases = {
      {"undistort", "--images " + q(d) + " " + q(d + "/frames"), d + "/frames", d + "/frames"},
      {"report", q(d) + " " + q(d + "/derived") + " " + q(d + "/deployment.yml"), d + "/deployment.yml",
       d + "/deployment.yml"},
      {"pflocalise", q(d) + " " + q(t.file("model.json")) + " " + q(d + "/rfid/reads.csv"), d + "/rfid/reads.csv",
       d + "/rfid"},
      {"fitcircle", q(d) + " " + q(d + "/frames/frames.csv"), d + "/frames/frames.csv", d + "/frames"},
      {"triangulate", q(d) + " " + q(d + "/calib/stereo.yml"), d + "/calib/stereo.yml", d + "/calib"},
      {"gptrain", q(d) + " " + q(d + "/rfid/tags.csv"), d + "/rfid/tags.csv", d + "/rfid"},
      {"triangulate", "--circles " + q(d + "/frames/frames.csv") + " " + q(d) + " " + q(t.file("points.ply")),
       d + "/frames/frames.csv", d + "/frames"},
      {"heatmap", q(d) + " " + q(d + "/derived/rings") + " " + q(d + "/odometry"), d + "/odometry", d + "/odometry"},
      {"pflocalise", "--encoder-out " + q(d + "/odometry/encoder.csv") + " " + q(d) + " " + q(t.file("model.json")) +
                         " " + q(t.file("pf.csv")),
       d + "/odometry/encoder.csv", d + "/odometry"},
  };
  for (const Case& c : cases) {
    auto r = test::run_tool(c.tool, c.args);
    EXPECT_EQ(r.exit_code, 2) << c.tool << " " << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.tool + ": error: output " + c.output), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.input + ", an input of the deployment " + d), std::string::npos) << r.err;
  }
  EXPECT_EQ(snapshot(d), before);
  EXPECT_FALSE(fs::exists(t.file("points.ply")));
  EXPECT_FALSE(fs::exists(t.file("pf.csv")));
}

TEST(SafeOutputs, OutputThroughASymlinkedFolderIsStillRefused) {
  test::TempDir t;
  const std::string d = t.file("dep");
  make_deployment(d);
  fs::create_symlink(d + "/rfid", t.file("rfid-link"));
  const auto before = snapshot(d);
  auto r = test::run_tool("gptrain", q(d) + " " + q(t.file("rfid-link/tags.csv")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("output " + t.file("rfid-link/tags.csv") + " lies inside " + d + "/rfid"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("resolves to " + fs::canonical(d).string() + "/rfid/tags.csv"), std::string::npos) << r.err;
  // The deployment reached through a symlink, the output by its real path.
  fs::create_symlink(d, t.file("dep-link"));
  r = test::run_tool("fitcircle", q(t.file("dep-link")) + " " + q(d + "/frames/frames.csv"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(snapshot(d), before);
}

TEST(SafeOutputs, AnOutputEqualToAnInputFileIsRefused) {
  test::TempDir t;
  const std::string d = t.file("dep");
  make_deployment(d);
  test::write_file(t.file("poses.csv"), "t_s,chainage_m\n0,0\n");
  auto r = test::run_tool("raycast", "--poses " + q(t.file("poses.csv")) + " " + q(d) + " " + q(t.file("points.ply")) +
                                         " " + q(t.file("poses.csv")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(test::read_file(t.file("poses.csv")), "t_s,chainage_m\n0,0\n");
  test::write_file(t.file("scene.yml"), "placeholder");
  r = test::run_tool("pipesim", q(t.file("scene.yml")) + " " + q(t.file("scene.yml")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(test::read_file(t.file("scene.yml")), "placeholder");
}

// ---- outputs that are not regular files ----

TEST(SafeOutputs, FifoSymlinkAndFolderOutputsAreRefusedAndLeftAsTheyWere) {
  test::TempDir t;
  const std::string d = t.file("dep");
  make_deployment(d);
  const std::string fifo = t.file("fifo.csv"), link = t.file("link.csv"), real = t.file("real.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  test::write_file(real, "keep");
  fs::create_symlink(real, link);
  fs::create_directories(t.file("folder"));
  auto r = test::run_tool("fitcircle", q(d) + " " + q(fifo));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("fitcircle: error: " + fifo + ": cannot be an output: it is a FIFO (named pipe)"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
  r = test::run_tool("fitcircle", q(d) + " " + q(link));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(link + ": cannot be an output: it is a symbolic link"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(test::read_file(real), "keep");
  r = test::run_tool("fitcircle", q(d) + " " + q(t.file("folder")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(t.file("folder") + ": cannot be an output: it is a folder"), std::string::npos) << r.err;
  // An output folder that is a file.
  r = test::run_tool("heatmap", q(d) + " " + q(t.file("rings")) + " " + q(real));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(real + ": cannot be an output folder: it is a file"), std::string::npos) << r.err;
  EXPECT_EQ(test::read_file(real), "keep");
}

TEST(SafeOutputs, ACharacterDeviceOutputIsRefused) {
  // As root a rename would replace the device node itself: the test never gives the real
  // /dev/null as an output then, but a node of the same device made in a temp folder.
  test::TempDir t;
  const std::string d = t.file("dep");
  make_deployment(d);
  std::string dev = "/dev/null";
  if (::geteuid() == 0) {
    dev = t.file("null");
    if (::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) GTEST_SKIP() << "mknod: " << std::strerror(errno);
  }
  for (const std::string& tool : {"fitcircle", "gptrain"}) {
    auto r = test::run_tool(tool, q(d) + " " + q(dev));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(dev + ": cannot be an output: it is a character device"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::is_character_file(fs::symlink_status(dev)));
  }
  EXPECT_TRUE(fs::is_character_file(fs::symlink_status("/dev/null")));
}

TEST(SafeOutputs, AFifoInsideAnOutputFolderIsRefusedWhenWritten) {
  test::TempDir t;
  const std::string d = t.file("dep");
  make_deployment(d, false);
  deploy::write_stereo_yml(d + "/calib/stereo.yml", sim::default_rig(60, 100, 320, 180));
  const std::string fifo = t.file("out/rectification.yml");
  fs::create_directories(t.file("out"));
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto r = test::run_tool("undistort", q(d) + " " + q(t.file("out")));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(fifo + ": cannot be an output: it is a FIFO"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
  EXPECT_EQ(hidden_files(t.file("out")), 0u);
}

// ---- writes that fail ----

TEST(SafeOutputs, StdoutThatCannotBeWrittenIsAnError) {
  test::TempDir t;
  make_deployment(t.file("dep"));
  auto ok = test::run_shell(q(test::bin_dir() + "/checkdeploy") + " " + q(t.file("dep")) + " > /dev/null");
  ASSERT_EQ(ok.exit_code, 1) << ok.err;  // the placeholder frames and calibration are invalid
  make_deployment(t.file("valid"), false);
  ok = test::run_shell(q(test::bin_dir() + "/checkdeploy") + " " + q(t.file("valid")) + " > /dev/null");
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  auto r = test::run_shell(q(test::bin_dir() + "/checkdeploy") + " " + q(t.file("valid")) + " > /dev/full");
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("checkdeploy: error: standard output: write failed: No space left on device"), std::string::npos)
      << r.err;
  r = test::run_shell(q(test::bin_dir() + "/checkdeploy") + " --help > /dev/full");
  EXPECT_EQ(r.exit_code, 1) << r.err;
}

TEST(SafeOutputs, AFullDiskLeavesThePreviousOutputsIntact) {
  test::TempDir t;
  SmallDisk disk(t.file("disk"), "2m");
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a small tmpfs (needs root): " << disk.why();
  // undistort --images: the rectified pair and rectification.yml.
  const std::string d = t.file("dep");
  make_deployment(d, false);
  deploy::write_stereo_yml(d + "/calib/stereo.yml", sim::default_rig(60, 100, 320, 180));
  std::vector<deploy::FrameStamp> fr;
  for (int k = 0; k < 3; ++k) fr.push_back({k, k / 30.0});
  deploy::write_frames_csv(d + "/frames/frames.csv", fr);
  for (const char* cam : {"left", "right", "rgb"})
    for (int k = 0; k < 3; ++k) {
      cv::Mat img(180, 320, std::string(cam) == "rgb" ? CV_8UC3 : CV_8UC1, cv::Scalar::all(40));
      cv::circle(img, {160 + 10 * k, 90}, 40, cv::Scalar::all(200), 3);
      fs::create_directories(d + "/frames/" + cam);
      ASSERT_TRUE(test::imwrite(d + "/frames/" + cam + "/" + deploy::frame_file_name(k), img));
    }
  const std::string out = t.file("disk/rectified");
  auto r = test::run_tool("undistort", "-q --images " + q(d) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto good = snapshot(out);
  ASSERT_EQ(good.size(), 10u);  // left/ and right/ with 3 images each, rectification.yml and its sidecar
  disk.fill();
  r = test::run_tool("undistort", "-q --images --alpha 0.5 " + q(d) + " " + q(out));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
  EXPECT_EQ(snapshot(out), good);
  EXPECT_EQ(hidden_files(out), 0u);

  // The pipeline's checkdeploy step: no empty checkdeploy.txt that make would take for done.
  const std::string pipe_out = t.file("disk/derived");
  make_deployment(t.file("valid"), false);
  r = test::run_shell("make -s -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(t.file("valid")) +
                      " OUT=" + q(pipe_out) + " BIN=" + q(test::bin_dir()));
  EXPECT_NE(r.exit_code, 0) << r.out << r.err;
  EXPECT_FALSE(fs::exists(pipe_out + "/checkdeploy.txt"));
  EXPECT_FALSE(fs::exists(pipe_out + "/checkdeploy.txt.tmp"));
  disk.unfill();
  r = test::run_shell("make -s -f " + q(test::source_dir() + "/pipelines/deployment.mk") + " DEPLOY=" + q(t.file("valid")) +
                      " OUT=" + q(pipe_out) + " BIN=" + q(test::bin_dir()));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(test::read_file(pipe_out + "/checkdeploy.txt").find("deployment.yml"), std::string::npos);
}

TEST(SafeOutputs, AFullDiskKeepsPfCsvAndItsSidecarTogether) {
  const std::string scene = test::read_file(test::source_dir() + "/samples/scenes/lab-rfid-5m.yml");
  const std::string run = test::cached_simulation("pf-lab5", scene, "--seed 3");  // as test_pflocalise.cpp
  ASSERT_FALSE(run.empty());
  test::TempDir t;
  SmallDisk disk(t.file("disk"), "2m");
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a small tmpfs (needs root): " << disk.why();
  const std::string out = t.file("disk/poses/pf.csv");
  auto r = test::run_tool("pflocalise", "-q " + q(run) + " " + q(run) + " " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto good = snapshot(t.file("disk/poses"));
  ASSERT_EQ(good.size(), 4u);  // pf.csv, encoder.csv and their sidecars
  disk.fill();
  r = test::run_tool("pflocalise", "-q --seed 4 " + q(run) + " " + q(run) + " " + q(out));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("No space left on device"), std::string::npos) << r.err;
  EXPECT_EQ(snapshot(t.file("disk/poses")), good);
  EXPECT_EQ(hidden_files(t.file("disk/poses")), 0u);
}

// ---- pipelines over hostile folder names ----

namespace {
struct Nightly {
  test::TempDir t;
  std::string root = t.file("root");
  // The first four ran `id` through the pipelines before they checked names.
  std::vector<std::string> bad = {"evil`id>PWNED`x", "b&id>PWNED&", "a;id>PWNED", "$(id>PWNED)", "a b", "q'uote",
                                  "nl\nid>PWNED",   "colon:x",     "pct%x",      "hash#x",      "eq=x"};
  std::vector<std::string> good = {"good1", "Stra\xc3\x9f" "e-2,run+3@x"};
};

// make_deployment under a hostile name (OpenCV's writer cannot open some of them: made beside it,
// then renamed).
void make_named(const std::string& root, const std::string& name) {
  make_deployment(root + "/.staging", false);
  fs::create_directories(fs::path(root + "/" + name).parent_path());
  fs::rename(root + "/.staging", root + "/" + name);
}

// No file named PWNED anywhere under `dir`.
bool pwned(const std::string& dir) {
  for (auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() == "PWNED") return true;
  return false;
}
}  // namespace

TEST(SafePipelines, NightlyRefusesNamesItCannotCarryAndRunsNothingForThem) {
  Nightly n;
  for (const auto& name : n.bad) make_named(n.root, name);
  for (const auto& name : n.good) make_named(n.root, name);
  make_named(n.root, "sub dir/inner");  // a bad parent folder
  const std::string cmd = "cd " + q(n.t.path()) + " && " + q(test::source_dir() + "/pipelines/nightly") + " " +
                          q(n.root) + " --bin " + q(test::bin_dir());
  auto r = test::run_shell(cmd);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_FALSE(pwned(n.t.path())) << r.out;
  for (const auto& name : n.good) {
    EXPECT_NE(r.out.find(name + ": ok"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::exists(n.root + "/" + name + "/derived/checkdeploy.txt")) << name;
  }
  for (const auto& name : n.bad) EXPECT_FALSE(fs::exists(n.root + "/" + name + "/derived")) << name;
  EXPECT_FALSE(fs::exists(n.root + "/sub dir/inner/derived"));
  const size_t refused = size_t(std::count(r.out.begin(), r.out.end(), '\n'));
  EXPECT_GE(refused, n.bad.size() + 1);
  EXPECT_NE(r.out.find("nightly: 2 ok, 0 up to date, " + std::to_string(n.bad.size() + 1) + " failed"), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("evil\\`id\\>PWNED\\`x: failed: the path holds characters the pipeline cannot carry safely: "
                       "` > (docs/pipeline.md, section Paths)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("$'nl\\nid>PWNED': failed"), std::string::npos) << r.out;  // the newline shown
  // A second night: the good ones are up to date, the bad ones fail again, still nothing run.
  r = test::run_shell(cmd);
  EXPECT_NE(r.out.find("nightly: 0 ok, 2 up to date, " + std::to_string(n.bad.size() + 1) + " failed"), std::string::npos)
      << r.out;
  EXPECT_FALSE(pwned(n.t.path()));
}

TEST(SafePipelines, MakefilesRefuseNamesTheyCannotCarry) {
  Nightly n;
  const std::string mk = q(test::source_dir() + "/pipelines/deployment.mk");
  for (const auto& name : n.bad) {
    const std::string dep = n.root + "/" + name;
    make_named(n.root, name);
    auto r = test::run_shell("cd " + q(n.t.path()) + " && make -f " + mk + " DEPLOY=" + q(dep) + " BIN=" + q(test::bin_dir()));
    EXPECT_EQ(r.exit_code, 2) << name << "\n" << r.out << r.err;
    EXPECT_NE(r.err.find("the pipeline cannot carry this path safely"), std::string::npos) << name << ": " << r.err;
    EXPECT_FALSE(fs::exists(dep + "/derived")) << name;
    // OUT and the other paths too.
    r = test::run_shell("cd " + q(n.t.path()) + " && make -f " + mk + " DEPLOY=" + q(n.t.path()) + " OUT=" + q(dep + "/o") +
                        " BIN=" + q(test::bin_dir()));
    EXPECT_EQ(r.exit_code, 2) << name << "\n" << r.err;
    EXPECT_NE(r.err.find("OUT="), std::string::npos) << r.err;
    r = test::run_shell("cd " + q(n.t.path()) + " && make -f " + q(test::source_dir() + "/pipelines/compare.mk") +
                        " PRE=" + q(dep) + " POST=" + q(n.t.path()) + " BIN=" + q(test::bin_dir()));
    EXPECT_EQ(r.exit_code, 2) << name << "\n" << r.err;
    EXPECT_NE(r.err.find("PRE="), std::string::npos) << r.err;
  }
  EXPECT_FALSE(pwned(n.t.path()));
  // An accepted name (non-ASCII letters, , + @) goes through, quoted in every recipe.
  const std::string dep = n.root + "/" + n.good[1];
  make_named(n.root, n.good[1]);
  auto r = test::run_shell("make -s -f " + mk + " DEPLOY=" + q(dep) + " BIN=" + q(test::bin_dir()));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("pipeline: checkdeploy -> " + dep + "/derived/checkdeploy.txt"), std::string::npos) << r.out;
}

}}  // namespace PIPESCAN_TEST_UNIT
