#pragma once
// Quantiles of a stream in bounded memory, for `vlp monitor`, which runs as long as the
// pipeline: keeping every latency and error to sort at the end grew it by 24 bytes per
// fix (tools/soak: +20 % in 3 min). A log-binned histogram in the manner of DDSketch
// (Masson, Rim, Lee, "DDSketch: a fast and fully-mergeable quantile sketch with
// relative-error guarantees", VLDB 2019): a positive value v falls in bin
// ceil(log_gamma v), gamma = (1 + a) / (1 - a), and the bin's representative
// 2 gamma^k / (gamma + 1) is within relative error a of every value in it. So is each
// quantile: the returned value is within a of the q-quantile order statistic
// (rank floor(q (n - 1)), the lower of the two that linear interpolation mixes).
// Bins cover [min_value, max_value]; values below min_value (zeros included) count as
// min_value's bin and above max_value as its bin, so memory is at most
// log(max/min) / log(gamma) counters (1e-9..1e9 at a = 0.005: 4145 counters).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace vlp::tool {

class QuantileSketch {
 public:
  explicit QuantileSketch(double relative_accuracy = 0.005, double min_value = 1e-9, double max_value = 1e9)
      : gamma_((1.0 + relative_accuracy) / (1.0 - relative_accuracy)),
        log_gamma_(std::log(gamma_)),
        min_value_(min_value),
        max_value_(max_value) {}

  // NaN is ignored (not a measurement); every other value is counted.
  void add(double v) {
    if (std::isnan(v)) return;
    // Clamped before the logarithm: an infinite value would not fit an int key.
    add_count(key_of(std::clamp(v, min_value_, max_value_)), 1);
  }

  // Adds other's counts (the sketches must share their accuracy and range): the sketch
  // of both streams together.
  void merge(const QuantileSketch& other) {
    for (std::size_t i = 0; i < other.counts_.size(); ++i)
      if (other.counts_[i] != 0) add_count(other.offset_ + static_cast<int>(i), other.counts_[i]);
  }

  std::uint64_t count() const { return n_; }
  std::size_t bins() const { return counts_.size(); }  // counters held

  // The q-quantile (q in [0, 1]) within the relative accuracy; NaN when empty.
  double quantile(double q) const {
    if (n_ == 0) return std::numeric_limits<double>::quiet_NaN();
    const auto rank = static_cast<std::uint64_t>(std::floor(std::clamp(q, 0.0, 1.0) * static_cast<double>(n_ - 1)));
    std::uint64_t seen = 0;
    for (std::size_t i = 0; i < counts_.size(); ++i) {
      seen += counts_[i];
      if (seen > rank) return value_of(offset_ + static_cast<int>(i));
    }
    return value_of(offset_ + static_cast<int>(counts_.size()) - 1);
  }

 private:
  void add_count(int k, std::uint32_t c) {
    if (counts_.empty()) {
      offset_ = k;
      counts_.assign(1, 0);
    } else if (k < offset_) {
      counts_.insert(counts_.begin(), static_cast<std::size_t>(offset_ - k), 0);
      offset_ = k;
    } else if (k >= offset_ + static_cast<int>(counts_.size())) {
      counts_.resize(static_cast<std::size_t>(k - offset_ + 1), 0);
    }
    counts_[static_cast<std::size_t>(k - offset_)] += c;
    n_ += c;
  }
  int key_of(double v) const { return static_cast<int>(std::ceil(std::log(v) / log_gamma_)); }
  double value_of(int k) const { return 2.0 * std::pow(gamma_, k) / (gamma_ + 1.0); }

  double gamma_, log_gamma_;
  double min_value_, max_value_;
  int offset_ = 0;
  std::vector<std::uint32_t> counts_;
  std::uint64_t n_ = 0;
};

// What the monitor reports of a stream: count, exact mean and maximum, and quantiles from
// the sketch, in constant memory.
class StreamStats {
 public:
  void add(double v) {
    if (std::isnan(v)) return;
    sketch_.add(v);
    sum_ += v;
    max_ = std::max(max_, v);
  }
  void merge(const StreamStats& other) {
    sketch_.merge(other.sketch_);
    sum_ += other.sum_;
    max_ = std::max(max_, other.max_);
  }
  std::uint64_t count() const { return sketch_.count(); }
  double mean() const { return count() == 0 ? std::numeric_limits<double>::quiet_NaN() : sum_ / static_cast<double>(count()); }
  double max() const { return count() == 0 ? std::numeric_limits<double>::quiet_NaN() : max_; }
  double quantile(double q) const { return sketch_.quantile(q); }

 private:
  QuantileSketch sketch_;
  double sum_ = 0.0;
  double max_ = -std::numeric_limits<double>::infinity();
};

}  // namespace vlp::tool
