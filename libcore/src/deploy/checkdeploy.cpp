// checkdeploy's tool side (deploy/checkdeploy.hpp): the check (check.cpp) and its report.
#include "pipescan/deploy/checkdeploy.hpp"

#include <cstdio>

#include "pipescan/core/log.hpp"

namespace pipescan::deploy {

CheckReport run_checkdeploy(const std::string& dir, const CheckOptions& options) {
  CheckReport report = check_deployment(dir, options);
  for (const auto& line : report.lines) std::printf("%s\n", line.c_str());
  if (!report.problems.empty())
    log::error(std::to_string(report.problems.size()) + " problem(s); first: " + report.problems.front());
  else
    log::info("deployment is valid");
  return report;
}

}  // namespace pipescan::deploy
