#pragma once
// ingest's output folder: refuse to clobber, assemble beside the target as "<out>.partial",
// rename it into place at the end; a failed run (the object destroyed unpublished) removes it.
#include <filesystem>
#include <string>

namespace pipescan::ingest {

struct OutputFolder {
  std::filesystem::path out, part;
  std::string P;  // part + "/"
  bool published = false;
  ~OutputFolder();
};

void prepare_output(OutputFolder& f, const std::string& out_dir, bool force);
void publish(OutputFolder& f, const std::string& out_dir);

}  // namespace pipescan::ingest
