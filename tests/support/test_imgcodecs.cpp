// The tests' image codecs: libpipescan_test_imgcodecs, dlopen'ed once per process.
#include "test_imgcodecs.hpp"

#include <dlfcn.h>

#include <mutex>
#include <stdexcept>

namespace pipescan::test {

namespace {

struct Codecs {
  void (*imread)(const std::string*, int, cv::Mat*) = nullptr;
  bool (*imwrite)(const std::string*, const cv::Mat*, const std::vector<int>*) = nullptr;
  bool (*imencode)(const std::string*, const cv::Mat*, std::vector<unsigned char>*, const std::vector<int>*) = nullptr;
  void (*imdecode)(const cv::Mat*, int, cv::Mat*) = nullptr;
};

template <class F>
void bind(void* lib, const char* name, F& f) {
  f = reinterpret_cast<F>(dlsym(lib, name));
  if (!f) throw std::runtime_error(std::string(PIPESCAN_TEST_IMGCODECS) + ": no symbol " + name);
}

// Throws when the module is missing (a build without it is broken, not a test to skip).
const Codecs& codecs() {
  static Codecs c;
  static std::once_flag once;
  std::call_once(once, [] {
    void* lib = dlopen(PIPESCAN_TEST_IMGCODECS, RTLD_NOW | RTLD_LOCAL);
    if (!lib) throw std::runtime_error(std::string("cannot load the tests' image codecs: ") + dlerror());
    bind(lib, "pipescan_test_imread", c.imread);
    bind(lib, "pipescan_test_imwrite", c.imwrite);
    bind(lib, "pipescan_test_imencode", c.imencode);
    bind(lib, "pipescan_test_imdecode", c.imdecode);
  });
  return c;
}

}  // namespace

cv::Mat imread(const std::string& path, int flags) {
  cv::Mat out;
  codecs().imread(&path, flags, &out);
  return out;
}

bool imwrite(const std::string& path, cv::InputArray img, const std::vector<int>& params) {
  const cv::Mat m = img.getMat();
  return codecs().imwrite(&path, &m, &params);
}

bool imencode(const std::string& ext, cv::InputArray img, std::vector<unsigned char>& buf,
              const std::vector<int>& params) {
  const cv::Mat m = img.getMat();
  return codecs().imencode(&ext, &m, &buf, &params);
}

cv::Mat imdecode(cv::InputArray buf, int flags) {
  const cv::Mat m = buf.getMat();
  cv::Mat out;
  codecs().imdecode(&m, flags, &out);
  return out;
}

}  // namespace pipescan::test
