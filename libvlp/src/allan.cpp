#include "vlp/allan.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

namespace vlp {

namespace {

void require_rate(double rate_hz) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0)
    throw std::invalid_argument("Allan: rate_hz must be finite and > 0");
}

// Eq. 1 requires n < N_s / 2.
std::size_t max_m(std::size_t n_samples) { return n_samples < 3 ? 0 : (n_samples - 1) / 2; }

bool fits(std::size_t n_samples, std::size_t m) { return m >= 1 && 2 * m < n_samples; }

// sqrt of Eq. 4 in the overlapping (NIST SP 1065) form, from the sum of squared second
// differences of the phase X (cumulative sum of y in units of samples, so t0 cancels).
double oadev_from_sum(double sum, std::size_t m, std::size_t terms) {
  const double md = static_cast<double>(m);
  return std::sqrt(sum / (2.0 * md * md * static_cast<double>(terms)));
}

AllanPoint make_point(double sum, std::size_t m, std::size_t terms, std::size_t n_samples,
                      double rate_hz) {
  AllanPoint p;
  p.m = m;
  p.tau_s = static_cast<double>(m) / rate_hz;
  p.clusters = terms;
  p.oadev = oadev_from_sum(sum, m, p.clusters);
  p.error = allan_error(n_samples, m);
  return p;
}

}  // namespace

double allan_error(std::size_t n_samples, std::size_t m) {
  // Eq. 8.
  const double clusters = static_cast<double>(n_samples) / static_cast<double>(m);
  return 1.0 / std::sqrt(2.0 * (clusters - 1.0));
}

std::vector<std::size_t> tau_multiples(std::size_t n_samples, TauSet set) {
  const std::size_t top = max_m(n_samples);
  std::vector<std::size_t> out;
  switch (set) {
    case TauSet::octave:
      for (std::size_t m = 1; m <= top; m *= 2) out.push_back(m);
      break;
    case TauSet::decade:
      for (std::size_t decade = 1; decade <= top; decade *= 10)
        for (std::size_t f : {1, 2, 4})
          if (f * decade <= top) out.push_back(f * decade);
      break;
    case TauSet::all:
      for (std::size_t m = 1; m <= top; ++m) out.push_back(m);
      break;
  }
  return out;
}

