#include "vlp/tracker.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>

#include "vlp/config_error.hpp"
#include "vlp/lambertian.hpp"

namespace vlp {

void TrackerConfig::validate() const {
  alsq.validate();
  ekf.validate();
  imm.validate();
  noise.validate();
  if (lost_after_frames < 1) throw ConfigError("TrackerConfig", 0, "lost_after_frames", "must be >= 1");
  if (!(lost_probability > 0.0 && lost_probability < 1.0))
    throw ConfigError("TrackerConfig", 0, "lost_probability", "must be in (0, 1)");
  if (!(bent_tilt_probability > 0.0 && bent_tilt_probability < 1.0))
    throw ConfigError("TrackerConfig", 0, "bent_tilt_probability", "must be in (0, 1)");
  if (!(shadow_probability > 0.0 && shadow_probability < 1.0))
    throw ConfigError("TrackerConfig", 0, "shadow_probability", "must be in (0, 1)");
  if (!(shadow_memory_s >= 0.0 && std::isfinite(shadow_memory_s)))
    throw ConfigError("TrackerConfig", 0, "shadow_memory_s", "must be finite and >= 0");
  if (!(confirm_probability > 0.0 && confirm_probability < 1.0))
    throw ConfigError("TrackerConfig", 0, "confirm_probability", "must be in (0, 1)");
  if (alsq.solve_height)
    throw ConfigError("TrackerConfig", 0, "alsq.solve_height", "the tracker positions in 2-D");
}

namespace {

TrackerConfig checked(TrackerConfig c) {
  c.validate();
  // One tilt setting for both estimators, and one prior: the fix's is the EKF's
  // stationary spread of the tilt.
  c.alsq.estimate_tilt = c.ekf.estimate_tilt;
  if (c.ekf.estimate_tilt) c.alsq.tilt_prior_sigma = c.ekf.tilt_sigma;
  return c;
}

}  // namespace

TrackerConfig tracker_config_for(const RoomMap& map, TrackerConfig config) {
  if (config.noise.kind == NoiseModelKind::model_error && map.receiver.model_tilt_error > 0.0 &&
      !config.ekf.estimate_tilt) {
    config.ekf.estimate_tilt = true;
    config.ekf.tilt_sigma = std::max(map.receiver.model_tilt_error, 1e-6);  // within EkfConfig's bounds
  }
  return config;
}

Tracker::Tracker(RoomMap map, TrackerConfig config)
    : config_(checked(tracker_config_for(map, std::move(config)))),
      solver_(map, config_.noise.kind == NoiseModelKind::model_error ? model_error_alsq(config_.alsq, map)
                                                                    : config_.alsq),
      filter_(map, config_.ekf, config_.imm),
      model_error_(map_model_error(map, config_.noise), config_.noise),
      allan_sigma_(Eigen::VectorXd::Constant(static_cast<Eigen::Index>(map.leds.size()),
                                             std::numeric_limits<double>::quiet_NaN())),
      last_low_s_(allan_sigma_),
      shadow_start_(allan_sigma_) {
  disagree_chi2_ = chi_square_quantile(config_.lost_probability, 2);
  confirm_chi2_ = chi_square_quantile(config_.confirm_probability, 2);
  nis_limit_.assign(map.leds.size() + 1, 0.0);
  for (std::size_t k = 1; k <= map.leds.size(); ++k)
    nis_limit_[k] = chi_square_quantile(config_.lost_probability, static_cast<int>(k));
}

void Tracker::set_noise_sigma(std::size_t led, double sigma) {
  if (led >= static_cast<std::size_t>(allan_sigma_.size())) return;
  allan_sigma_[static_cast<Eigen::Index>(led)] = usable_sigma(sigma) ? sigma : std::nan("");
}

void Tracker::restart() {
  filter_ = Imm(map(), config_.ekf, config_.imm);
  gated_run_ = nis_run_ = disagree_run_ = any_run_ = 0;
  unconfirmed_.clear();
  last_low_s_.setConstant(std::numeric_limits<double>::quiet_NaN());
}

Eigen::VectorXd Tracker::white_sigma(const Eigen::VectorXd& row_sigma) const {
  const Eigen::Index n = allan_sigma_.size();
  Eigen::VectorXd s = allan_sigma_;
  if (row_sigma.size() == n)
    for (Eigen::Index i = 0; i < n; ++i)
      if (usable_sigma(row_sigma[i])) s[i] = row_sigma[i];
  double largest = 0.0;
  for (const double v : s)
    if (std::isfinite(v)) largest = std::max(largest, v);
  if (largest <= 0.0) return {};
  for (double& v : s)
    if (!std::isfinite(v)) v = largest;
  return s;
}

void Tracker::initialize(const Fix& fix, double t_s, TrackerOutput& out, const std::string& why) {
  filter_.initialize(fix, t_s);  // Table II step 1
  gated_run_ = nis_run_ = disagree_run_ = any_run_ = 0;
  out.step = TrackStep{};
  out.step.status = TrackStatus::reset;
  out.step.leds_used = static_cast<int>(fix.used.size());
  out.step.message = why;
  // A fix that dropped LEDs may have dropped the wrong ones (during a shadow at 10 Hz,
  // the track was re-initialised 1-1.5 m off from such fixes).
  if (fix.status == FixStatus::ok)
    unconfirmed_.clear();
  else
    unconfirmed_ = "started from a fix with status " + std::string(to_string(fix.status));
}

TrackerOutput Tracker::step(double t_s, const Eigen::VectorXd& rss, const Eigen::VectorXd& row_sigma) {
  TrackerOutput out;
  const auto n = static_cast<Eigen::Index>(map().leds.size());
  if (rss.size() != n || (row_sigma.size() != 0 && row_sigma.size() != n) || !std::isfinite(t_s)) {
    out.fix.message = "rss or sigma of the wrong size, or a time that is not finite";
    out.step.status = TrackStatus::bad_input;
    out.step.message = out.fix.message;
    return out;
  }

  // R for this frame (noise_model.hpp).
  const Eigen::VectorXd white = white_sigma(row_sigma);
  Eigen::VectorXd fix_sigma, ekf_sigma;
  const bool paper = config_.noise.kind == NoiseModelKind::paper;
  if (paper || !model_error_.has_scale(white)) {
    fix_sigma = white;  // Eq. 22, or C_R I (Eq. 15) when empty
  } else {
    fix_sigma = observation_sigma(rss, model_error_.sigma_or_estimate(white), model_error_.model_error());
  }
  out.fix = solver_.solve(rss, fix_sigma);
  // The track uses every fix with a position, ambiguous ones too: their covariance spans
  // the alternatives, and the track can tell a dropped LED's suspects apart (below).
  const Fix& fix = out.fix;
  ekf_sigma = fix_sigma;
  // The EKF takes R as diagonal: each LED's reading gets the shared components' share of
  // its variance (noise_model.hpp) beside its own, at the fix or else at the track. The
  // tilt's varies from survey row to row, faster than the EKF's tilt states follow. The
  // common gain's does not, where the EKF estimates it: that state's step at 1 Hz
  // (gain_sigma sqrt(1 - phi^2), 2.5 % at the defaults) spans the 2-3 % row-to-row gain
  // error the field runs' calibrations measure, and in R too it would count twice (on
  // those runs the track was ok on 106 rows instead of 132, its error 0.073 m, not 0.071).
  const bool where = fix.has_position() || filter_.initialized();
  const bool with_gain = !config_.ekf.estimate_gain;
  const bool shared_error =
      (with_gain && map().receiver.model_gain_error > 0.0) || map().receiver.model_tilt_error > 0.0;
  if (!paper && shared_error && fix_sigma.size() == n && where) {
    const Eigen::Vector3d at = fix.has_position() ? fix.position_m
                                                  : Eigen::Vector3d(filter_.x_m(), filter_.y_m(), map().receiver.height_m);
    const Eigen::Vector2d tilt = fix.has_position() ? fix.tilt : filter_.tilt();
    const Eigen::VectorXd shared = shared_model_error(
        map(), at, tilt.allFinite() ? slope_normal(tilt.x(), tilt.y()) : map().receiver.normal, with_gain);
    for (Eigen::Index i = 0; i < n; ++i)
      if (std::isfinite(shared[i]) && std::isfinite(fix_sigma[i]))
        ekf_sigma[i] = std::hypot(fix_sigma[i], shared[i] * rss[i]);
  }
  const bool scaleless = fix_sigma.size() == 0;
  if (scaleless) {
    // The variance factor while R = C_R I (see the top of tracker.hpp).
    if (fix.has_position() && fix.used.size() > 2 && std::isfinite(fix.chi2)) {
      factor_sum_ += fix.chi2 / static_cast<double>(fix.used.size() - 2);
      ++factor_count_;
    }
    if (factor_count_ > 0 && factor_sum_ > 0.0)
      ekf_sigma = Eigen::VectorXd::Constant(
          n, std::sqrt(config_.alsq.default_variance * factor_sum_ / static_cast<double>(factor_count_)));
  }
  if (!paper && config_.noise.online) model_error_.add(fix, rss, white);
  out.sigma = ekf_sigma;
  out.rejected = fix.dropped;

  const auto fix_for_ekf = [&](const Fix& of) {
    Fix f = of;
    if (scaleless && ekf_sigma.size() == n)
      f.covariance *= ekf_sigma[0] * ekf_sigma[0] / config_.alsq.default_variance;
    return f;
  };
  // Each LED's prior of a shadow this frame (below), and those held out of the update as
  // still shadowed: their memory is not renewed by it, or a held LED could never come
  // back (at the prediction's spread a reading as modelled is not ten times likelier
  // than a shadowed one).
  Eigen::VectorXd prior = Eigen::VectorXd::Constant(n, config_.shadow_probability);
  std::vector<std::size_t> held;
  const auto finish = [&] {
    // The memory of a rejected LED starts at its posterior of a shadow against the
    // track without it, so that a reading the residual test dropped by chance is soon
    // forgotten (started at 1, it held such LEDs in the paper's clean room for the next
    // frames: its 10 Hz dynamic test 0.019 -> 0.020 m).
    for (const std::size_t i : out.rejected) {
      const auto k = static_cast<Eigen::Index>(i);
      if (config_.shadow_memory_s <= 0.0 || std::find(held.begin(), held.end(), i) != held.end() ||
          !(rss[k] > 0.0))
        continue;
      double q = 1.0;
      if (filter_.initialized()) {
        const double log_odds = shadow_log_odds(filter_, t_s, i, rss[k], prior[k], ekf_sigma);
        if (!std::isnan(log_odds)) q = 1.0 / (1.0 + std::exp(-log_odds));
      }
      last_low_s_[k] = t_s;
      shadow_start_[k] = q;
    }
    if (config_.constrain_to_room) filter_.constrain_position(Eigen::Vector2d::Zero(), map().size_m.head<2>());
    out.have_track = filter_.initialized();
    if (!out.have_track) return;
    out.position_m = {filter_.x_m(), filter_.y_m()};
    out.velocity_mps = {filter_.vx_mps(), filter_.vy_mps()};
    out.tilt = filter_.tilt();
    if (config_.ekf.estimate_gain) out.gain = std::exp(filter_.log_gain());
    out.covariance = filter_.covariance().topLeftCorner<4, 4>();
    out.position_sigma_m = filter_.position_sigma_m();
  };

  // An LED the fix's residual test dropped (blocked light) does not update the track
  // either: with a 1 s step the prediction's spread is wide enough for the gate to pass
  // it, and it would pull the update as far as it pulled the fix.
  Eigen::VectorXd rss_ekf = rss;
  for (const std::size_t i : fix.dropped) rss_ekf[static_cast<Eigen::Index>(i)] = std::numeric_limits<double>::quiet_NaN();
  // The fix could not tell which of its suspects is off and dropped one: the track can.
  // Left out instead is the suspect that reads furthest below the track's prediction in
  // units of its noise (a blocked lamp reads low). Measured against the joint NIS of the
  // rest at the prediction and against the deficit over the innovation's spread, this
  // picked the blocked LED more often on simulated walks and did best on the field runs:
  // at 1 Hz the prediction's spread swamps both.
  const bool weighed = !fix.suspects.empty() && fix.dropped.size() == 1 && filter_.initialized();
  if (weighed) {
    const double dt = std::max(0.0, t_s - filter_.time_s());
    const Eigen::Vector2d predicted(filter_.x_m() + filter_.vx_mps() * dt, filter_.y_m() + filter_.vy_mps() * dt);
    std::size_t lowest = n;
    double lowest_z = 0.0;
    for (const std::size_t j : fix.suspects) {
      const auto k = static_cast<Eigen::Index>(j);
      const double h = model_rss(filter_, j, predicted);
      const double s = ekf_sigma.size() == n && std::isfinite(ekf_sigma[k]) && ekf_sigma[k] > 0.0 ? ekf_sigma[k] : h;
      const double z = s > 0.0 ? (rss[k] - h) / s : 0.0;
      if (z < lowest_z) lowest = j, lowest_z = z;
    }
    if (lowest < static_cast<std::size_t>(n) && lowest != fix.dropped.front()) {
      const auto k = static_cast<Eigen::Index>(fix.dropped.front());
      rss_ekf[k] = rss[k];
      rss_ekf[static_cast<Eigen::Index>(lowest)] = std::numeric_limits<double>::quiet_NaN();
      out.rejected = {lowest};
    }
  }

  bool any_seen = false;
  for (Eigen::Index i = 0; i < n; ++i) any_seen |= std::isfinite(rss[i]) && rss[i] > 0.0;

  if (!filter_.initialized()) {
    if (fix.has_position()) {
      initialize(fix_for_ekf(fix), t_s, out, "initialised from the fix");
    } else if (any_seen) {
      // No fix yet (e.g. two LEDs in view): start from the whole room, an honest prior,
      // and let the EKF use what it sees.
      Fix room;
      room.position_m = 0.5 * map().size_m;
      room.covariance.setZero();
      room.covariance(0, 0) = map().size_m.x() * map().size_m.x() / 12.0;
      room.covariance(1, 1) = map().size_m.y() * map().size_m.y() / 12.0;
      filter_.initialize(room, t_s);
      unconfirmed_ = "started from the whole room";
      // A fix that converged but failed the residual test still marks the basin to start
      // the iterations from (from the room's centre they can fall into another one).
      const std::optional<Eigen::Vector2d> near =
          fix.position_m.head<2>().allFinite() ? std::optional<Eigen::Vector2d>(fix.position_m.head<2>())
                                               : std::nullopt;
      out.step = filter_.update(t_s, rss_ekf, ekf_sigma, near);
      if (out.step.status == TrackStatus::ok) out.step.status = TrackStatus::degraded;
      out.step.message = "no fix yet: started from the whole room; " + out.step.message;
    } else {
      out.step.status = TrackStatus::not_initialized;
      out.step.message = "waiting for a first fix: " + fix.message;
    }
    finish();
    return out;
  }

  // The LEDs left out of the update that the track's own gate, at its prediction, would
  // not reject as low: the track does not confirm that they are blocked. And the
  // prediction itself (the filter coasting, on a copy), whose tilt spread judges the
  // update's turn of the tilt below.
  bool unconfirmed_left_out = false;
  std::optional<Imm> predicted;
  if (config_.ekf.estimate_tilt) {
    const Eigen::VectorXd none = Eigen::VectorXd::Constant(n, std::numeric_limits<double>::quiet_NaN());
    for (Eigen::Index i = 0; i < n && !unconfirmed_left_out; ++i) {
      if (!(std::isfinite(rss[i]) && rss[i] > 0.0) || std::isfinite(rss_ekf[i])) continue;
      Imm probe = filter_;
      Eigen::VectorXd alone = none;
      alone[i] = rss[i];
      const std::vector<std::size_t> low = probe.update(t_s, alone, ekf_sigma).gated_low;
      unconfirmed_left_out = std::find(low.begin(), low.end(), static_cast<std::size_t>(i)) == low.end();
    }
    if (unconfirmed_left_out) {
      predicted = filter_;
      predicted->update(t_s, none);
    }
  }

  // A shadow lasts: an LED rejected as low in a recent frame is likelier shadowed now
  // than the others, under the prior pi_j = p + (q_j - p) exp(-age / shadow_memory_s) (p =
  // shadow_probability, q_j its posterior of a shadow when rejected; the shadow test
  // below takes pi_j too). Where pi_j is at least one half, its reading is weighed
  // against the update from the LEDs not recently low: shadowed, uniform on [0, h_j];
  // not, the density that update gives it (its Laplace log density, ekf.cpp). It stays
  // out of the update while shadowed is the likelier. At 10
  // Hz two shadowed lamps passed the gate once the track's spread had grown over a few
  // frames without them, and the update jumped 0.6-1 m to where a tilt fits them (ok on
  // 63 of 3760 shadowed frames of Tracker.ShadowsLastingASecondAtTenHertz, now 2). At 1
  // Hz a prior that has decayed below one half is left to the gate: the update from
  // fewer LEDs was too poor a reference, and held LEDs that read as modelled.
  if (config_.shadow_memory_s > 0.0) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double p = config_.shadow_probability;
    std::vector<std::size_t> recent;
    Eigen::VectorXd rest = rss_ekf;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!std::isfinite(last_low_s_[i])) continue;
      const double decay = std::exp(-std::max(0.0, t_s - last_low_s_[i]) / config_.shadow_memory_s);
      // Below 1 even in the frame it was rejected in (a repeated time stamp): odds stay finite.
      prior[i] = std::clamp(p + (shadow_start_[i] - p) * decay, p, 1.0 - 1e-9);
      if (!(std::isfinite(rss_ekf[i]) && rss_ekf[i] > 0.0) || prior[i] < 0.5) continue;
      recent.push_back(static_cast<std::size_t>(i));
      rest[i] = nan;
    }
    // The prediction alone is too wide at 1 Hz to tell a shadow from a reading as modelled.
    if (!recent.empty()) {
      Imm base = filter_;
      base.update(t_s, rest, ekf_sigma);
      for (const std::size_t j : recent) {
        const auto k = static_cast<Eigen::Index>(j);
        if (shadow_log_odds(base, t_s, j, rss[k], prior[k], ekf_sigma) > 0.0) held.push_back(j);
      }
    }
  }
  // The fix that judges the track (the lost and confirmation tests below, and the
  // update's second start) is made without the held LEDs: the frame's fix fitted them.
  std::optional<Fix> refit;
  if (std::any_of(held.begin(), held.end(), [&](std::size_t j) {
        return std::find(fix.used.begin(), fix.used.end(), j) != fix.used.end();
      })) {
    Eigen::VectorXd masked = rss;
    for (const std::size_t j : held) masked[static_cast<Eigen::Index>(j)] = std::numeric_limits<double>::quiet_NaN();
    refit = solver_.solve(masked, fix_sigma);
  }
  for (const std::size_t j : held) {
    rss_ekf[static_cast<Eigen::Index>(j)] = std::numeric_limits<double>::quiet_NaN();
    out.rejected.push_back(j);
  }
  const Fix& judge = refit ? *refit : fix;
  const auto held_ids = [&] {
    std::string ids;
    for (const std::size_t j : held) ids += (ids.empty() ? "" : " and ") + map().leds[j].id;
    return ids;
  };

  const std::optional<Eigen::Vector2d> start =
      judge.has_position() ? std::optional<Eigen::Vector2d>(judge.position_m.head<2>()) : std::nullopt;
  const Imm before = filter_;
  out.step = filter_.update(t_s, rss_ekf, ekf_sigma, start);
  TrackStep& st = out.step;
  // The update's turn of the tilt against the prediction's spread of it (chi-square, 2 dof).
  bool tilt_bent = false;
  if (predicted && predicted->initialized() && filter_.initialized()) {
    const Eigen::Vector2d d = filter_.tilt() - predicted->tilt();
    const Eigen::LDLT<Eigen::Matrix2d> Ptt(
        Eigen::Matrix2d(predicted->covariance().block<2, 2>(Ekf::tilt_index, Ekf::tilt_index)));
    tilt_bent = Ptt.info() == Eigen::Success &&
                d.dot(Ptt.solve(d)) > chi_square_quantile(config_.bent_tilt_probability, 2);
  }
  if (st.status == TrackStatus::not_initialized) {  // a gap longer than max_dt_s
    if (judge.has_position())
      initialize(fix_for_ekf(judge), t_s, out, "re-initialised from the fix after a gap: " + st.message);
    finish();
    return out;
  }
  if (st.status == TrackStatus::bad_input) {
    finish();
    return out;
  }
  for (const std::size_t i : st.gated_low)
    if (std::find(out.rejected.begin(), out.rejected.end(), i) == out.rejected.end()) out.rejected.push_back(i);

  // Is the track lost? (see the top of tracker.hpp)
  const bool all_gated = st.status == TrackStatus::coasting && st.leds_gated > 0;
  gated_run_ = all_gated ? gated_run_ + 1 : 0;
  const bool nis_high = st.leds_used > 0 && st.nis > nis_limit_[static_cast<std::size_t>(st.leds_used)];
  nis_run_ = nis_high ? nis_run_ + 1 : (st.leds_used > 0 ? 0 : nis_run_);
  // The track against a fix (chi-square, 2 dof; NaN: no position).
  const auto against = [&](const Fix& f) {
    if (!f.has_position()) return std::numeric_limits<double>::quiet_NaN();
    const Eigen::Vector2d d = Eigen::Vector2d(filter_.x_m(), filter_.y_m()) - f.position_m.head<2>();
    const Eigen::Matrix2d C =
        filter_.covariance().topLeftCorner<2, 2>() + fix_for_ekf(f).covariance.topLeftCorner<2, 2>();
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(C);
    return ldlt.info() == Eigen::Success ? d.dot(ldlt.solve(d)) : std::numeric_limits<double>::quiet_NaN();
  };
  const double track_fix_chi2 = against(judge);
  const bool disagree = track_fix_chi2 > disagree_chi2_;
  // The held LEDs may be the ones that would correct a track the shadow bent: while the
  // frame's own fix, which used them, disagrees, the track is not ok either way.
  const bool held_disputed = refit && against(fix) > disagree_chi2_;
  disagree_run_ = disagree ? disagree_run_ + 1 : (judge.has_position() ? 0 : disagree_run_);
  // One test or another failing frame after frame is a lost track too: a track 2 m off
  // with a wild velocity was gated, then beyond its NIS bound, then off the fix, in turn.
  const bool judged = all_gated || st.leds_used > 0 || judge.has_position();
  any_run_ = (all_gated || nis_high || disagree) ? any_run_ + 1 : (judged ? 0 : any_run_);
  const int worst = std::max({gated_run_, nis_run_, disagree_run_, any_run_});
  bool suspect = false;  // degraded below because the update may be wrong
  if (worst >= config_.lost_after_frames && judge.has_position()) {
    const std::string why = gated_run_ >= config_.lost_after_frames   ? "every LED gated"
                            : nis_run_ >= config_.lost_after_frames   ? "innovations beyond their bound"
                            : disagree_run_ >= config_.lost_after_frames ? "track and fix disagree"
                                                                         : "the gate, NIS or fix test failed";
    initialize(fix_for_ekf(judge), t_s, out,
               "track lost (" + why + " for " + std::to_string(worst) + " frames): re-initialised from the fix");
  } else if (st.status == TrackStatus::ok && (disagree || nis_high)) {
    st.status = TrackStatus::degraded;
    suspect = true;
    st.message = disagree ? "track and fix disagree" : "innovations beyond their bound";
  } else if (st.status == TrackStatus::ok && held_disputed) {
    st.status = TrackStatus::degraded;
    suspect = true;
    st.message =
        "held " + held_ids() + " out as still shadowed; the frame's fix, which used it, disagrees with the track";
  } else if (st.status == TrackStatus::ok && judge.fits_nowhere()) {
    // The readings fit no position (three of five lamps shadowed): the update from 3 or
    // more of them that the gate let through is bent the same way.
    st.status = TrackStatus::degraded;
    suspect = true;
    st.message = "the frame's fix is " + std::string(to_string(judge.status)) + ": the update is not confirmed";
  } else if (st.status == TrackStatus::ok && judge.status == FixStatus::ambiguous && !judge.dropped.empty() &&
             !weighed) {
    // The fix cannot tell which LEDs are off and the track did not weigh them (it does
    // for one dropped suspect): the update rests on the fix's guess.
    st.status = TrackStatus::degraded;
    suspect = true;
    st.message = "the frame's fix cannot tell which LEDs are off: the update is not confirmed";
  } else if (st.status == TrackStatus::ok && judge.status == FixStatus::outliers_dropped && judge.dropped.size() >= 2 &&
             judge.used.size() <= 3) {
    // Two or more lamps dropped and three kept, one degree of freedom: a third shadowed
    // one among them passes the residual test as well (three of five shadowed lamps give
    // such fixes 1.5 m off), and at a 1 s step the prediction cannot tell.
    st.status = TrackStatus::degraded;
    suspect = true;
    st.message = "the frame's fix dropped " + std::to_string(judge.dropped.size()) +
                 " LEDs and kept three: the update is not confirmed";
  } else if (st.status == TrackStatus::ok && unconfirmed_left_out && tilt_bent) {
    // The fix left out an LED that reads as the track predicts and the update turned the
    // tilt beyond the prediction's spread to fit the rest: with two of five lamps
    // shadowed, a fix dropped an unshadowed one and tilted 0.2 to fit the shadowed ones,
    // 1.8 m off, and a young track at 1 Hz could not tell.
    st.status = TrackStatus::degraded;
    suspect = true;
    st.message = "the update turned the tilt to fit the LEDs the fix kept; the track does not find one it left out "
                 "blocked";
  } else if (const ShadowRival r = st.status == TrackStatus::ok
                                       ? shadow_rival(before, t_s, rss, rss_ekf, ekf_sigma, st, prior)
                                       : ShadowRival{};
             !r.shadowed.empty()) {
    // Read as shadowed, one or two of the LEDs the update used let the rest fit a place
    // far enough, and likely enough, that the position's sigma over both is beyond
    // max_ok_sigma_m: with one or two of five lamps shadowed the update fitted all of
    // them 0.7-1.7 m off, and at 1 Hz the walking model could not tell.
    st.status = TrackStatus::degraded;
    suspect = true;
    std::string ids;
    for (const std::size_t j : r.shadowed) ids += (ids.empty() ? "" : " and ") + map().leds[j].id;
    char why[160];
    std::snprintf(why, sizeof why,
                  " let the others fit %.2f m away (probability %.2f): the position sigma over both is %.2f m",
                  r.distance_m, r.probability, r.sigma_m);
    st.message = "read as shadowed, " + ids + why;
  } else if (st.status == TrackStatus::ok && scaleless && static_cast<double>(factor_count_) < config_.noise.warmup_fixes) {
    // R's scale rests on a few fixes' variance factor: a chi-square sample of a few
    // degrees of freedom can be a tenth of the truth, and so can P.
    st.status = TrackStatus::degraded;
    st.message = "R's scale from " + std::to_string(factor_count_) + " fixes so far";
  }
  // The tests above judge the update against a state that earlier suspect readings may
  // have moved: a shadow of one second at 10 Hz pulled the track 0.5-2 m off over a few
  // frames, each of which was degraded or passed them in turn.
  if (suspect || (st.status == TrackStatus::degraded && tilt_beyond_prior(config_.ekf, filter_.tilt()))) {
    unconfirmed_ = st.message;
  } else if (st.status == TrackStatus::ok && !unconfirmed_.empty()) {
    if (!refit && fix.status == FixStatus::ok && track_fix_chi2 <= confirm_chi2_) {
      unconfirmed_.clear();
    } else {
      st.status = TrackStatus::degraded;
      st.message = "not confirmed by a fix since: " + unconfirmed_;
    }
  }
  // A track that held LEDs out has gone its own way from the frame's fix: a fix of all
  // of them, once they read as modelled again, confirms it (a shadow at 10 Hz left a
  // track 0.6 m off with its tilt bent, inside the lost test's bound).
  if (refit && unconfirmed_.empty()) unconfirmed_ = "held " + held_ids() + " out as still shadowed";
  finish();
  return out;
}

