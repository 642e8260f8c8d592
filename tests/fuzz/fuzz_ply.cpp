// PLY: io::read_ply (every format and element).
#include "pipescan/io/ply.hpp"
#include "support.hpp"

using namespace pipescan;

PIPESCAN_FUZZ_TARGET(ply, nullptr, nullptr) {
  const std::string path = fuzz::write_input("cloud.ply", data, size);
  fuzz::expect_clean([&] { io::read_ply(path); });
}
