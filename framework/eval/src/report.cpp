// SPDX-License-Identifier: Apache-2.0
#include "furrow/eval/report.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace furrow::eval {
namespace {

constexpr double kRadToDeg = 57.295779513082320876798;

std::string seconds_text(std::int64_t t_ns) { return format_ns_as_seconds(t_ns); }

FrameMetrics frame_metrics(const std::vector<AssociatedPair>& pairs, const Alignment& alignment) {
  FrameMetrics m;
  m.alignment = alignment;
  PairErrors e = pair_errors(pairs, alignment.gt_T_est);
  std::vector<double> abs_heading;
  abs_heading.reserve(e.heading_rad.size());
  for (double h : e.heading_rad) abs_heading.push_back(std::fabs(h));
  m.ate = compute_stats(e.position_m);
  m.heading = compute_stats(abs_heading);
  m.final = final_error(pairs, alignment.gt_T_est);
  m.cdf = compute_cdf(std::move(e.position_m));
  return m;
}

using Json = nlohmann::ordered_json;  // keys in the order written, as the report always had

Json stats_json(const ErrorStats& s) {
  return {{"count", s.count}, {"rmse", s.rmse},  {"mean", s.mean}, {"median", s.median},
          {"std", s.stddev},  {"min", s.min},    {"max", s.max}};
}

Json frame_json(const FrameMetrics& m, const JsonOptions& options) {
  Json f;
  f["alignment"] = {{"basis", to_string(m.alignment.basis)},
                    {"x_m", m.alignment.gt_T_est.x},
                    {"y_m", m.alignment.gt_T_est.y},
                    {"yaw_rad", m.alignment.gt_T_est.yaw}};
  f["ate_m"] = stats_json(m.ate);
  f["heading_abs_rad"] = stats_json(m.heading);
  f["final"] = {{"error_m", m.final.error_m},
                {"distance_m", m.final.distance_m},
                {"percent_of_distance", m.final.percent_of_distance},
                {"heading_error_rad", m.final.heading_error_rad}};
  Json& cdf = f["error_cdf"];
  cdf = {{"p50_m", m.cdf.quantile(0.5)},  {"p70_m", m.cdf.quantile(0.7)},
         {"p90_m", m.cdf.quantile(0.9)},  {"p95_m", m.cdf.quantile(0.95)},
         {"p99_m", m.cdf.quantile(0.99)}};
  if (options.cdf_points >= 2) {
    std::vector<double> fractions, errors;
    for (std::size_t k = 0; k < options.cdf_points; ++k) {
      const double p = static_cast<double>(k) / static_cast<double>(options.cdf_points - 1);
      fractions.push_back(p);
      errors.push_back(p == 0.0 ? (m.cdf.errors.empty() ? 0.0 : m.cdf.errors.front())
                                : m.cdf.quantile(p));
    }
    cdf["fraction"] = fractions;
    cdf["error_m"] = errors;
  }
  return f;
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), format, v);
  return buf;
}

}  // namespace

EvalResult evaluate(const Trajectory& est, const Trajectory& gt, const EvalOptions& options,
                    const std::string& est_name, const std::string& gt_name) {
  EvalResult r;
  r.est_name = est_name;
  r.gt_name = gt_name;
  r.options = options;
  r.est_count = est.size();
  r.gt_count = gt.size();
  if (est.empty()) throw EvalError(est_name + ": no poses");
  if (gt.empty()) throw EvalError(gt_name + ": no poses");
  const Association a = associate(est, gt, options.association);
  r.matched = a.pairs.size();
  r.unmatched_outside = a.unmatched_outside;
  r.unmatched_gap = a.unmatched_gap;
  r.max_gap_s = a.max_gap_s;
  for (const AssociatedPair& p : a.pairs) r.interpolated += p.gt_interpolated ? 1 : 0;
  if (a.pairs.size() < kMinMatchedPairs) {
    std::ostringstream msg;
    msg << (a.pairs.empty() ? "no overlap: none" : "too little overlap: only 1") << " of the "
        << est.size() << " poses of " << est_name << " (t = " << seconds_text(est.front().t_ns)
        << " .. " << seconds_text(est.back().t_ns) << " s) matches " << gt_name
        << " (t = " << seconds_text(gt.front().t_ns) << " .. " << seconds_text(gt.back().t_ns)
        << " s) within " << options.association.tolerance_s << " s; at least " << kMinMatchedPairs
        << " are needed (are both on the same clock and in seconds?)";
    throw EvalError(msg.str());
  }
  r.duration_s = static_cast<double>(a.pairs.back().est.t_ns - a.pairs.front().est.t_ns) * 1e-9;
  r.distance_m = a.pairs.back().gt_distance_m;
  r.unaligned = frame_metrics(a.pairs, Alignment{});
  r.aligned = frame_metrics(a.pairs, align_se2(a.pairs));
  r.relative = relative_error(a.pairs, options.segments);
  for (double interval : options.heading_intervals_s) {
    r.heading_increments.push_back(heading_increment_error(a.pairs, interval));
  }
  r.turn = turn_error(a.pairs);
  r.along_path = error_along_path(a.pairs, r.aligned.alignment.gt_T_est);
  return r;
}

