// rfidslam's signal matching (slam_internal.hpp): the RSSI signature's windowed NCC of one window
// (eq. 4.8-4.10), the carrier-aware phase coherence, and a round over every window.
#include <algorithm>
#include <cmath>
#include <thread>

#include "slam_internal.hpp"

namespace pipescan::rfid::slam_detail {

Signature make_signature(const SignalModel& m, int ch, int lab_direction, double floor) {
  Signature s;
  const auto [lo, hi] = m.support_m(ch);
  const double tag = m.tag_chainage_m(ch);
  if (!std::isfinite(tag) || !(hi > lo)) return s;
  // offset o = lab_direction * (x - tag)  ->  x = tag + lab_direction * o
  const double o1 = lab_direction * (lo - tag), o2 = lab_direction * (hi - tag);
  s.lo = std::min(o1, o2);
  const size_t n = size_t(std::floor((std::max(o1, o2) - s.lo) / s.step)) + 1;
  if (n < 3) return s;
  s.v.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const double o = s.lo + double(i) * s.step;
    const SignalPrediction p = m.predict(ch, tag + lab_direction * o, 0);
    s.v[i] = p.in_support ? std::max(p.rssi_mean_dbm, floor) : floor;
  }
  return s;
}

NccResult ncc_search(const Signature& sig, const std::vector<double>& r, const std::vector<double>& rel, double a,
                     double b, double step, double floor, bool want_margin, bool detrend) {
  NccResult out;
  const size_t n = r.size();
  if (sig.v.size() < 3 || n < 3 || !(b >= a)) return out;
  // Received signal, mean-removed and (detrend) with its linear trend along the window removed:
  // the trend is the attenuation, which differs between pipes and runs (water level), and
  // matching it pulls the peak toward the tag; the ripple is what identifies the position.
  double rm = 0, pm = 0;
  for (size_t k = 0; k < n; ++k) rm += r[k], pm += rel[k];
  rm /= double(n);
  pm /= double(n);
  double spp = 0, srp = 0;
  for (size_t k = 0; k < n; ++k) spp += (rel[k] - pm) * (rel[k] - pm), srp += (r[k] - rm) * (rel[k] - pm);
  detrend = detrend && spp > 1e-6;
  const double br = detrend ? srp / spp : 0.0;
  std::vector<double> rd(n), pc(n);
  double srr = 0;
  for (size_t k = 0; k < n; ++k) {
    pc[k] = rel[k] - pm;
    rd[k] = r[k] - rm - br * pc[k];
    srr += rd[k] * rd[k];
  }
  if (srr <= 1e-9) return out;
  // Correlation of rd with the model values v at shift tau (v's own mean and trend projected out).
  auto corr = [&](double tau, double* misfit) {
    double sm = 0, smm = 0, srm = 0, smp = 0;
    for (size_t k = 0; k < n; ++k) {
      const double v = sig.at(tau + rel[k], floor);
      sm += v;
      smm += v * v;
      srm += rd[k] * v;
      smp += v * pc[k];
    }
    const double vm = sm / double(n);
    double svv = smm - double(n) * vm * vm;
    if (detrend) svv -= smp * smp / spp;
    if (svv <= 1e-9) return -2.0;
    if (misfit) {  // eta's mean squared misfit of the two cleaned signals
      const double bv = detrend ? smp / spp : 0.0;
      double e2 = 0;
      for (size_t k = 0; k < n; ++k) {
        const double e = rd[k] - (sig.at(tau + rel[k], floor) - vm - bv * pc[k]);
        e2 += e * e;
      }
      *misfit = e2 / double(n);
    }
    return srm / std::sqrt(srr * svv);
  };
  const size_t m = size_t(std::floor((b - a) / step)) + 1;
  std::vector<double> g(m, -2.0);
  for (size_t i = 0; i < m; ++i) g[i] = corr(a + double(i) * step, nullptr);
  const size_t ib = size_t(std::max_element(g.begin(), g.end()) - g.begin());
  if (g[ib] <= -1.5) return out;
  double tau = a + double(ib) * step;
  if (ib > 0 && ib + 1 < m && g[ib - 1] > -1.5 && g[ib + 1] > -1.5) {
    const double den = g[ib - 1] - 2 * g[ib] + g[ib + 1];
    if (den < 0) tau += step * std::clamp(0.5 * (g[ib - 1] - g[ib + 1]) / den, -0.5, 0.5);
  }
  if (want_margin) {
    double other = -2;
    for (size_t i = 0; i < m; ++i)
      if (std::abs(double(i) - double(ib)) * step > 0.2) other = std::max(other, g[i]);
    out.margin = other > -1.5 ? g[ib] - other : 2.0;
  }
  // eta (eq. 4.9) per read on the cleaned signals: a lab-to-field level offset is no misfit.
  double msd = 0;
  const double gamma = corr(tau, &msd);
  if (gamma <= -1.5) return out;
  out.ok = true;
  out.tau = tau;
  out.gamma = std::max(gamma, g[ib]);
  out.eta = 1.0 / std::max(msd, 1e-4);
  return out;
}

