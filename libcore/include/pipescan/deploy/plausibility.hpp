#pragma once
// Plausibility of a deployment's values against each other, before any tool spends work or
// memory on them: time spans of the logs (one bad time stamp must not make pflocalise emit a row
// every 0.1 s up to 1e308 s), the encoder's speed between rows and its coverage of the frames (a
// log that stops early or jumps 100 km places rings at wrong chainages), image sizes against a
// hard cap. Each check throws DataError naming the file, the line and what was expected; the
// limits are documented in docs/layout.md.
#include <string>
#include <vector>

#include "pipescan/deploy/deployment.hpp"

namespace pipescan::deploy {

// A log's rows (any time log of the contract) span at most this from its first row.
constexpr double kMaxLogSpanS = 86400;  // one day
// The wheel encoder: |distance change| <= kMaxEncoderSpeedMps * dt + kEncoderStepSlackM between
// rows (the robot scans at 0.1-0.5 m/s; the slack absorbs a tick of quantisation at equal stamps).
constexpr double kMaxEncoderSpeedMps = 2.0;
constexpr double kEncoderStepSlackM = 0.05;
// Every frame's time lies within the encoder's span widened by this (raycast, checkdeploy).
constexpr double kFrameCoverageSlackS = 1.0;
// Every other log (laser, cmd, imu, reads) lies within the reference log's span widened by this;
// the reference is the encoder, else frames.csv.
constexpr double kLogSpanSlackS = 60.0;
// An IR frame that is random bytes (a corrupted read-out): on a sparse grid of samples (every 4th
// column of about 48 rows) neighbouring pixels differ as much as unrelated ones (mean neighbour
// difference >= kNoiseNeighbourRatio x mean deviation from the mean) at an amplitude of at least
// kNoiseAmplitude x the brightest sample. pipescan's dark IR frames with their bright ring reach
// about 1.12 and 0.01; uniform noise 1.33 and 0.25. triangulate skips such a frame.
constexpr double kNoiseNeighbourRatio = 1.2;
constexpr double kNoiseAmplitude = 0.1;
bool noise_like_image(const cv::Mat& image);

// Rows a tool may generate from a time span at a step (pflocalise's --output-dt-s).
constexpr double kMaxGeneratedRows = 1e7;

// The measured bore (median over the rings of raycast's d_mean_mm) against deployment.yml's
// nominal_diameter_mm: raycast fails beyond this deviation (--max-diameter-deviation-pct widens
// it) and the report shows a banner. A wrong calibration (k1 = 50, fx doubled) measures a 124 or
// 694 mm pipe in a DN 445 one; ovality, defects and a liner move the median by a few percent.
constexpr double kMaxDiameterDeviationPct = 10;

// Median of the finite values (NaN when there is none).
double median_of_finite(std::vector<double> values);
// 100 (measured - nominal) / nominal.
double diameter_deviation_pct(double measured_mm, double nominal_mm);

// 1-based line of data row `index` (0 = the first row after the header) of a CSV file, blank
// lines skipped as the reader skips them; 0 when the file has fewer rows. For messages only.
long csv_row_line(const std::string& path, size_t index);

// "" when w x h is within io::kMaxImageSide and io::kMaxImagePixels (the PNG decoder's limits),
// else why not; for stereo.yml's sizes.
std::string image_size_problem(long long width, long long height);

// `t` of log `path` passes the one-day span from `first` (the log's first time); the reader's
// TimeOrder calls it for every row. "" when fine, else the reason.
std::string log_span_problem(double first_s, double t_s);

// odometry/encoder.csv as tools use it: at least one row, and no step faster than
// kMaxEncoderSpeedMps (plus the slack). Throws DataError(path, line, "distance_m", ...).
void check_encoder_plausible(const std::string& path, const std::vector<OdomSample>& encoder);

// Every frame time within the encoder's span +- kFrameCoverageSlackS. Throws DataError naming
// frames.csv's line and the encoder's span.
void check_frames_covered(const std::string& frames_path, const std::vector<FrameStamp>& frames,
                          const std::string& encoder_path, const std::vector<OdomSample>& encoder);

// Times `t` (row i of `path`) within [first, last] +- slack_s of the reference log `ref_path`.
// Throws DataError naming the first row outside.
void check_times_within(const std::string& path, const std::vector<double>& t, const std::string& ref_path,
                        double ref_first_s, double ref_last_s, double slack_s);

// The deployment's time logs against each other (checkdeploy): frames within the encoder (as
// check_frames_covered), every other present log within the reference's span +- kLogSpanSlackS.
// One line per problem; logs that do not read are left to their own checks.
std::vector<std::string> time_span_problems(const Deployment& d);

// Rows of one every `step_s` from t0 to t1 stay under kMaxGeneratedRows; throws DataError(path,
// "... more than 10000000 rows at <option> <step_s>") otherwise.
void check_generated_rows(const std::string& path, double t0_s, double t1_s, double step_s, const std::string& option);

}  // namespace pipescan::deploy