std::string to_json(const EvalResult& r, const JsonOptions& options) {
  Json j = {{"format", "furrow.eval/1"},
            {"estimate", r.est_name},
            {"ground_truth", r.gt_name},
            {"align", to_string(r.options.align)}};
  j["association"] = {{"tolerance_s", r.options.association.tolerance_s},
                      {"max_gap_s", r.max_gap_s},
                      {"estimate_poses", r.est_count},
                      {"ground_truth_poses", r.gt_count},
                      {"matched", r.matched},
                      {"interpolated", r.interpolated},
                      {"unmatched_outside", r.unmatched_outside},
                      {"unmatched_gap", r.unmatched_gap},
                      {"duration_s", r.duration_s},
                      {"distance_m", r.distance_m}};
  j["unaligned"] = frame_json(r.unaligned, options);
  j["aligned_se2"] = frame_json(r.aligned, options);
  Json segments = Json::array();
  for (const SegmentError& s : r.relative.per_length) {
    segments.push_back({{"length_m", s.length_m},
                        {"count", s.count},
                        {"translation_percent_mean", s.translation_percent_mean},
                        {"translation_percent_rmse", s.translation_percent_rmse},
                        {"translation_percent_median", s.translation_percent_median},
                        {"translation_percent_max", s.translation_percent_max},
                        {"rotation_deg_per_m_mean", s.rotation_deg_per_m_mean},
                        {"rotation_deg_per_m_max", s.rotation_deg_per_m_max}});
  }
  j["relative"] = {{"count", r.relative.count},
                   {"translation_percent_mean", r.relative.translation_percent_mean},
                   {"rotation_deg_per_m_mean", r.relative.rotation_deg_per_m_mean},
                   {"segments", segments}};
  Json increments = Json::array();
  for (const HeadingIncrementError& h : r.heading_increments) {
    increments.push_back({{"interval_s", h.interval_s},
                          {"count", h.count},
                          {"rms_rad", h.rms_rad},
                          {"mean_rad", h.mean_rad},
                          {"max_abs_rad", h.max_abs_rad}});
  }
  j["heading_increments"] = increments;
  j["turn"] = {{"gt_rad", r.turn.gt_turn_rad},
               {"est_rad", r.turn.est_turn_rad},
               {"error_rad", r.turn.error_rad},
               {"percent", r.turn.percent}};
  if (options.include_samples) {
    std::vector<double> t, d, e_u, e_a, h_u, h_a;
    for (const PathErrorSample& s : r.along_path) {
      t.push_back(s.t_s);
      d.push_back(s.distance_m);
      e_u.push_back(s.error_unaligned_m);
      e_a.push_back(s.error_aligned_m);
      h_u.push_back(s.heading_error_unaligned_rad);
      h_a.push_back(s.heading_error_aligned_rad);
    }
    j["along_path"] = {{"t_s", t},
                       {"distance_m", d},
                       {"error_unaligned_m", e_u},
                       {"error_aligned_m", e_a},
                       {"heading_error_unaligned_rad", h_u},
                       {"heading_error_aligned_rad", h_a}};
  }
  // NaN and infinity (a metric with no data) are written as null, as before: JSON has neither.
  return j.dump(2) + "\n";
}

