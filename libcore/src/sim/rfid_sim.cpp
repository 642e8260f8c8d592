// UHF-RFID in a lined metal pipe, as a sum of circular-waveguide modes (docs/rfid-model.md).
//
// The tag (a label dipole on the lining) and the reader antenna (a directional panel on the
// robot) are coupled through the pipe's TE/TM modes. Each mode has its own propagation
// constant, attenuation and field pattern, so their coherent sum gives what the thesis saw:
// long range, ripple (beats between modes), a pattern that depends on where the tag sits and
// how it is oriented, and on which antenna looks at it. Evanescent modes give the near field.
// Randomness (tag and antenna individuality, run-to-run environment) enters as small random
// complex factors on each mode's coupling and as physical perturbations (lining moisture,
// robot roll); all of it is a deterministic function of the seeds.
#include "pipescan/sim/rfid_sim.hpp"
#include "pipescan/core/math.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <sstream>

#include "pipescan/core/error.hpp"

namespace pipescan::sim {

namespace {

using cd = std::complex<double>;
constexpr double kC_mps = 299792458.0;
constexpr double kEta0_ohm = 376.730313668;
constexpr double kMu0_h_per_m = 1.25663706212e-6;
constexpr double kDbPerNp = 8.685889638;
constexpr double kCoaxVelocityFactor = 0.66;  // RG-58 class cable between reader and antenna
constexpr double kTagThresholdSigmaDb = 1.0;  // scatter of the chip's power-up threshold read to read
constexpr double kApertureM = 0.05;           // near-field smoothing length of antenna and inlay
constexpr double kSubmergedLossDb = 30;       // one way, a label under a few cm of water
// Reader simulation: a tag is considered only where it comes within kReachMarginDb of being
// readable (probed every kReachStepM up to kMaxReachM); beyond, its read probability is < 1e-9.
constexpr double kReachMarginDb = 12;
constexpr double kReachStepM = 0.1;
constexpr double kMaxReachM = 30;
// Run-to-run perturbation at run_to_run_db = 2 (the thesis's +-2 dB); all scale with it.
// Calibrated (with roll_std_deg, the largest share) so that the per-point differences between
// two runs have a std of ~1.2 dB and ~80% of them fall within +-2 dB (docs/rfid-model.md).
constexpr double kRunEpsStd = 1.0e-3;         // effective permittivity of the core (humidity)
constexpr double kRunRadiusStd = 1.0e-3;      // effective radius (water film, deposits)
constexpr double kRunLiningLossStd = 0.08;    // lining loss tangent (moisture)
constexpr double kRunWaterLevelStd = 0.04;    // depth of the water in the invert
constexpr double kRunClutterStd = 0.055;      // complex scatter of each guided mode (debris, tether)

// ---------- deterministic randomness (no std distributions: identical on every platform) ----------
uint64_t mix(uint64_t a, uint64_t b) { return splitmix64(a ^ (splitmix64(b) + 0x632BE59BD9B4E019ULL)); }
uint64_t key(std::initializer_list<uint64_t> parts) {
  uint64_t h = 0x6A09E667F3BCC908ULL;
  for (uint64_t p : parts) h = mix(h, p);
  return h;
}
uint64_t hash_text(const std::string& s) {
  uint64_t h = 1469598103934665603ULL;  // FNV-1a
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ULL;
  }
  return splitmix64(h);
}
// Salts that keep the random streams of different purposes apart.
enum Salt : uint64_t {
  kSaltTagIntrinsic = 11, kSaltTagMount, kSaltAntenna, kSaltBody, kSaltCable, kSaltRunEnv, kSaltRunClutter,
  kSaltRunRoll, kSaltReader, kSaltHop, kSaltReadNoise
};

class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  uint64_t next() { return splitmix64(s_++ * 0xD1B54A32D192ED03ULL + 0x8BB84B93962EACC9ULL); }
  double uniform() { return (double((next() >> 11)) + 0.5) * 0x1.0p-53; }  // (0,1)
  double normal() {
    double u1 = uniform(), u2 = uniform();
    return std::sqrt(-2 * std::log(u1)) * std::cos(kTwoPi * u2);
  }
  // E|z|^2 = 1. Two statements: a call's arguments are evaluated in an unspecified order (GCC
  // drew the imaginary part first, clang the real part, giving other tags).
  cd cnormal() {
    const double im = normal();
    const double re = normal();
    return cd(re, im) * std::sqrt(0.5);
  }
  double exponential() { return -std::log(uniform()); }

 private:
  uint64_t s_;
};

double wrap_2pi(double x) {
  double w = std::fmod(x, kTwoPi);
  if (w < 0) w += kTwoPi;
  if (w >= kTwoPi) w = 0;  // fmod rounding can land exactly on 2 pi
  return w;
}

// ---------- Bessel helpers ----------
double jn(int n, double x) { return std::cyl_bessel_j(double(n), x); }
double djn(int n, double x) { return n == 0 ? -jn(1, x) : 0.5 * (jn(n - 1, x) - jn(n + 1, x)); }
// n J_n(x) / x, finite at x -> 0
double jn_over_x(int n, double x) {
  if (n == 0) return 0;
  if (x < 1e-8) return n == 1 ? 0.5 : 0.0;
  return n * jn(n, x) / x;
}

// Roots of f on (x0, x1] by scanning and bisection.
template <class F>
std::vector<double> roots(F f, double x0, double x1) {
  std::vector<double> out;
  const double step = 0.01;
  double a = x0, fa = f(a);
  for (double b = x0 + step; b <= x1 + step; b += step) {
    double fb = f(b);
    if (fa == 0) {
      out.push_back(a);
    } else if ((fa < 0) != (fb < 0)) {
      double lo = a, hi = b, flo = fa;
      for (int i = 0; i < 60; ++i) {
        double mid = 0.5 * (lo + hi), fm = f(mid);
        if ((fm < 0) == (flo < 0)) { lo = mid; flo = fm; } else { hi = mid; }
      }
      double r = 0.5 * (lo + hi);
      if (r <= x1) out.push_back(r);
    }
    a = b;
    fa = fb;
  }
  return out;
}