std::vector<std::size_t> tau_multiples(std::size_t n_samples, const std::vector<double>& taus_s,
                                       double rate_hz) {
  require_rate(rate_hz);
  std::vector<std::size_t> out;
  for (double tau : taus_s) {
    if (!std::isfinite(tau) || tau <= 0.0)
      throw std::invalid_argument("Allan: every tau must be finite and > 0");
    const double m = std::max(1.0, std::round(tau * rate_hz));
    // Compare as double first: a huge tau must not overflow the conversion.
    if (m > static_cast<double>(max_m(n_samples))) continue;
    out.push_back(static_cast<std::size_t>(m));
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<AllanPoint> overlapping_adev(std::span<const double> y, double rate_hz,
                                         const std::vector<std::size_t>& m_list) {
  require_rate(rate_hz);
  if (std::find(m_list.begin(), m_list.end(), std::size_t{0}) != m_list.end())
    throw std::invalid_argument("Allan: cluster size 0");
  const std::size_t n = y.size();
  std::vector<AllanPoint> out;
  if (max_m(n) == 0) return out;

  // Phase X_k = sum_{i<k} (y_i - mean): the mean leaves the second differences unchanged
  // but keeps X small, so that they do not lose digits to cancellation. Taking the mean
  // relative to y_0 makes it exact for constant data, whose deviation is then exactly 0.
  const double y0 = y[0];
  const double mean =
      y0 + std::accumulate(y.begin(), y.end(), 0.0,
                           [y0](double s, double v) { return s + (v - y0); }) /
               static_cast<double>(n);
  Eigen::ArrayXd X(static_cast<Eigen::Index>(n + 1));
  X(0) = 0.0;
  for (std::size_t i = 0; i < n; ++i)
    X(static_cast<Eigen::Index>(i + 1)) = X(static_cast<Eigen::Index>(i)) + (y[i] - mean);

  for (std::size_t m : m_list) {
    if (!fits(n, m)) continue;
    const auto terms = static_cast<Eigen::Index>(n - 2 * m + 1);
    const auto mi = static_cast<Eigen::Index>(m);
    // Eigen reduces this with packed, reassociated partial sums.
    const double sum =
        (X.segment(2 * mi, terms) - 2.0 * X.segment(mi, terms) + X.head(terms)).square().sum();
    out.push_back(make_point(sum, m, n - 2 * m + 1, n, rate_hz));
  }
  return out;
}

WhiteNoiseFit fit_white_noise(const std::vector<AllanPoint>& curve, double rate_hz) {
  WhiteNoiseFit fit;
  if (!std::isfinite(rate_hz) || rate_hz <= 0.0) {
    fit.message = "rate_hz must be finite and > 0";
    return fit;
  }
  std::vector<AllanPoint> pts;
  for (const auto& p : curve) {
    if (!std::isfinite(p.oadev) || !std::isfinite(p.tau_s) || !std::isfinite(p.error)) {
      fit.message = "non-finite point in the Allan curve (NaN or infinite input)";
      return fit;
    }
    if (p.oadev > 0.0 && p.tau_s > 0.0 && p.error > 0.0) pts.push_back(p);
  }
  if (!curve.empty() && pts.empty()) {
    fit.message = "zero Allan deviation at every tau (constant data)";
    return fit;
  }
  if (pts.size() < 2) {
    fit.message = "fewer than 2 usable points in the Allan curve";
    return fit;
  }
  std::sort(pts.begin(), pts.end(),
            [](const AllanPoint& a, const AllanPoint& b) { return a.tau_s < b.tau_s; });

  // Eq. 6 with the slope fixed at -1/2: log N = log sigma + 1/2 log tau, averaged with
  // weights 1 / error^2 (the error of log sigma is the relative error of Eq. 8).
  constexpr double kDepartureErrors = 3.0;
  std::vector<double> logN(pts.size()), w(pts.size());
  for (std::size_t j = 0; j < pts.size(); ++j) {
    logN[j] = std::log(pts[j].oadev) + 0.5 * std::log(pts[j].tau_s);
    w[j] = 1.0 / (pts[j].error * pts[j].error);
  }
  auto fitted = [&](std::size_t count) {
    double sw = 0.0, swl = 0.0;
    for (std::size_t j = 0; j < count; ++j) {
      sw += w[j];
      swl += w[j] * logN[j];
    }
    return swl / sw;
  };
  // A point's departure from the line is judged by the error of the departure itself,
  // sqrt(error^2 - 1 / sum w) (the line shares that point): with the point's own error
  // instead, two points whose slope is far from -1/2 (a flat curve of moving-receiver
  // data, say) would still pass as a white region.
  auto consistent = [&](std::size_t count) {
    const double l = fitted(count);
    double sw = 0.0;
    for (std::size_t j = 0; j < count; ++j) sw += w[j];
    for (std::size_t j = 0; j < count; ++j) {
      const double departure_error = std::sqrt(std::max(0.0, 1.0 / w[j] - 1.0 / sw));
      if (std::abs(logN[j] - l) > kDepartureErrors * departure_error) return false;
    }
    return true;
  };

  std::size_t region = 0;
  for (std::size_t count = 2; count <= pts.size() && consistent(count); ++count) region = count;
  if (region == 0) {
    const double slope = std::log(pts[1].oadev / pts[0].oadev) /
                         std::log(pts[1].tau_s / pts[0].tau_s);
    fit.message = "no -1/2 slope region at the shortest taus (slope there is " +
                  std::to_string(slope) + ")";
    return fit;
  }
  fit.ok = true;
  fit.N = std::exp(fitted(region));          // Eq. 7: sigma at tau = 1 s
  fit.sigma_tau0 = fit.N * std::sqrt(rate_hz);  // sigma(t0) = N / sqrt(t0)
  fit.fit_tau_lo_s = pts.front().tau_s;
  fit.fit_tau_hi_s = pts[region - 1].tau_s;
  fit.points = region;
  return fit;
}

IncrementalAllan::IncrementalAllan(double rate_hz, std::vector<std::size_t> m_list)
    : rate_hz_(rate_hz), m_list_(std::move(m_list)) {
  require_rate(rate_hz_);
  if (m_list_.empty()) throw std::invalid_argument("IncrementalAllan: empty m_list");
  std::sort(m_list_.begin(), m_list_.end());
  m_list_.erase(std::unique(m_list_.begin(), m_list_.end()), m_list_.end());
  if (m_list_.front() == 0) throw std::invalid_argument("IncrementalAllan: cluster size 0");
  ring_.assign(2 * m_list_.back() + 1, 0.0);  // holds X_0 = 0 at slot 0
  sums_.assign(m_list_.size(), 0.0);
  terms_.assign(m_list_.size(), 0);
}

bool IncrementalAllan::add(double y) {
  if (!std::isfinite(y)) {
    ++rejected_;
    return false;
  }
  if (count_ == 0) offset_ = y;
  phase_ += y - offset_;
  ++count_;
  const std::size_t R = ring_.size();
  const std::size_t pos = count_ % R;  // slot of X_count
  ring_[pos] = phase_;
  for (std::size_t t = 0; t < m_list_.size(); ++t) {
    const std::size_t m = m_list_[t];
    if (count_ < 2 * m) break;  // sizes ascend: no X_{count - 2m} yet for this and beyond
    const std::size_t p1 = pos >= m ? pos - m : pos + R - m;
    const std::size_t p2 = pos >= 2 * m ? pos - 2 * m : pos + R - 2 * m;
    const double d = phase_ - 2.0 * ring_[p1] + ring_[p2];
    sums_[t] += d * d;
    ++terms_[t];
  }
  return true;
}

std::vector<AllanPoint> IncrementalAllan::curve() const {
  std::vector<AllanPoint> out;
  for (std::size_t t = 0; t < m_list_.size() && fits(count_, m_list_[t]); ++t)
    out.push_back(make_point(sums_[t], m_list_[t], terms_[t], count_, rate_hz_));
  return out;
}

double allan_sigma_tau0(std::span<const double> y) {
  if (y.size() < 3) return std::numeric_limits<double>::quiet_NaN();
  return overlapping_adev(y, 1.0, {1}).front().oadev;
}

}  // namespace vlp
