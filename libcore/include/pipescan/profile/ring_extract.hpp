#pragma once
// Laser-ring extraction with sub-pixel peak location.
//
// The ring is a thin bright curve. A rough circle (fit_circle_points on laser_pixels) gives a
// centre; for each of N image angles around it, the intensity profile ACROSS the ring is taken
// along the image axis closest to the radial direction (a row where the ring is steep, a
// column where it is flat), at the fractional row/column of the rough crossing: samples on
// whole pixels along the profile, so the profile is never resampled in its own direction
// (resampling a ~2 px wide line biases its centre by several hundredths of a pixel). The peak
// is located by a least-squares Gaussian with a constant background (Levenberg-Marquardt on
// the samples within ~3 sigma, saturated samples left out), initialised by the log-parabola
// through the three top samples (the thesis's "highest intensity + Gaussian fit").
// Each sample carries a confidence in [0,1] from its peak height over the frame's noise.
#include <opencv2/core.hpp>
#include <vector>

#include "pipescan/profile/circle_fit.hpp"

namespace pipescan::profile {

// ---------- 1-D sub-pixel peak ----------
struct Peak {
  double pos = 0;         // sub-pixel position in sample units (index space of the profile)
  double height = 0;      // amplitude above the background (grey levels of the profile)
  double background = 0;  // fitted constant background
  double sigma = 0;       // Gaussian width (samples)
  double pos_std = 0;     // predicted std of pos from the fit's residual (samples)
  int saturated = 0;      // samples at the saturation level near the peak
  bool ok = false;
};

// The thesis's estimator: a parabola through the logs of the top sample and its two
// neighbours (exact for a noise-free sampled Gaussian without background).
Peak peak_log_parabola(const float* profile, int n, int imax);

// Least-squares Gaussian + constant background on the samples within `half_window` of the
// maximum `imax`; samples >= `saturation` are excluded (a clipped top is fitted by its flanks).
// Falls back to the log-parabola when the fit does not converge.
Peak peak_gaussian_fit(const float* profile, int n, int imax, int half_window = 5,
                       float saturation = 1e30f);

// ---------- the ring in one image ----------
struct RingSample {
  double angle_deg = 0;    // image angle of (u, v) around the rough centre: atan2(v - yc, u - xc), [0, 360)
  double u = 0, v = 0;     // sub-pixel ring centre line (pixel coordinates, OpenCV convention)
  double height = 0;       // peak above background (8-bit grey levels)
  double snr = 0;          // height / frame noise
  double pos_std_px = 0;   // predicted position std across the ring
  double confidence = 0;   // [0,1] from the SNR (and saturation)
  bool second_line = false;  // the profile holds another line past the peak's flanks (>= min_snr, >= 0.1 x height)
  bool saturated = false;
  bool valid = false;
};

struct RingExtractOptions {
  int angles = 1440;            // samples around the ring
  double search_px = 45;        // half-length of the profile around the rough circle
  double min_snr = 4;           // below: no sample (confidence 0)
  double good_snr = 30;         // at and above: confidence 1
  double threshold = 0;         // laser_pixels threshold (8-bit levels); 0 = Otsu
  int fit_half_window = 4;      // samples each side of the maximum in the Gaussian fit
};

struct Ring {
  Circle rough;                      // the rough circle used for the parametrisation
  std::vector<RingSample> samples;   // options.angles entries, in angle order (some invalid)
  double noise = 0;                  // robust background noise std (8-bit levels)
  int saturation_level = 255;        // of the source image (in its own units)
};

// `image`: 8- or 16-bit single channel (16-bit is treated in 8-bit units, /257).
// Throws DataError-free: an image without a ring returns rough.ok == false and no valid samples.
Ring extract_ring(const cv::Mat& image, const RingExtractOptions& options = {});

}  // namespace pipescan::profile