// One mode (one polarisation) of a circular guide of metal radius a.
struct Mode {
  bool te = true;
  int n = 0, m = 1;
  int pol = 0;            // 0: cos(n phi) variant, 1: sin(n phi) (n > 0 only)
  double chi = 0;         // Bessel zero: chi'_nm (TE) or chi_nm (TM)
  double kc_per_m = 0;    // cutoff wavenumber chi / a
  double norm = 0;        // N so that the transverse field has unit power norm
  double lining_t = 0;    // integral over the lining of |e_t|^2 (E_r / eps' inside), for dielectric loss
  double lining_z = 0;    // same for the axial shape N J_n (TM), to be scaled by (kc/beta)^2
  double skew = 1;        // sqrt(1 - (n/chi)^2): chord of the mode's rays relative to the diameter
  double water = 0;       // integral over the water segment of |E|^2 (E normal to the surface / eps_w)
  double water_z = 0;     // same for the axial shape (TM), to be scaled by (kc/beta)^2
};

// Transverse field (e_r, e_phi) and the axial shape (e_z = j kc/beta * ez_shape) at (r, phi).
struct FieldAt {
  double er, ephi, ez_shape;
};
FieldAt field_at(const Mode& md, double r_m, double phi_rad) {
  double x = md.kc_per_m * r_m;
  double jv = jn(md.n, x), dj = djn(md.n, x), jx = jn_over_x(md.n, x);
  double c = std::cos(md.n * phi_rad), s = std::sin(md.n * phi_rad);
  FieldAt f{};
  if (md.te) {
    if (md.pol == 0) { f.er = jx * s; f.ephi = dj * c; } else { f.er = -jx * c; f.ephi = dj * s; }
    f.ez_shape = 0;
  } else {
    if (md.pol == 0) { f.er = dj * c; f.ephi = -jx * s; f.ez_shape = jv * c; }
    else { f.er = dj * s; f.ephi = jx * c; f.ez_shape = jv * s; }
  }
  f.er *= md.norm;
  f.ephi *= md.norm;
  f.ez_shape *= md.norm;
  return f;
}

// Integrals over the water segment (the part of the section within `depth` of the invert, y
// down in the pipe frame): horizontal and axial fields enter the water as they are, the
// vertical (normal) one divided by |eps_w| (D continuous).
void water_integrals(Mode& md, double a_in, double depth, double eps_abs) {
  if (depth <= 0) return;
  const int ny = 24, nx = 32;
  double y0 = a_in - depth, dy = depth / ny, sum = 0, sum_z = 0;
  for (int iy = 0; iy < ny; ++iy) {
    double y = y0 + (iy + 0.5) * dy;
    double half = std::sqrt(std::max(0.0, a_in * a_in - y * y)), dx = 2 * half / nx;
    for (int ix = 0; ix < nx; ++ix) {
      double x = -half + (ix + 0.5) * dx;
      double r = std::hypot(x, y), phi = std::atan2(x, -y);
      FieldAt f = field_at(md, r, phi);
      double ex = f.er * std::sin(phi) + f.ephi * std::cos(phi);
      double ey = -f.er * std::cos(phi) + f.ephi * std::sin(phi);
      sum += (ex * ex + ey * ey / (eps_abs * eps_abs)) * dx * dy;
      sum_z += f.ez_shape * f.ez_shape * dx * dy;
    }
  }
  md.water = sum;
  md.water_z = md.te ? 0 : sum_z;
}

// Integral of (A^2 + B^2) r dr over [r0, r1] with A, B the radial profiles (unnormalised).
double radial_integral(const Mode& md, double r0, double r1, double er_scale, bool axial) {
  const int n_int = 400;  // Simpson, even
  double h = (r1 - r0) / n_int, sum = 0;
  for (int i = 0; i <= n_int; ++i) {
    double r = r0 + i * h, x = md.kc_per_m * r;
    double v;
    if (axial) {
      double j = jn(md.n, x);
      v = j * j;
    } else {
      double jx = jn_over_x(md.n, x), dj = djn(md.n, x);
      double er = md.te ? jx : dj, ephi = md.te ? dj : jx;
      v = er * er * er_scale * er_scale + ephi * ephi;
    }
    double w = (i == 0 || i == n_int) ? 1 : (i % 2 ? 4 : 2);
    sum += w * v * r;
  }
  return sum * h / 3;
}

std::vector<Mode> find_modes(double a_m, double kc_max_per_m, double lining_m, double eps_r) {
  std::vector<Mode> modes;
  double xmax = kc_max_per_m * a_m;
  for (int n = 0; n <= int(xmax) + 1; ++n) {
    for (int te = 1; te >= 0; --te) {
      auto f = [n, te](double x) { return te ? djn(n, x) : jn(n, x); };
      std::vector<double> z = roots(f, 0.5, xmax);
      for (size_t i = 0; i < z.size(); ++i) {
        for (int pol = 0; pol < (n == 0 ? 1 : 2); ++pol) {
          Mode md;
          md.te = te;
          md.n = n;
          md.m = int(i) + 1;
          md.pol = pol;
          md.chi = z[i];
          md.kc_per_m = z[i] / a_m;
          double ang = n == 0 ? kTwoPi : kPi;
          md.norm = 1 / std::sqrt(ang * radial_integral(md, 0, a_m, 1, false));
          double r_in = std::max(0.0, a_m - lining_m);
          if (lining_m > 0) {
            md.lining_t = md.norm * md.norm * ang * radial_integral(md, r_in, a_m, 1 / eps_r, false);
            md.lining_z = te ? 0 : md.norm * md.norm * ang * radial_integral(md, r_in, a_m, 1, true);
          }
          md.skew = std::max(0.2, std::sqrt(std::max(0.0, 1 - double(n * n) / (z[i] * z[i]))));
          modes.push_back(md);
        }
      }
    }
  }
  std::sort(modes.begin(), modes.end(), [](const Mode& x, const Mode& y) { return x.kc_per_m < y.kc_per_m; });
  return modes;
}

// A mode's propagation at one carrier, for one state of the environment.
struct ModeProp {
  cd gamma;      // alpha + j beta (1/m); evanescent: real
  cd z_half;     // -Z/2 (ohm): modal Green's-function weight
  cd ez_factor;  // j kc / beta_c (TM axial field relative to the transverse field)
  double cos_theta;  // Brillouin ray angle: beta/k (0 for evanescent)
};

struct Environment {
  double eps_scale = 1;     // relative permittivity of the air/vapour core (moisture): k^2 -> k^2 eps
  double radius_scale = 1;  // effective metal radius (water film, deposits)
  double loss_scale = 1;    // lining loss tangent (moisture)
  double water_scale = 1;   // depth of the water in the invert relative to the configured one
};

// One run's environment, shared by all its tags: propagation over the hop set, robot roll.
struct RunState {
  uint64_t run_seed = 0;
  Environment env;
  // Roll wander: a mean plus three slow sinusoids along the chainage; std ~roll_std_deg * s.
  std::array<double, 3> roll_amp{}, roll_wavelength_m{}, roll_phase{};
  double roll_mean_deg = 0;
  std::vector<std::vector<ModeProp>> prop_by_channel;  // for the configured hop set
};

