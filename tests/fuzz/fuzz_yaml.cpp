// OpenCV FileStorage YAML: deployment.yml, calib/stereo.yml (deploy/meta_calib.cpp) and pipesim's
// scene files (sim/scene.cpp).
#include "pipescan/deploy/deployment.hpp"
#include "pipescan/sim/scene.hpp"
#include "support.hpp"

using namespace pipescan;

PIPESCAN_FUZZ_TARGET(deployment_yml, nullptr, nullptr) {
  const std::string path = fuzz::write_input("deployment.yml", data, size);
  fuzz::expect_clean([&] { deploy::read_deployment_yml(path); });
}

PIPESCAN_FUZZ_TARGET(stereo_yml, nullptr, nullptr) {
  const std::string path = fuzz::write_input("stereo.yml", data, size);
  fuzz::expect_clean([&] { deploy::read_stereo_yml(path); });
}

PIPESCAN_FUZZ_TARGET(scene_yml, nullptr, nullptr) {
  // From memory; the path only anchors a relative calib_file (in the scratch folder: none there).
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::expect_clean([&] {
    sim::Scene scene = sim::parse_scene(text, fuzz::scratch_dir() + "/scene.yml");
    sim::deployment_meta(scene);
  });
}