double Tracker::shadow_log_odds(const Imm& f, double t_s, std::size_t led, double reading, double prior,
                                const Eigen::VectorXd& sigma) const {
  const double h = model_rss(f, led, {f.x_m(), f.y_m()});
  if (!(h > reading)) return -std::numeric_limits<double>::infinity();  // a shadow only takes light away
  Imm probe = f;
  Eigen::VectorXd alone = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(map().leds.size()),
                                                    std::numeric_limits<double>::quiet_NaN());
  alone[static_cast<Eigen::Index>(led)] = reading;
  const TrackStep ps = probe.update(t_s, alone, sigma);
  if (std::find(ps.gated_low.begin(), ps.gated_low.end(), led) != ps.gated_low.end())
    return std::numeric_limits<double>::infinity();
  if (ps.leds_used != 1) return std::numeric_limits<double>::quiet_NaN();
  return std::log(prior / (1.0 - prior)) - std::log(h) - ps.log_likelihood;
}

double Tracker::model_rss(const Imm& f, std::size_t led, const Eigen::Vector2d& xy) const {
  const Eigen::Vector2d tilt = f.tilt();
  const Eigen::Vector3d normal = tilt.allFinite() ? slope_normal(tilt.x(), tilt.y()) : map().receiver.normal;
  return std::exp(f.log_gain()) * vlp::rss(map().leds[led], map().receiver.lambertian_order,
                                           {xy.x(), xy.y(), map().receiver.height_m}, normal);
}