struct Vec3c {
  cd x, y, z;
};
cd dot(const Vec3c& a, double ex, double ey, double ez) { return a.x * ex + a.y * ey + a.z * ez; }

}  // namespace

// ---------- the model ----------
struct RfidModel::Impl {
  RfidConfig cfg;
  double a_inner_m = 0, a_metal_m = 0;
  std::vector<Mode> modes;
  int n_max = 0;  // highest azimuthal order among the modes
  std::vector<double> channels_khz;
  double q_pattern = 1;      // element-pattern exponent from the antenna's directivity
  double back_level = 0.1;   // element-pattern floor (front-to-back ratio)

  struct AntennaData {
    double r_m = 0;
    std::vector<double> jn_a, djn_a, jx_a;  // Bessel values at the antenna radius, per mode
    double cable_m = 0;
    double port_phase_rad = 0;
    double port_gain_db = 0;
    // Individual random modal coupling, per mode and per arrival side in the robot's frame
    // (0: wave arriving from the robot's front, 1: from its back).
    std::vector<std::array<cd, 2>> factor;
  };
  std::vector<AntennaData> ant;

  // Run states by run seed, shared by the tags prepared for that run (each holds the
  // propagation table of the whole hop set, ~0.3 MB).
  mutable std::mutex run_mutex;
  mutable std::map<uint64_t, std::weak_ptr<const RunState>> runs;
  std::shared_ptr<const RunState> run_state(uint64_t run_seed) const;

  // Element-pattern factor tabulated against cos(theta) in [0,1], per antenna, facing, side.
  static constexpr int kEfN = 101;
  std::vector<std::array<std::array<std::array<double, kEfN>, 2>, 2>> efactor;  // [ant][facing][sigma]

  double element_pattern(double c) const {
    double v = std::pow(std::max(0.0, 0.5 * (1 + c)), q_pattern);
    return std::max(v, back_level);
  }

  // Boresight and polarisation of antenna i in the pipe frame, for robot roll (deg) and facing.
  void antenna_geometry(int i, int facing, double roll_deg, double& r_m, double& phi_pipe, double b[3],
                        Vec3c& q) const {
    const AntennaConfig& ac = cfg.antennas[i];
    double phi = (ac.clock_deg + roll_deg) * kPi / 180, t = ac.tilt_deg * kPi / 180;
    double rx = std::sin(phi), ry = -std::cos(phi);  // r-hat in the robot frame
    double px = std::cos(phi), py = std::sin(phi);   // phi-hat
    double bx = std::cos(t) * rx, by = std::cos(t) * ry, bz = std::sin(t);
    // u2 = b x phi-hat: in the robot's axial plane, perpendicular to the boresight
    double u2x = by * 0 - bz * py, u2y = bz * px - bx * 0, u2z = bx * py - by * px;
    Vec3c qq;
    if (ac.circular) {
      const cd j(0, 1);
      double s = std::sqrt(0.5);
      qq = {s * (u2x + j * px), s * (u2y + j * py), s * (u2z + j * 0.0)};
    } else {
      double ps = ac.polarisation_deg * kPi / 180, c2 = std::cos(ps), s1 = std::sin(ps);
      qq = {c2 * u2x + s1 * px, c2 * u2y + s1 * py, c2 * u2z};
    }
    // Facing -1: the robot is turned 180 deg about the vertical (y) axis.
    double f = facing >= 0 ? 1 : -1;
    b[0] = f * bx;
    b[1] = by;
    b[2] = f * bz;
    q = {f * qq.x, qq.y, f * qq.z};
    r_m = ant[i].r_m;
    double x = f * r_m * rx, y = r_m * ry;
    phi_pipe = std::atan2(x, -y);  // clock angle of the antenna in the pipe
  }

  // Propagation of every mode at freq for an environment state.
  std::vector<ModeProp> propagation(double freq_khz, const Environment& env) const {
    std::vector<ModeProp> out(modes.size());
    double f_hz = freq_khz * 1e3, w = kTwoPi * f_hz;
    double k0 = w / kC_mps;
    double k2 = k0 * k0 * env.eps_scale, k = std::sqrt(k2);
    double a = a_metal_m * env.radius_scale;
    double mu = kMu0_h_per_m * cfg.wall_mu_r, sigma = cfg.wall_conductivity_s_per_m;
    double delta_m = std::sqrt(2 / (w * mu * sigma));
    double rough = 1 + (2 / kPi) * std::atan(1.4 * std::pow(cfg.wall_roughness_mm * 1e-3 / delta_m, 2));
    double rs = std::sqrt(w * mu / (2 * sigma)) * rough;
    double eps2 = cfg.lining_eps_r * cfg.lining_loss_tangent * env.loss_scale;
    // Rayleigh roughness of deposits/tubercles: specular power kept per bounce exp(-8 (k h sin theta)^2).
    double dep_m = cfg.wall_deposit_rms_mm * 1e-3;
    for (size_t i = 0; i < modes.size(); ++i) {
      const Mode& md = modes[i];
      double kc = md.kc_per_m / env.radius_scale;
      ModeProp& p = out[i];
      // Losses by first-order perturbation (conductor, lining, rough wall), which diverge at
      // cutoff; beta is regularised at 5% of k for them, and they enter as an effective complex
      // k^2 (1 - j delta) so a mode passes smoothly through cutoff as the carrier hops.
      double beta2 = k2 - kc * kc;
      double beta_eff = std::sqrt(std::max(beta2, 0.0) + 0.0025 * k2);
      double s_eff = beta_eff / k;
      double kck = kc / k;
      double alpha_c = md.te ? rs / (a * kEta0_ohm * s_eff) * (kck * kck + double(md.n * md.n) / (md.chi * md.chi - md.n * md.n))
                             : rs / (a * kEta0_ohm * s_eff);
      double zr = md.te ? kEta0_ohm * k / beta_eff : kEta0_ohm * beta_eff / k;
      // Lossy lining: P_d / (2 P) = (w eps0 eps'' / 2) Z  int_lining |E|^2.
      double lin = md.lining_t + (md.te ? 0 : (kc * kc) / (beta_eff * beta_eff) * md.lining_z);
      double alpha_d = 0.5 * k0 * eps2 * (zr / kEta0_ohm) * lin;
      // Rough wall: specular loss per bounce of the mode's rays; tan(theta)/chord bounces per metre.
      double sin_t = std::min(1.0, kck);
      double bounce_np = 4.0 * std::pow(k * dep_m * sin_t, 2);  // field Np per bounce (half of power's 8)
      double alpha_s = bounce_np * (kc / beta_eff) / (2 * a * md.skew);
      // Water in the invert, same perturbation (its area grows as depth^1.5 when the level changes).
      double lin_w = md.water + (md.te ? 0 : (kc * kc) / (beta_eff * beta_eff) * md.water_z);
      double alpha_w = 0.5 * k0 * cfg.water_loss_eps * (zr / kEta0_ohm) * lin_w * std::pow(env.water_scale, 1.5);
      double alpha = alpha_c + alpha_d + alpha_s + alpha_w;
      double delta = 2 * alpha * beta_eff / k2;
      cd beta_c = std::sqrt(cd(beta2, -k2 * delta));  // principal root: Re >= 0, Im <= 0
      p.gamma = cd(0, 1) * beta_c;                    // alpha + j beta
      cd z = md.te ? kEta0_ohm * k / beta_c : kEta0_ohm * beta_c / k;
      p.z_half = -0.5 * z;
      p.ez_factor = md.te ? cd(0) : cd(0, 1) * kc / beta_c;
      p.cos_theta = beta_c.real() / k;
    }
    return out;
  }