PhaseResult phase_search(const SignalModel& m, int ch, double lab_tag, int lab_dir, const double* phase,
                         const double* freq, const std::vector<double>& rel, double a, double b, double step) {
  PhaseResult out;
  const size_t n = rel.size();
  if (n < 3 || !(b >= a)) return out;
  const size_t g_n = size_t(std::floor((b - a) / step)) + 1;
  std::vector<double> g(g_n, -2.0);
  std::vector<int> cnt(g_n, 0);
  for (size_t i = 0; i < g_n; ++i) {
    const double tau = a + double(i) * step;
    double s = 0;
    int c = 0;
    for (size_t k = 0; k < n; ++k) {
      if (freq[k] <= 0) continue;
      const SignalPrediction p = m.predict(ch, lab_tag + lab_dir * (tau + rel[k]), freq[k]);
      if (!p.in_support || !p.has_phase) continue;
      s += std::cos(phase[k] - p.phase_mean_rad);
      ++c;
    }
    // Half the window's reads must have a prediction: the score is compared across shifts.
    if (2 * size_t(c) >= n) g[i] = s / double(c);
    cnt[i] = c;
  }
  const size_t ib = size_t(std::max_element(g.begin(), g.end()) - g.begin());
  if (g[ib] <= -1.5) return out;
  double tau = a + double(ib) * step;
  // A peak on the search edge is not a peak (the true one lies outside, or there is none).
  if (ib == 0 || ib + 1 == g_n || g[ib - 1] <= -1.5 || g[ib + 1] <= -1.5) return out;
  const double den = g[ib - 1] - 2 * g[ib] + g[ib + 1];
  if (den < 0) tau += step * std::clamp(0.5 * (g[ib - 1] - g[ib + 1]) / den, -0.5, 0.5);
  out.ok = true;
  out.tau = tau;
  out.coherence = g[ib];
  out.reads = cnt[ib];
  return out;
}

