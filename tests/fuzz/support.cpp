// libFuzzer's hooks for pipescan_fuzz: the target is picked once by name, then every input and
// every mutation goes to it (support.hpp).
#include "support.hpp"

#include <opencv2/core.hpp>

#include <cstring>
#include <exception>
#include <typeinfo>
#include <filesystem>
#include <map>
#include <unistd.h>

#include "pipescan/core/log.hpp"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace pipescan::fuzz {

namespace {

std::map<std::string, Target>& registry() {
  static std::map<std::string, Target> r;
  return r;
}
const Target* g_target = nullptr;

std::string g_scratch;
void remove_scratch() {
  std::error_code ec;
  if (!g_scratch.empty()) std::filesystem::remove_all(g_scratch, ec);
}

// An exception no one catches (expect_clean lets through all but pipescan::Error).
[[noreturn]] void on_terminate() {
  std::string what = "std::terminate";
  if (std::exception_ptr e = std::current_exception()) {
    try {
      std::rethrow_exception(e);
    } catch (const std::exception& x) {
      what = std::string("an exception that is not a pipescan::Error: ") + typeid(x).name() + ": " + x.what();
    } catch (...) {
      what = "an exception of unknown type";
    }
  }
  finding(what);
}

}  // namespace

bool add_target(const Target& target) {
  registry()[target.name] = target;
  return true;
}

const std::string& scratch_dir() {
  if (g_scratch.empty()) {
    // In memory when it can be: some readers' tools write outputs and fsync them.
    const char* tmp = std::getenv("TMPDIR");
    std::string base = tmp && *tmp ? tmp : "/tmp";
    if (!tmp && ::access("/dev/shm", W_OK | X_OK) == 0) base = "/dev/shm";
    std::string tmpl = base + "/pipescan_fuzz.XXXXXX";
    if (!::mkdtemp(tmpl.data())) finding("cannot create a scratch folder under " + tmpl + ": " + std::strerror(errno));
    g_scratch = tmpl;
    std::atexit(remove_scratch);
  }
  return g_scratch;
}

std::string write_input(const std::string& name, const uint8_t* data, size_t size) {
  const std::string path = scratch_dir() + "/" + name;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || (size && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0)
    finding("cannot write the input to " + path + ": " + std::strerror(errno));
  return path;
}

std::string write_input(const std::string& name, const std::string& text) {
  return write_input(name, reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

bool verbose() {
  static const bool v = std::getenv("PIPESCAN_FUZZ_VERBOSE") != nullptr;
  return v;
}

void finding(const std::string& what) {
  std::fprintf(stderr, "pipescan_fuzz %s: FINDING: %s\n", g_target ? g_target->name : "?", what.c_str());
  std::fflush(stderr);
  std::abort();  // libFuzzer saves the input as crash-<sha1>
}

}  // namespace pipescan::fuzz

using namespace pipescan::fuzz;

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  std::string name;
  if (const char* env = std::getenv("PIPESCAN_FUZZ_TARGET")) name = env;
  if (name.empty() && *argc > 0) {
    name = std::filesystem::path((*argv)[0]).filename().string();
    if (name.rfind("fuzz_", 0) == 0) name = name.substr(5);
  }
  auto it = registry().find(name);
  if (it == registry().end()) {
    std::fprintf(stderr, "pipescan_fuzz: no target '%s'; run it as fuzz_<target> or with PIPESCAN_FUZZ_TARGET=<target>:",
                 name.c_str());
    for (const auto& [n, t] : registry()) std::fprintf(stderr, " %s", n.c_str());
    std::fprintf(stderr, "\n");
    std::exit(2);
  }
  g_target = &it->second;
  std::set_terminate(on_terminate);
  // Readers' progress and info lines would be most of the output; one thread: reproducible runs.
  pipescan::log::set_level(pipescan::log::Level::Quiet);
  cv::setNumThreads(1);
  if (g_target->setup) g_target->setup();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  g_target->run(data, size);
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned seed) {
  if (g_target->mutate) return g_target->mutate(data, size, max_size, seed);
  return LLVMFuzzerMutate(data, size, max_size);
}