  double efactor_lookup(int ai, int facing, int sigma, double cos_theta) const {
    const auto& tab = efactor[ai][facing >= 0 ? 0 : 1][sigma >= 0 ? 0 : 1];
    double x = std::clamp(cos_theta, 0.0, 1.0) * (kEfN - 1);
    int i = std::min(int(x), kEfN - 2);
    double f = x - i;
    return tab[i] * (1 - f) + tab[i + 1] * f;
  }
};

// Couplings of one tag for one run, and that run's environment.
struct RfidModel::Tag {
  TagTruth truth;
  double r_m = 0;
  std::vector<double> pt;         // tag dipole . e_t, per mode
  std::vector<double> pz_shape;   // tag dipole axial component * ez_shape, per mode
  std::vector<std::array<cd, 2>> factor;  // tag individuality, per mode, per side (0: antenna ahead)
  // Run clutter per antenna, per mode, per side.
  std::vector<std::vector<std::array<cd, 2>>> clutter;
  double chip_db = 0;
  bool submerged = false;
  double phase_offset_rad = 0;
  std::shared_ptr<const RunState> run;
};

std::shared_ptr<const RunState> RfidModel::Impl::run_state(uint64_t run_seed) const {
  std::lock_guard<std::mutex> lock(run_mutex);
  auto it = runs.find(run_seed);
  if (it != runs.end())
    if (auto live = it->second.lock()) return live;
  auto r = std::make_shared<RunState>();
  r->run_seed = run_seed;
  double s = cfg.run_to_run_db / 2.0;  // perturbation scale, 1 at the thesis's +-2 dB
  if (run_seed != 0 && s > 0) {        // run_seed 0: the unperturbed pipe
    Rng env(key({cfg.world_seed, run_seed, kSaltRunEnv}));
    // Moisture, water film and the water level change the medium and the losses a little each day.
    r->env.eps_scale = 1 + kRunEpsStd * s * env.normal();
    r->env.radius_scale = 1 + kRunRadiusStd * s * env.normal();
    r->env.loss_scale = std::max(0.2, 1 + kRunLiningLossStd * s * env.normal());
    r->env.water_scale = std::max(0.0, 1 + kRunWaterLevelStd * s * env.normal());
    // The robot's roll wanders slowly: variance 0.25 (mean) + 3 x 0.24 (sinusoids) ~ 1 in units of sigma^2.
    Rng roll(key({cfg.world_seed, run_seed, kSaltRunRoll}));
    const double wl[3] = {1.7, 4.1, 9.3};
    const double sigma = cfg.roll_std_deg * s;
    r->roll_mean_deg = 0.5 * sigma * roll.normal();
    for (int i = 0; i < 3; ++i) {
      r->roll_amp[i] = sigma * std::sqrt(2.0 / 3) * 0.85;
      r->roll_wavelength_m[i] = wl[i] * (0.8 + 0.4 * roll.uniform());
      r->roll_phase[i] = kTwoPi * roll.uniform();
    }
  }
  r->prop_by_channel.reserve(channels_khz.size());
  for (double f : channels_khz) r->prop_by_channel.push_back(propagation(f, r->env));
  runs[run_seed] = r;
  for (auto i = runs.begin(); i != runs.end();) i = i->second.expired() ? runs.erase(i) : std::next(i);
  return r;
}

namespace {

double water_depth_mm(const RfidConfig& c) { return c.water_depth_frac * 2 * c.pipe_radius_mm; }

void validate(const RfidConfig& c) {
  auto bad = [](const std::string& what) { throw DataError("rfid configuration: " + what); };
  if (!(c.pipe_radius_mm > 20 && c.pipe_radius_mm < 5000)) bad("pipe_radius_mm must be in (20, 5000)");
  if (!(c.reads_per_s > 0 && c.reads_per_s < 2000)) bad("reads_per_s must be in (0, 2000)");
  if (c.antennas.empty()) bad("at least one antenna is needed");
  if (!(c.antenna_dwell_s > 0) || !(c.channel_dwell_s > 0)) bad("dwell times must be positive");
  if (!(c.rssi_step_db >= 0) || !(c.rssi_noise_db >= 0) || !(c.phase_noise_rad >= 0) || !(c.run_to_run_db >= 0))
    bad("noise levels and rssi_step_db must be >= 0");
  if (!(c.lining_thickness_mm >= 0 && c.lining_thickness_mm < c.pipe_radius_mm / 2)) bad("lining_thickness_mm out of range");
  if (!(c.lining_eps_r >= 1) || !(c.lining_loss_tangent >= 0)) bad("lining_eps_r >= 1 and lining_loss_tangent >= 0 required");
  if (!(c.wall_conductivity_s_per_m > 0) || !(c.wall_mu_r >= 1)) bad("wall conductivity > 0 and mu_r >= 1 required");
  if (!(c.evanescent_kc_factor >= 1 && c.evanescent_kc_factor <= 6)) bad("evanescent_kc_factor must be in [1, 6]");
  if (!(c.water_depth_frac >= 0 && c.water_depth_frac < 0.5)) bad("water_depth_frac must be in [0, 0.5)");
  if (!(c.water_eps_r >= 1) || !(c.water_loss_eps >= 0)) bad("water_eps_r >= 1 and water_loss_eps >= 0 required");
  if (!(c.label_mm >= 0 && c.label_mm < c.pipe_radius_mm / 4)) bad("label_mm out of range");
  for (size_t i = 0; i < c.antennas.size(); ++i) {
    const auto& a = c.antennas[i];
    if (!(a.radial_frac >= 0 && a.radial_frac < 0.95)) bad("antenna " + std::to_string(i + 1) + ": radial_frac must be in [0, 0.95)");
    if (!(std::abs(a.tilt_deg) <= 90)) bad("antenna " + std::to_string(i + 1) + ": tilt_deg must be in [-90, 90]");
  }
  for (double f : c.channels_khz)
    if (!(f > 100e3 && f < 10e6)) bad("channel frequencies must be given in kHz (e.g. 915250)");
}

}  // namespace

