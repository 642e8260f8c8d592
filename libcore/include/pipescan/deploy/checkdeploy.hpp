#pragma once
// The checkdeploy tool: validates a deployment folder (deploy/check.hpp: check_deployment) and
// reports what it holds.
#include <string>

#include "pipescan/deploy/check.hpp"

namespace pipescan::deploy {

// Prints the report's lines on stdout (one per part and finding: the tool's output), then logs
// the first problem as an error or "deployment is valid". Returns the report: any problem means
// the folder is invalid (exit 1).
CheckReport run_checkdeploy(const std::string& dir, const CheckOptions& options);

}  // namespace pipescan::deploy