namespace {

// Runs f(begin, end) over [0, n) split evenly on min(threads, n) threads.
template <class F>
void on_threads(size_t n, int threads, F&& f) {
  const size_t nt = std::max<size_t>(1, std::min<size_t>(size_t(threads), n));
  std::vector<std::thread> pool;
  for (size_t i = 0; i < nt; ++i) pool.emplace_back(f, n * i / nt, n * (i + 1) / nt);
  for (auto& th : pool) th.join();
}

// Phase rounds: each tag's reads as a whole against its phase pattern, for a common shift of the
// tag within +- phase_tag_search_m. Far from the tag the phase only advances (any whole wrap
// fits as well); near the tag it turns, which singles out one wrap. The windows then search
// around the aligned tag.
std::vector<double> phase_tag_shifts(const Context& c, const State& s) {
  const SlamOptions& opt = c.opt;
  const size_t n_tags = size_t(c.ch.n_tags());
  std::vector<double> tag_shift(n_tags, 0.0);
  const size_t g_n = size_t(std::floor(2 * opt.phase_tag_search_m / opt.phase_step_m)) + 1;
  auto align = [&](size_t i0, size_t i1) {
    std::vector<double> S(g_n), C(g_n);
    for (size_t i = i0; i < i1; ++i) {
      if (!s.tag_known[i]) continue;
      std::fill(S.begin(), S.end(), 0.0);
      std::fill(C.begin(), C.end(), 0.0);
      for (size_t k_ch : c.ch.of_tag[i]) {
        const Channel& ch = c.ch.list[k_ch];
        const double lab_tag = c.model.tag_chainage_m(ch.model_ch);
        for (size_t k = 0; k < ch.t.size(); ++k) {
          if (ch.freq[k] <= 0) continue;
          const double o = c.dir * (s.x_at(c.od.kf, ch.t[k]) - s.tag[i]) / s.stretch;
          if (std::abs(o) > opt.phase_max_offset_m + opt.phase_tag_search_m) continue;
          for (size_t g = 0; g < g_n; ++g) {
            const double d = -opt.phase_tag_search_m + double(g) * opt.phase_step_m;
            const SignalPrediction p = c.model.predict(ch.model_ch, lab_tag + kLabDir * (o + d), ch.freq[k]);
            if (!p.in_support || !p.has_phase) continue;
            S[g] += std::cos(ch.phase[k] - p.phase_mean_rad);
            C[g] += 1;
          }
        }
      }
      const double cmax = *std::max_element(C.begin(), C.end());
      if (cmax < 10) continue;
      double best = -2;
      for (size_t g = 0; g < g_n; ++g)
        if (C[g] >= 0.8 * cmax && S[g] / C[g] > best) {
          best = S[g] / C[g];
          tag_shift[i] = -opt.phase_tag_search_m + double(g) * opt.phase_step_m;
        }
    }
  };
  on_threads(n_tags, opt.threads, align);
  return tag_shift;
}

// The NCC (and in phase rounds the phase) search of every window, in parallel: windows are
// independent and results go by index, so the output does not depend on the thread count.
struct WindowSearch {
  std::vector<NccResult> ncc;
  std::vector<PhaseResult> ph;
  std::vector<char> global;  // searched the whole signature (no estimate of its tag yet)
};

WindowSearch search_windows(const Context& c, const State& s, int it, const std::vector<double>& tag_shift) {
  const SlamOptions& opt = c.opt;
  const size_t n = c.wins.size();
  WindowSearch out{std::vector<NccResult>(n), std::vector<PhaseResult>(n), std::vector<char>(n, 0)};
  auto work = [&](size_t w0, size_t w1) {
    std::vector<double> r, rel;
    for (size_t wi = w0; wi < w1; ++wi) {
      const Window& w = c.wins[wi];
      const Channel& ch = c.ch.list[size_t(w.channel)];
      const Signature& sg = c.ch.sigs[size_t(w.channel)];
      if (sg.v.size() < 3) continue;
      r.assign(ch.rssi.begin() + long(w.k0), ch.rssi.begin() + long(w.k1));
      rel.resize(r.size());
      const double xc = s.x_at(c.od.kf, w.t_c);
      double rmin = 1e300, rmax = -1e300;
      for (size_t k = 0; k < r.size(); ++k) {
        rel[k] = c.dir * (s.x_at(c.od.kf, ch.t[w.k0 + k]) - xc) / s.stretch;
        rmin = std::min(rmin, rel[k]);
        rmax = std::max(rmax, rel[k]);
      }
      const bool global = !(it > 0 && s.tag_known[size_t(ch.tag)]);
      out.global[wi] = global;
      double a = sg.lo - rmin, b = sg.hi() - rmax;
      if (!global) {
        const double pred = c.dir * (xc - s.tag[size_t(ch.tag)]) / s.stretch;
        a = std::max(a, pred - opt.search_m);
        b = std::min(b, pred + opt.search_m);
      }
      out.ncc[wi] = ncc_search(sg, r, rel, a, b, opt.ncc_step_m, opt.floor_dbm, global, opt.detrend);
      if (it >= opt.iterations && !global) {
        const double pred = c.dir * (xc - s.tag[size_t(ch.tag)]) / s.stretch + tag_shift[size_t(ch.tag)];
        const double lab_tag = c.model.tag_chainage_m(ch.model_ch);
        out.ph[wi] = phase_search(c.model, ch.model_ch, lab_tag, kLabDir, ch.phase.data() + w.k0,
                                  ch.freq.data() + w.k0, rel, pred - opt.phase_search_m, pred + opt.phase_search_m,
                                  opt.phase_step_m);
      }
    }
  };
  on_threads(n, opt.threads, work);
  return out;
}

Round accept_matches(const Context& c, const WindowSearch& ws) {
  const SlamOptions& opt = c.opt;
  Round r;
  for (size_t wi = 0; wi < c.wins.size(); ++wi) {
    const Window& w = c.wins[wi];
    const Channel& ch = c.ch.list[size_t(w.channel)];
    if (c.ch.sigs[size_t(w.channel)].v.size() < 3) continue;
    ++r.tried;
    const bool global = ws.global[wi];
    const NccResult& nr = ws.ncc[wi];
    const PhaseResult& ph = ws.ph[wi];
    if (ph.ok && ph.coherence >= opt.min_phase_coherence && std::abs(ph.tau) <= opt.phase_max_offset_m) {
      SlamMatch m;
      m.t_s = w.t_c;
      m.tag = ch.tag;
      m.antenna = ch.antenna;
      m.offset_m = ph.tau;
      m.ncc = ph.coherence;
      m.phase = true;
      m.reads = ph.reads;
      m.std_m = opt.phase_match_std_m * std::sqrt(std::max(1 - ph.coherence, 0.02) / 0.2);
      r.matches.push_back(m);
      ++r.phase_matches;
      continue;
    }
    if (!nr.ok || nr.gamma < opt.min_ncc) {
      ++r.rejected_ncc;
      continue;
    }
    const double eps = std::pow((1 + nr.gamma) * nr.eta, 2);
    if (eps < opt.min_confidence) {
      ++r.rejected_conf;
      continue;
    }
    if (std::abs(nr.tau) > opt.max_offset_m) {
      ++r.rejected_far;
      continue;
    }
    if (global && nr.margin < opt.min_ncc_margin) {
      ++r.rejected_margin;
      continue;
    }
    SlamMatch m;
    m.t_s = w.t_c;
    m.tag = ch.tag;
    m.antenna = ch.antenna;
    m.offset_m = nr.tau;
    m.ncc = nr.gamma;
    m.eta = nr.eta;
    m.confidence = eps;
    m.reads = int(w.k1 - w.k0);
    m.std_m = opt.match_std_m * std::sqrt(kRef / ((1 + nr.gamma) * nr.eta));
    r.matches.push_back(m);
  }
  return r;
}

}  // namespace

Round match_round(const Context& c, const State& s, int it) {
  std::vector<double> tag_shift(size_t(c.ch.n_tags()), 0.0);
  if (it >= c.opt.iterations && c.opt.phase_tag_search_m > 0) tag_shift = phase_tag_shifts(c, s);
  return accept_matches(c, search_windows(c, s, it, tag_shift));
}

}  // namespace pipescan::rfid::slam_detail