double readable_floor_dbm(const RfidConfig& cfg) {
  // RSSI = 2 P_tag - tx - backscatter loss (see RfidModel::sample), so the chip threshold maps to an RSSI.
  double forward = 2 * cfg.tag_sensitivity_dbm - cfg.tx_power_dbm - cfg.backscatter_loss_db;
  return std::max(cfg.sensitivity_dbm, forward);
}

std::vector<double> default_channels_khz() {
  std::vector<double> ch(50);
  for (int i = 0; i < 50; ++i) ch[i] = 902750.0 + 500.0 * i;
  return ch;
}

RfidModel::RfidModel(const RfidConfig& cfg) {
  validate(cfg);
  auto im = std::make_shared<Impl>();
  im->cfg = cfg;
  im->channels_khz = cfg.channels_khz.empty() ? default_channels_khz() : cfg.channels_khz;
  im->a_inner_m = cfg.pipe_radius_mm * 1e-3;
  im->a_metal_m = (cfg.pipe_radius_mm + cfg.lining_thickness_mm) * 1e-3;
  double f_max = *std::max_element(im->channels_khz.begin(), im->channels_khz.end());
  double k_max = kTwoPi * f_max * 1e3 / kC_mps;
  im->modes = find_modes(im->a_metal_m, cfg.evanescent_kc_factor * k_max, cfg.lining_thickness_mm * 1e-3, cfg.lining_eps_r);
  for (const Mode& md : im->modes) im->n_max = std::max(im->n_max, md.n);
  if (im->n_max >= 64) throw DataError("rfid configuration: pipe too large for the mode model (azimuthal order >= 64)");
  for (Mode& md : im->modes)
    water_integrals(md, im->a_inner_m, water_depth_mm(cfg) * 1e-3, std::hypot(cfg.water_eps_r, cfg.water_loss_eps));
  // Element pattern ((1+cos)/2)^q has directivity 2q+1: match the panel's gain.
  double d_lin = std::pow(10.0, cfg.antenna_gain_dbi / 10);
  im->q_pattern = std::max(0.0, 0.5 * (d_lin - 1));
  im->back_level = std::pow(10.0, -18.0 / 20);  // ~18 dB front-to-back of a panel antenna

  const size_t nm = im->modes.size();
  Rng body(key({cfg.robot_seed, kSaltBody}));
  std::vector<std::array<cd, 2>> body_factor(nm);
  for (auto& b : body_factor) b = {body.cnormal(), body.cnormal()};
  im->ant.resize(cfg.antennas.size());
  for (size_t i = 0; i < cfg.antennas.size(); ++i) {
    auto& ad = im->ant[i];
    ad.r_m = cfg.antennas[i].radial_frac * im->a_inner_m;
    Rng rng(key({cfg.robot_seed, kSaltAntenna, i}));
    ad.factor.resize(nm);
    for (size_t m = 0; m < nm; ++m)
      for (int s = 0; s < 2; ++s)
        ad.factor[m][s] = 1.0 + cfg.robot_body_scatter * body_factor[m][s] + cfg.antenna_individuality * rng.cnormal();
    Rng cab(key({cfg.robot_seed, kSaltCable, i}));
    ad.cable_m = cfg.antenna_cable_m + 0.3 * (2 * cab.uniform() - 1);
    ad.port_phase_rad = kTwoPi * cab.uniform();
    ad.port_gain_db = cfg.antennas[i].gain_db;
    for (const Mode& md : im->modes) {
      double x = md.kc_per_m * ad.r_m;
      ad.jn_a.push_back(jn(md.n, x));
      ad.djn_a.push_back(djn(md.n, x));
      ad.jx_a.push_back(jn_over_x(md.n, x));
    }
  }
  // Element factors: the mode's rays form a cone at theta about the axis; the antenna sees
  // them arriving from the tag's side. Average the element pattern over the cone.
  im->efactor.resize(cfg.antennas.size());
  for (size_t i = 0; i < cfg.antennas.size(); ++i) {
    for (int fi = 0; fi < 2; ++fi) {
      double r, phi, b[3];
      Vec3c q;
      im->antenna_geometry(int(i), fi == 0 ? 1 : -1, 0, r, phi, b, q);
      double bt = std::hypot(b[0], b[1]);
      for (int si = 0; si < 2; ++si) {
        int sigma = si == 0 ? 1 : -1;
        for (int c = 0; c < Impl::kEfN; ++c) {
          double ct = double(c) / (Impl::kEfN - 1), st = std::sqrt(std::max(0.0, 1 - ct * ct));
          const int nphi = 24;
          double acc = 0;
          for (int k = 0; k < nphi; ++k) {
            double ph = kTwoPi * (k + 0.5) / nphi;
            // direction from the antenna toward where the wave comes from: -sigma along the axis
            double cosang = bt * st * std::cos(ph) - sigma * b[2] * ct;
            acc += im->element_pattern(cosang);
          }
          im->efactor[i][fi][si][c] = acc / nphi;
        }
      }
    }
  }
  impl_ = im;
}

const RfidConfig& RfidModel::config() const { return impl_->cfg; }
const std::vector<double>& RfidModel::channels_khz() const { return impl_->channels_khz; }
int RfidModel::propagating_modes(double freq_khz) const {
  double k = kTwoPi * freq_khz * 1e3 / kC_mps;
  int n = 0;
  for (const Mode& md : impl_->modes) n += md.kc_per_m < k;
  return n;
}

