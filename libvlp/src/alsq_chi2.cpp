// Chi-square quantile for the residual (outlier) test, from the regularized incomplete
// gamma function: Q(a, x) by its series when x < a + 1 and by Lentz's continued fraction
// otherwise (Numerical Recipes 6.2), inverted by bisection; and the NEES a chi-square
// test of a position's covariance takes.
#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "vlp/alsq.hpp"

namespace vlp {
namespace {

constexpr double kEps = 1e-16;

// Upper regularized incomplete gamma Q(a, x) = Gamma(a, x) / Gamma(a).
double gamma_q(double a, double x) {
  if (x <= 0.0) return 1.0;
  const double log_prefactor = -x + a * std::log(x) - std::lgamma(a);
  if (x < a + 1.0) {
    double term = 1.0 / a;
    double sum = term;
    for (int n = 1; n < 1000; ++n) {
      term *= x / (a + n);
      sum += term;
      if (std::abs(term) < std::abs(sum) * kEps) break;
    }
    return 1.0 - sum * std::exp(log_prefactor);
  }
  const double tiny = 1e-300;
  double b = x + 1.0 - a;
  double c = 1.0 / tiny;
  double d = 1.0 / b;
  double h = d;
  for (int i = 1; i < 1000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double delta = d * c;
    h *= delta;
    if (std::abs(delta - 1.0) < kEps) break;
  }
  return h * std::exp(log_prefactor);
}

}  // namespace

double chi_square_quantile(double upper_tail_probability, int dof) {
  const double p = upper_tail_probability;
  if (dof < 1 || !(p > 0.0 && p < 1.0)) return std::numeric_limits<double>::quiet_NaN();
  const double a = 0.5 * dof;
  // Q(a, x / 2) falls monotonically from 1 to 0: bracket, then bisect to full precision.
  double lo = 0.0;
  double hi = dof + 10.0;
  while (gamma_q(a, 0.5 * hi) > p) {
    lo = hi;
    hi *= 2.0;
  }
  for (int i = 0; i < 200 && hi - lo > 1e-14 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (gamma_q(a, 0.5 * mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double horizontal_nees(const Eigen::Matrix2d& P, const Eigen::Vector2d& d) {
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(P);
  if (!P.allFinite() || ldlt.info() != Eigen::Success || !ldlt.isPositive() || !(P.trace() > 0.0))
    return std::numeric_limits<double>::quiet_NaN();
  return d.dot(ldlt.solve(d));
}

}  // namespace vlp