Tracker::ShadowRival Tracker::shadow_rival(const Imm& before, double t_s, const Eigen::VectorXd& rss,
                                          const Eigen::VectorXd& rss_ekf, const Eigen::VectorXd& sigma,
                                          const TrackStep& st, const Eigen::VectorXd& prior) const {
  const auto n = static_cast<Eigen::Index>(map().leds.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::size_t> used;
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::isfinite(rss_ekf[i]) && rss_ekf[i] > 0.0 &&
        std::find(st.gated.begin(), st.gated.end(), static_cast<std::size_t>(i)) == st.gated.end())
      used.push_back(static_cast<std::size_t>(i));
  const Eigen::Vector2d x(filter_.x_m(), filter_.y_m());
  const Eigen::LDLT<Eigen::Matrix2d> P(Eigen::Matrix2d(filter_.covariance().topLeftCorner<2, 2>()));
  const std::size_t m = used.size();
  if (P.info() != Eigen::Success || m < 3) return {};
  static const double outside = chi_square_quantile(0.05, 2);  // the update's 95 % ellipse; once: it bisects
  ShadowRival best;
  best.sigma_m = config_.ekf.max_ok_sigma_m;
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = a; b < m; ++b) {  // S = {a} when b == a, else {a, b}
      std::vector<std::size_t> S{used[a]};
      if (b != a) S.push_back(used[b]);
      if (m - S.size() < 2) continue;
      // H1: the LEDs in S are shadowed, the rest as the model says. Its update from the
      // rest must pass the NIS bound, and lie outside the update's ellipse to matter.
      Imm rival = before;
      Eigen::VectorXd rest = rss_ekf, only = Eigen::VectorXd::Constant(n, nan);
      for (const std::size_t j : S) {
        rest[static_cast<Eigen::Index>(j)] = nan;
        only[static_cast<Eigen::Index>(j)] = rss[static_cast<Eigen::Index>(j)];
      }
      const TrackStep rs = rival.update(t_s, rest, sigma);
      const auto kept = static_cast<int>(m - S.size());
      if (rs.leds_used != kept || rs.nis > nis_limit_[static_cast<std::size_t>(kept)]) continue;
      const Eigen::Vector2d d = Eigen::Vector2d(rival.x_m(), rival.y_m()) - x;
      if (d.dot(P.solve(d)) <= outside) continue;
      // A shadow only takes light away: each LED in S must read below the rival's
      // prediction h_j, and under H1 its reading is uniform on [0, h_j] (density 1/h_j).
      double log_h = 0.0, prior_log_odds = 0.0;
      bool below = true;
      for (const std::size_t j : S) {
        const double h = model_rss(rival, j, {rival.x_m(), rival.y_m()});
        below = below && h > 0.0 && rss[static_cast<Eigen::Index>(j)] < h;
        log_h += std::log(h);
        const double pj = prior[static_cast<Eigen::Index>(j)];
        prior_log_odds += std::log(pj / (1.0 - pj));
      }
      if (!below) continue;
      // H0, all LEDs as the model says: S's readings given the rest, p(z_S | z_rest), the
      // rival updated with S alone (its Laplace log density, ekf.cpp). Posterior log odds
      // of H1 against H0 under each LED's prior of a shadow (shadow_probability, or more
      // when it read low lately: above):
      Imm probe = rival;
      const double log_h0 = probe.update(t_s, only, sigma).log_likelihood;
      const double log_odds = prior_log_odds - log_h - log_h0;
      const double w = 1.0 / (1.0 + std::exp(-log_odds));
      // The position's covariance over both hypotheses (the moment-matched mixture).
      const Eigen::Matrix2d mix = (1.0 - w) * Eigen::Matrix2d(filter_.covariance().topLeftCorner<2, 2>()) +
                                  w * Eigen::Matrix2d(rival.covariance().topLeftCorner<2, 2>()) +
                                  w * (1.0 - w) * d * d.transpose();
      const double sigma_m = largest_sigma_m(mix);
      if (sigma_m > best.sigma_m) best = {S, d.norm(), w, sigma_m};
    }
  return best;
}

}  // namespace vlp