std::shared_ptr<const RfidModel::Tag> RfidModel::prepare(const TagTruth& tag, uint64_t run_seed) const {
  const Impl& im = *impl_;
  const RfidConfig& cfg = im.cfg;
  auto t = std::make_shared<Tag>();
  t->truth = tag;
  const uint64_t epc = hash_text(tag.epc);
  Rng intr(key({epc, kSaltTagIntrinsic}));            // the tag itself: same in every pipe
  Rng mount(key({cfg.world_seed, epc, kSaltTagMount}));  // where and how it is stuck in this pipe
  // Orientation and stand-off: each tag's own (inlay placement on its label, its detuning) and
  // its mounting in this pipe, mixed by site_variation, as for the modal couplings below.
  double w_site = std::sqrt(std::clamp(cfg.site_variation, 0.0, 1.0));
  double w_intr = std::sqrt(1 - w_site * w_site);
  auto mixed = [&]() { return w_intr * intr.normal() + w_site * mount.normal(); };
  double psi = (cfg.tag_orientation_deg + cfg.tag_orientation_jitter_deg * mixed()) * kPi / 180;
  double standoff_mm = std::max(0.1, cfg.label_mm * (1 + 0.3 * mixed()));
  t->r_m = im.a_inner_m - standoff_mm * 1e-3;
  double phi = tag.clock_deg * kPi / 180;
  // p = cos(psi) z-hat + sin(psi) phi-hat: a dipole lying on the wall.
  double px = std::sin(psi) * std::cos(phi), py = std::sin(psi) * std::sin(phi), pz = std::cos(psi);
  double rx = std::sin(phi), ry = -std::cos(phi), fx = std::cos(phi), fy = std::sin(phi);
  const size_t nm = im.modes.size();
  t->pt.resize(nm);
  t->pz_shape.resize(nm);
  t->factor.resize(nm);
  for (size_t m = 0; m < nm; ++m) {
    FieldAt f = field_at(im.modes[m], t->r_m, phi);
    double ex = f.er * rx + f.ephi * fx, ey = f.er * ry + f.ephi * fy;
    t->pt[m] = px * ex + py * ey;
    t->pz_shape[m] = pz * f.ez_shape;
    for (int s = 0; s < 2; ++s)
      t->factor[m][s] = 1.0 + cfg.tag_individuality * (w_intr * intr.cnormal() + w_site * mount.cnormal());
  }
  t->chip_db = cfg.tag_chip_spread_db * intr.normal();
  // A tag under the water line is shorted by the water: UHF labels do not work submerged.
  double height_above_invert_mm = cfg.pipe_radius_mm * (1 + std::cos(phi));
  t->submerged = height_above_invert_mm < water_depth_mm(cfg);
  t->phase_offset_rad = kTwoPi * intr.uniform();

  // Run-to-run: the run's environment, and clutter that scatters a little of every guided mode
  // differently each run (puddles, debris, the tether).
  t->run = im.run_state(run_seed);
  double s = cfg.run_to_run_db / 2.0;
  t->clutter.assign(cfg.antennas.size(), std::vector<std::array<cd, 2>>(nm, {cd(1), cd(1)}));
  if (run_seed != 0 && s > 0) {
    const double clutter = kRunClutterStd * s;
    for (size_t a = 0; a < cfg.antennas.size(); ++a) {
      Rng cl(key({cfg.world_seed, run_seed, epc, a, kSaltRunClutter}));
      for (size_t m = 0; m < nm; ++m)
        for (int sd = 0; sd < 2; ++sd) t->clutter[a][m][sd] = 1.0 + clutter * cl.cnormal();
    }
  }
  return t;
}

SignalSample RfidModel::sample(const Tag& tag, int ai, double antenna_chainage_m, int facing, double freq_khz) const {
  const Impl& im = *impl_;
  const RfidConfig& cfg = im.cfg;
  if (ai < 0 || ai >= int(cfg.antennas.size()))
    throw DataError("rfid: antenna index " + std::to_string(ai) + " out of range");
  facing = facing >= 0 ? 1 : -1;
  // Propagation at this carrier: the hop set is precomputed, anything else on demand.
  const std::vector<ModeProp>* prop = nullptr;
  std::vector<ModeProp> own;
  for (size_t c = 0; c < im.channels_khz.size(); ++c)
    if (std::abs(im.channels_khz[c] - freq_khz) < 0.5) { prop = &tag.run->prop_by_channel[c]; break; }
  if (!prop) {
    own = im.propagation(freq_khz, tag.run->env);
    prop = &own;
  }
  // The robot's roll wanders slowly along the pipe in a perturbed run.
  double robot_chainage = antenna_chainage_m - facing * cfg.antennas[ai].offset_m;
  const RunState& run = *tag.run;
  double roll = run.roll_mean_deg;
  for (int i = 0; i < 3; ++i)
    if (run.roll_amp[i] != 0)
      roll += run.roll_amp[i] * std::sin(kTwoPi * robot_chainage / run.roll_wavelength_m[i] + run.roll_phase[i]);

  double r_a, phi_a, b[3];
  Vec3c q;
  im.antenna_geometry(ai, facing, roll, r_a, phi_a, b, q);
  const auto& ad = im.ant[ai];
  double rx = std::sin(phi_a), ry = -std::cos(phi_a), fx = std::cos(phi_a), fy = std::sin(phi_a);

  double d = antenna_chainage_m - tag.truth.chainage_m;
  int sigma = d >= 0 ? 1 : -1;                 // +1: antenna ahead of the tag
  int side_tag = sigma > 0 ? 0 : 1;
  int side_robot = sigma * facing > 0 ? 1 : 0;  // wave arrives from the robot's back (1) or front (0)
  double ad_abs = std::abs(d);
  // The panel (~20 cm) and the inlay (~9 cm) average the near field over their size: decay is
  // taken at a separation no smaller than kApertureM (this bounds the evanescent series, which
  // converges only in the Abel sense at d = 0, and barely touches guided modes).
  const double d_decay = std::hypot(ad_abs, kApertureM);
  std::array<double, 64> cos_n, sin_n;  // cos/sin(n phi) at the antenna, n < 64 (checked at construction)
  for (int n = 0; n <= im.n_max; ++n) {
    cos_n[size_t(n)] = std::cos(n * phi_a);
    sin_n[size_t(n)] = std::sin(n * phi_a);
  }
  cd h(0);
  for (size_t m = 0; m < im.modes.size(); ++m) {
    const ModeProp& p = (*prop)[m];
    double decay = p.gamma.real() * d_decay;
    if (decay > 20.7) continue;  // below 1e-9 of its own amplitude
    double att = std::exp(-decay);
    const Mode& md = im.modes[m];
    double c = cos_n[size_t(md.n)], s = sin_n[size_t(md.n)];
    double er, ephi, ezs;
    double jv = ad.jn_a[m], dj = ad.djn_a[m], jx = ad.jx_a[m];
    if (md.te) {
      if (md.pol == 0) { er = jx * s; ephi = dj * c; } else { er = -jx * c; ephi = dj * s; }
      ezs = 0;
    } else {
      if (md.pol == 0) { er = dj * c; ephi = -jx * s; ezs = jv * c; } else { er = dj * s; ephi = jx * c; ezs = jv * s; }
    }
    er *= md.norm;
    ephi *= md.norm;
    ezs *= md.norm;
    // Antenna sees E+ = e_t + sigma e_z; the tag projects onto E- = e_t - sigma e_z.
    cd ant = dot(q, er * rx + ephi * fx, er * ry + ephi * fy, 0.0) + q.z * (double(sigma) * p.ez_factor * ezs);
    cd tg = tag.pt[m] - double(sigma) * p.ez_factor * tag.pz_shape[m];
    double ef = im.efactor_lookup(ai, facing, sigma, p.cos_theta);
    // Individuality and clutter shape the guided (radiated) part only; the near field is the
    // local geometry. Blend smoothly through cutoff.
    double w = std::clamp(p.cos_theta / 0.1, 0.0, 1.0);
    cd g = 1.0 + w * (tag.factor[m][side_tag] * ad.factor[m][side_robot] * tag.clutter[ai][m][side_tag] - 1.0);
    h += p.z_half * ef * ant * tg * g * std::polar(att, -p.gamma.imag() * ad_abs);
  }
  double f_hz = freq_khz * 1e3;
  double k0 = kTwoPi * f_hz / kC_mps;
  // One-way path gain relative to isotropic antennas: |H| lambda / (eta k) (= lambda/(4 pi R) in free space).
  double pg_db = 20 * std::log10(std::max(std::abs(h), 1e-300) * kTwoPi / (kEta0_ohm * k0 * k0));
  // Forward link powers the chip; the reply comes back over the same (reciprocal) path.
  double tag_power = cfg.tx_power_dbm - cfg.cable_loss_db + cfg.antenna_gain_dbi + ad.port_gain_db + cfg.tag_gain_dbi -
                     cfg.tag_detuning_db + pg_db + 0.5 * tag.chip_db - (tag.submerged ? kSubmergedLossDb : 0.0);
  double rssi = 2 * tag_power - cfg.tx_power_dbm - cfg.backscatter_loss_db;
  // Round trip: the backscatter carries H twice; cables add their delay both ways.
  double cable_phase = 2 * kTwoPi * f_hz * ad.cable_m / (kCoaxVelocityFactor * kC_mps);
  double phase = wrap_2pi(-std::arg(h * h) + tag.phase_offset_rad + ad.port_phase_rad + cable_phase);
  return {rssi, phase, tag_power};
}

