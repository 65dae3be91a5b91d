#pragma once
// Noise measurement with Allan variance (paper Eqs. 1-8, Table I), computed as the
// overlapping Allan deviation of rate data by the NIST SP 1065 definitions.
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace vlp {

enum class TauSet { octave, decade, all };

struct AllanPoint {
  double tau_s = 0.0;      // T = n t0
  std::size_t m = 0;       // cluster size n of Eq. 1
  double oadev = 0.0;      // overlapping Allan deviation sigma(T), sqrt of Eq. 4
  std::size_t clusters = 0;  // number of terms in the overlapping sum, N_s - 2n + 1
  double error = 0.0;      // relative error of Eq. 8: 1 / sqrt(2 (N_s / n - 1))
};

// Cluster sizes m for a record of n_samples: octave (1, 2, 4, ...), decade
// (1, 2, 4, 10, 20, 40, ...), or every m; all with m < n_samples / 2 as Eq. 1 requires.
std::vector<std::size_t> tau_multiples(std::size_t n_samples, TauSet set);
// Cluster sizes nearest to the given taus (seconds) at rate_hz (at least 1), deduplicated,
// sorted, those that do not fit the record dropped. Throws std::invalid_argument when
// rate_hz or a tau is not finite and > 0.
std::vector<std::size_t> tau_multiples(std::size_t n_samples, const std::vector<double>& taus_s,
                                       double rate_hz);

// Relative error of the deviation at cluster size m for a record of n_samples (Eq. 8):
// 1 / sqrt(2 (n_samples / m - 1)).
double allan_error(std::size_t n_samples, std::size_t m);

// Overlapping Allan deviation of rate samples y at rate_hz for each cluster size in m_list
// (in the given order); sizes that do not fit the record (2 m >= y.size(), Eq. 1) are left
// out. Non-finite samples give NaN deviations, which fit_white_noise reports.
// Throws std::invalid_argument when rate_hz is not finite and > 0 or a size is 0.
std::vector<AllanPoint> overlapping_adev(std::span<const double> y, double rate_hz,
                                         const std::vector<std::size_t>& m_list);

// sigma(tau0): the overlapping Allan deviation at one sample (Eq. 4 at n = 1), the white
// sigma of a single reading of a still receiver; NaN for fewer than 3 samples.
double allan_sigma_tau0(std::span<const double> y);

// Table I steps 3-4: white noise from the -1/2 slope region of the curve. The region
// starts at the shortest tau and grows while every point in it stays within 3 errors
// of the fitted line (the Eq. 8 error of its departure from that line), so that drift,
// random walk or flicker at long taus ends it;
// log sigma = log N - 1/2 log tau is then fitted with weights 1 / error^2 (Eq. 6).
// ok = false (with message) for non-finite points, constant data, fewer than 2 usable
// points, a bad rate, or no -1/2 slope at the shortest taus.
struct WhiteNoiseFit {
  bool ok = false;
  double N = 0.0;            // white noise coefficient, sigma at tau = 1 s (Eqs. 6-7)
  double sigma_tau0 = 0.0;   // per-sample white sigma, N / sqrt(t0)
  double fit_tau_lo_s = 0.0, fit_tau_hi_s = 0.0;  // the region fitted
  std::size_t points = 0;
  std::string message;       // why not ok
};
WhiteNoiseFit fit_white_noise(const std::vector<AllanPoint>& curve, double rate_hz);

// Table I step 3 with two patterns: white noise plus a first-order Gauss-Markov process
// (colored noise of stationary sigma q and correlation time T), whose Allan variance is
//   sigma^2(tau) = N^2 / tau + (q^2 T / tau) [2 - (T / tau)(3 - 4 e^{-tau/T} + e^{-2 tau/T})].
// For each T on a log grid the model is linear in (N^2, q^2) and solved by non-negative
// least squares weighted by the Eq. 8 errors; the best T wins.
struct NoiseModelFit {
  bool ok = false;
  double N = 0.0;             // white coefficient (sigma at tau = 1 s)
  double sigma_tau0 = 0.0;    // per-sample white sigma
  double markov_sigma = 0.0;  // q, 0 when no colored part is found
  double markov_tau_s = 0.0;  // T
  // Variance of one sample: white plus colored, the R entry of Eq. 22 for single fixes.
  double sample_variance() const { return sigma_tau0 * sigma_tau0 + markov_sigma * markov_sigma; }
  std::string message;
};
NoiseModelFit fit_white_and_markov(const std::vector<AllanPoint>& curve, double rate_hz);

// Live form: each add() costs O(number of taus); the curve is available at any time and
// equals overlapping_adev over the samples accepted so far.
class IncrementalAllan {
 public:
  // m_list is sorted and deduplicated. Throws std::invalid_argument when rate_hz is not
  // finite and > 0, m_list is empty, or a size is 0.
  IncrementalAllan(double rate_hz, std::vector<std::size_t> m_list);
  // A non-finite sample is rejected (returns false, counted in rejected()) so that it
  // cannot poison the sums; the record continues as if it had not arrived.
  bool add(double y);
  std::size_t count() const { return count_; }  // accepted samples
  std::size_t rejected() const { return rejected_; }
  std::vector<AllanPoint> curve() const;  // taus that fit the record so far (2 m < count)
  double rate_hz() const { return rate_hz_; }
  const std::vector<std::size_t>& m_list() const { return m_list_; }

 private:
  double rate_hz_;
  std::vector<std::size_t> m_list_;
  std::size_t count_ = 0;
  std::size_t rejected_ = 0;
  std::vector<double> ring_;  // last 2 m_max + 1 phase values
  std::vector<double> sums_;  // per tau: sum of squared second differences
  std::vector<std::size_t> terms_;
  double phase_ = 0.0;
  double offset_ = 0.0;       // first sample, removed for numerical range
};

}  // namespace vlp