std::string to_text(const EvalResult& r) {
  std::ostringstream o;
  o << "estimate:     " << r.est_name << " (" << r.est_count << " poses)\n"
    << "ground truth: " << r.gt_name << " (" << r.gt_count << " poses)\n"
    << "associated:   " << r.matched << " pairs (" << r.interpolated << " interpolated), "
    << r.unmatched_outside + r.unmatched_gap << " unmatched (" << r.unmatched_outside
    << " outside, " << r.unmatched_gap << " in gaps), tolerance "
    << r.options.association.tolerance_s << " s\n"
    << "covered:      " << fmt("%.3f", r.distance_m) << " m in " << fmt("%.3f", r.duration_s)
    << " s\n";
  const Se2& t = r.aligned.alignment.gt_T_est;
  o << "SE(2) align:  x " << fmt("%.4f", t.x) << " m, y " << fmt("%.4f", t.y) << " m, yaw "
    << fmt("%.3f", t.yaw * kRadToDeg) << " deg (from " << to_string(r.aligned.alignment.basis)
    << ")\n\n";

  auto row = [&o](const char* label, double u, double a, const char* format) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "%-28s %14s %14s\n", label, fmt(format, u).c_str(),
                  fmt(format, a).c_str());
    o << buf;
  };
  char head[160];
  std::snprintf(head, sizeof(head), "%-28s %14s %14s\n", "metric", "unaligned", "aligned SE(2)");
  o << head;
  const FrameMetrics& u = r.unaligned;
  const FrameMetrics& a = r.aligned;
  row("ATE RMSE [m]", u.ate.rmse, a.ate.rmse, "%.4f");
  row("ATE mean [m]", u.ate.mean, a.ate.mean, "%.4f");
  row("ATE median [m]", u.ate.median, a.ate.median, "%.4f");
  row("ATE std [m]", u.ate.stddev, a.ate.stddev, "%.4f");
  row("ATE max [m]", u.ate.max, a.ate.max, "%.4f");
  row("error 70% below [m]", u.cdf.quantile(0.7), a.cdf.quantile(0.7), "%.4f");
  row("error 95% below [m]", u.cdf.quantile(0.95), a.cdf.quantile(0.95), "%.4f");
  row("final position error [m]", u.final.error_m, a.final.error_m, "%.4f");
  row("final error [% of dist.]", u.final.percent_of_distance, a.final.percent_of_distance, "%.3f");
  row("heading RMSE [deg]", u.heading.rmse * kRadToDeg, a.heading.rmse * kRadToDeg, "%.3f");
  row("heading mean |err| [deg]", u.heading.mean * kRadToDeg, a.heading.mean * kRadToDeg, "%.3f");
  row("heading max |err| [deg]", u.heading.max * kRadToDeg, a.heading.max * kRadToDeg, "%.3f");
  for (const HeadingIncrementError& h : r.heading_increments) {
    // Alignment-free: the same number in both columns.
    const std::string label = "heading incr. " + fmt("%g", h.interval_s) + " s RMS [deg]";
    if (h.count == 0) {
      char buf[160];
      std::snprintf(buf, sizeof(buf), "%-28s %14s %14s\n", label.c_str(), "-", "-");
      o << buf;
    } else {
      row(label.c_str(), h.rms_rad * kRadToDeg, h.rms_rad * kRadToDeg, "%.3f");
    }
  }
  row("total turn read [deg]", r.turn.est_turn_rad * kRadToDeg, r.turn.est_turn_rad * kRadToDeg,
      "%.2f");
  row("total true turn [deg]", r.turn.gt_turn_rad * kRadToDeg, r.turn.gt_turn_rad * kRadToDeg,
      "%.2f");
  if (std::isfinite(r.turn.percent)) {
    row("turn error [% of turn]", r.turn.percent, r.turn.percent, "%.2f");
  }

  o << "\nrelative error (KITTI-style, on ground-truth distance, alignment-free)\n";
  char line[200];
  std::snprintf(line, sizeof(line), "%-10s %7s %12s %12s %12s %14s\n", "segment", "count",
                "mean [%]", "median [%]", "max [%]", "rot [deg/m]");
  o << line;
  for (const SegmentError& s : r.relative.per_length) {
    if (s.count == 0) {
      std::snprintf(line, sizeof(line), "%-10s %7s %12s %12s %12s %14s\n",
                    (fmt("%g", s.length_m) + " m").c_str(), "0", "-", "-", "-", "-");
    } else {
      std::snprintf(line, sizeof(line), "%-10s %7zu %12.3f %12.3f %12.3f %14.4f\n",
                    (fmt("%g", s.length_m) + " m").c_str(), s.count, s.translation_percent_mean,
                    s.translation_percent_median, s.translation_percent_max,
                    s.rotation_deg_per_m_mean);
    }
    o << line;
  }
  std::snprintf(line, sizeof(line), "%-10s %7zu %12.3f %12s %12s %14.4f\n", "all", r.relative.count,
                r.relative.translation_percent_mean, "", "", r.relative.rotation_deg_per_m_mean);
  o << line;
  if (r.relative.count == 0) {
    o << "(no segment fits: the run is shorter than the shortest segment length)\n";
  }
  return o.str();
}

std::string to_csv(const EvalResult& r) {
  std::ostringstream o;
  o << "t_s,distance_m,gt_x,gt_y,est_x,est_y,est_aligned_x,est_aligned_y,error_unaligned_m,"
       "error_aligned_m,heading_error_unaligned_rad,heading_error_aligned_rad\n";
  o.precision(10);
  for (const PathErrorSample& s : r.along_path) {
    o << s.t_s << ',' << s.distance_m << ',' << s.gt_x << ',' << s.gt_y << ',' << s.est_x << ','
      << s.est_y << ',' << s.est_aligned_x << ',' << s.est_aligned_y << ',' << s.error_unaligned_m
      << ',' << s.error_aligned_m << ',' << s.heading_error_unaligned_rad << ','
      << s.heading_error_aligned_rad << '\n';
  }
  return o.str();
}

}  // namespace furrow::eval