// ---------- convenience wrapper ----------
namespace {
std::string fingerprint(const RfidConfig& c) {
  std::ostringstream o;
  o.precision(17);
  o << c.pipe_radius_mm << ' ' << c.tx_power_dbm << ' ' << c.world_seed << ' ' << c.robot_seed << ' ' << c.run_to_run_db
    << ' ' << c.antenna_gain_dbi << ' ' << c.tag_gain_dbi << ' ' << c.backscatter_loss_db << ' ' << c.cable_loss_db << ' '
    << c.tag_chip_spread_db << ' ' << c.tag_detuning_db << ' ' << c.tag_sensitivity_dbm << ' ' << c.lining_thickness_mm << ' ' << c.lining_eps_r << ' ' << c.lining_loss_tangent << ' '
    << c.label_mm << ' ' << c.wall_conductivity_s_per_m << ' ' << c.wall_mu_r << ' ' << c.wall_roughness_mm << ' '
    << c.wall_deposit_rms_mm << ' ' << c.water_depth_frac << ' ' << c.water_eps_r << ' ' << c.water_loss_eps << ' ' << c.evanescent_kc_factor << ' ' << c.tag_orientation_deg << ' '
    << c.tag_orientation_jitter_deg << ' ' << c.tag_individuality << ' ' << c.site_variation << ' '
    << c.antenna_individuality << ' ' << c.robot_body_scatter << ' ' << c.antenna_cable_m << ' ' << c.roll_std_deg;
  for (const auto& a : c.antennas)
    o << " A" << a.offset_m << ' ' << a.clock_deg << ' ' << a.gain_db << ' ' << a.tilt_deg << ' ' << a.radial_frac << ' '
      << a.circular << ' ' << a.polarisation_deg;
  for (double f : c.channels_khz) o << " C" << f;
  return o.str();
}
}  // namespace

SignalSample signal_model(const RfidConfig& cfg, const TagTruth& tag, int antenna_index, double antenna_chainage_m,
                          int facing, double freq_khz, uint64_t run_perturbation_seed) {
  // Building the mode set costs milliseconds: keep the last model (per thread).
  thread_local std::string last_key;
  thread_local std::shared_ptr<RfidModel> last_model;
  std::string k = fingerprint(cfg);
  if (!last_model || k != last_key) {
    last_model = std::make_shared<RfidModel>(cfg);
    last_key = k;
  }
  auto t = last_model->prepare(tag, run_perturbation_seed);
  return last_model->sample(*t, antenna_index, antenna_chainage_m, facing, freq_khz);
}

