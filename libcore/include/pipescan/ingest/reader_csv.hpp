#pragma once
// A UHF reader's own CSV export, read beside the bags instead of an RFID topic: one header row,
// columns found by name (case-insensitive; the topic map's rfid_fields, and rfid_csv_time for
// the Unix time of each read in rfid_csv_time_unit), any other columns ignored.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "pipescan/deploy/deployment.hpp"
#include "pipescan/ingest/topics.hpp"

namespace pipescan::ingest {

// The reads with their time in ns since the epoch. Throws DataError(path, line, column, ...) on
// a missing column, a cell that is not a number, an EPC that is not hex, an antenna < 1.
std::vector<std::pair<int64_t, deploy::RfidRead>> read_reader_csv(const std::string& path, const TopicMap& map,
                                                                  bool* with_freq);

}  // namespace pipescan::ingest
