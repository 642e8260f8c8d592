#pragma once
// The loader of pipescan's dlopen'ed modules (libpipescan_imgcodecs, libpipescan_video): the
// first of the module beside the executable's folder (build/bin -> build/lib), next to the
// executable, where the build put it (build_path), then the loader's search path.
#include <string>

namespace pipescan::io {

// The handle of the first candidate that loads and has `probe_symbol`; nullptr with *error
// listing every candidate tried and why.
void* open_plugin(const std::string& name, const char* build_path, const char* probe_symbol, std::string* error);

}  // namespace pipescan::io