// ---------- the reader ----------
std::vector<deploy::RfidRead> simulate_reads(const RfidConfig& cfg, const std::vector<TagTruth>& tags,
                                             const RfidRun& run) {
  if (!run.chainage_m) throw DataError("rfid: the run has no trajectory");
  if (!(run.t1_s >= run.t0_s)) throw DataError("rfid: run end time before its start");
  RfidModel model(cfg);
  const auto& channels = model.channels_khz();
  const int facing = run.facing >= 0 ? 1 : -1;
  const int n_ant = int(cfg.antennas.size());

  // Tags sorted by chainage so each read looks only at those near the antenna.
  std::vector<std::shared_ptr<const RfidModel::Tag>> prepared;
  std::vector<size_t> order(tags.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return tags[a].chainage_m < tags[b].chainage_m; });
  std::vector<double> chain;
  for (size_t i : order) {
    // The run's environment is that of signal_model(..., run_perturbation_seed = run_seed).
    prepared.push_back(model.prepare(tags[i], run.run_seed));
    chain.push_back(tags[i].chainage_m);
  }
  // Where each tag can possibly be read, per antenna: the farthest separations (on a 10 cm
  // grid, at the band's edges and centre) where it comes within kReachMarginDb of readability,
  // plus a margin. Reads need only look at tags whose reach covers the antenna.
  const double window_m = kMaxReachM;
  const double floor_fwd = cfg.tag_sensitivity_dbm - kReachMarginDb, floor_rev = cfg.sensitivity_dbm - kReachMarginDb;
  struct Reach { double lo, hi; };  // in d = antenna - tag
  std::vector<std::vector<Reach>> reach(prepared.size(), std::vector<Reach>(size_t(n_ant)));
  const double probe_khz[3] = {channels.front(), channels[channels.size() / 2], channels.back()};
  for (size_t k = 0; k < prepared.size(); ++k)
    for (int ai = 0; ai < n_ant; ++ai) {
      Reach r{0, 0};
      for (int side = -1; side <= 1; side += 2)
        for (double d = kReachStepM; d <= window_m; d += kReachStepM)
          for (double f : probe_khz) {
            SignalSample s = model.sample(*prepared[k], ai, chain[k] + side * d, facing, f);
            if (s.tag_power_dbm > floor_fwd && s.rssi_dbm > floor_rev) {
              if (side < 0) r.lo = std::min(r.lo, -d); else r.hi = std::max(r.hi, d);
              break;
            }
          }
      reach[k][size_t(ai)] = {r.lo - kReachStepM * 3, r.hi + kReachStepM * 3};
    }

  Rng rng(key({cfg.world_seed, run.run_seed, kSaltReader}));
  Rng noise(key({cfg.world_seed, run.run_seed, kSaltReadNoise}));
  // Pseudo-random hopping: a fresh permutation of the hop set each cycle.
  std::vector<int> perm(channels.size());
  long perm_cycle = -1;
  auto channel_at = [&](double t) {
    long slot = long(std::floor((t - run.t0_s) / cfg.channel_dwell_s));
    long cycle = slot / long(channels.size());
    if (cycle != perm_cycle) {
      std::iota(perm.begin(), perm.end(), 0);
      Rng h(key({cfg.world_seed, run.run_seed, kSaltHop, uint64_t(cycle)}));
      for (size_t i = perm.size(); i > 1; --i) std::swap(perm[i - 1], perm[size_t(h.next() % i)]);
      perm_cycle = cycle;
    }
    return perm[size_t(slot % long(channels.size()))];
  };
  // Thermal noise floor ~10 dB under the sensitivity: read noise grows as the margin shrinks.
  const double noise_floor_dbm = cfg.sensitivity_dbm - 10;
  auto rssi_sigma = [&](double rssi) {
    double snr = std::pow(10.0, (rssi - noise_floor_dbm) / 10);
    double thermal_db = 4.343 / std::sqrt(std::max(snr, 1e-3));
    return std::sqrt(cfg.rssi_noise_db * cfg.rssi_noise_db + thermal_db * thermal_db);
  };
  auto phase_sigma = [&](double rssi) {
    double snr = std::pow(10.0, (rssi - noise_floor_dbm) / 10);
    return std::sqrt(cfg.phase_noise_rad * cfg.phase_noise_rad + 0.5 / std::max(snr, 1e-3));
  };
  auto norm_cdf = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };

  std::vector<deploy::RfidRead> out;
  out.reserve(size_t(std::max(0.0, (run.t1_s - run.t0_s) * cfg.reads_per_s * 1.05)) + 16);
  struct Cand {
    size_t k;
    double rssi, phase, p;
  };
  std::vector<Cand> cand;
  // Gen2 inventory slots come fairly regularly: gamma(4) gaps, mean 1/rate.
  const double mean_gap = 1.0 / cfg.reads_per_s;
  auto gap = [&]() {
    double g = 0;
    for (int i = 0; i < 4; ++i) g += rng.exponential();
    return g * mean_gap / 4;
  };
  for (double t = run.t0_s + gap(); t <= run.t1_s; t += gap()) {
    int ai = int(long(std::floor((t - run.t0_s) / cfg.antenna_dwell_s)) % n_ant);
    int ch = channel_at(t);
    double f_khz = channels[size_t(ch)];
    double z_ant = run.chainage_m(t) + facing * cfg.antennas[size_t(ai)].offset_m;
    cand.clear();
    auto lo = std::lower_bound(chain.begin(), chain.end(), z_ant - window_m);
    auto hi = std::upper_bound(chain.begin(), chain.end(), z_ant + window_m);
    double p_none = 1;
    for (auto it = lo; it != hi; ++it) {
      size_t k = size_t(it - chain.begin());
      const Reach& rk = reach[k][size_t(ai)];
      if (z_ant - chain[k] < rk.lo || z_ant - chain[k] > rk.hi) continue;
      SignalSample s = model.sample(*prepared[k], ai, z_ant, facing, f_khz);
      // Probability that the tag powers up (forward link; ~1 dB of threshold scatter and fast
      // fading) and that its reply decodes at the reader (reverse link).
      double p = norm_cdf((s.tag_power_dbm - cfg.tag_sensitivity_dbm) / kTagThresholdSigmaDb) *
                 norm_cdf((s.rssi_dbm - cfg.sensitivity_dbm) / rssi_sigma(s.rssi_dbm));
      if (p < 1e-4) continue;
      cand.push_back({k, s.rssi_dbm, s.phase_rad, p});
      p_none *= 1 - p;
    }
    // Draw both numbers every slot so the stream does not depend on what was in range.
    double u_read = rng.uniform(), u_pick = rng.uniform();
    if (cand.empty() || u_read < p_none) continue;
    double total = 0;
    for (const Cand& c : cand) total += c.p;
    double acc = 0, target = u_pick * total;
    const Cand* pick = &cand.back();
    for (const Cand& c : cand) {
      acc += c.p;
      if (target < acc) { pick = &c; break; }
    }
    // Reported values: what decoded was above sensitivity (censored noise).
    double sig = rssi_sigma(pick->rssi), rssi = pick->rssi + sig * noise.normal();
    for (int tries = 0; tries < 16 && rssi < cfg.sensitivity_dbm; ++tries) rssi = pick->rssi + sig * noise.normal();
    rssi = std::max(rssi, cfg.sensitivity_dbm);
    if (cfg.rssi_step_db > 0) {
      double q = std::round(rssi / cfg.rssi_step_db) * cfg.rssi_step_db;
      rssi = q < cfg.sensitivity_dbm ? q + cfg.rssi_step_db : q;  // never report below sensitivity
    }
    double phase = wrap_2pi(pick->phase + phase_sigma(pick->rssi) * noise.normal());
    const TagTruth& tt = tags[order[pick->k]];
    out.push_back({t, tt.epc, ai + 1, rssi, phase,
                   cfg.write_freq ? f_khz : std::numeric_limits<double>::quiet_NaN()});
  }
  return out;
}

}  // namespace pipescan::sim
