// SPDX-License-Identifier: Apache-2.0
// The core math on numpy arrays: the very functions the nodes call (plugins/*/ *_core), so a
// notebook computes exactly what a graph does. furrow.vo, furrow.fusion, furrow.stereo.
#include "math_bindings.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include "fusion/ekf.hpp"
#include "fusion/gate.hpp"
#include "messages.hpp"
#include "stereo/stereo_geometry.hpp"
#include "vo/icr.hpp"
#include "vo/klt_tracker.hpp"
#include "vo/phase_correlation.hpp"

namespace py = pybind11;

namespace furrow::pymod {
namespace {

using Points = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::vector<Eigen::Vector2d> points_of(const Points& a, const char* name) {
  if (a.ndim() != 2 || a.shape(1) != 2) {
    throw py::value_error(std::string(name) + " must be an (N, 2) array");
  }
  std::vector<Eigen::Vector2d> out(static_cast<std::size_t>(a.shape(0)));
  auto r = a.unchecked<2>();
  for (py::ssize_t i = 0; i < a.shape(0); ++i) out[i] = Eigen::Vector2d(r(i, 0), r(i, 1));
  return out;
}

py::array_t<double> array_of(const std::vector<Eigen::Vector2d>& pts) {
  py::array_t<double> a({static_cast<py::ssize_t>(pts.size()), py::ssize_t{2}});
  auto w = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < pts.size(); ++i) w(i, 0) = pts[i].x(), w(i, 1) = pts[i].y();
  return a;
}

// Applies keyword arguments to a params struct through a table of setters, rejecting unknown keys
// with the list of known ones (as the graph validator does).
template <class P>
struct Setters {
  std::vector<std::pair<const char*, std::function<void(P&, py::handle)>>> list;
  template <class M>
  Setters& add(const char* name, M P::*member) {
    list.emplace_back(name, [member](P& p, py::handle v) { p.*member = v.cast<M>(); });
    return *this;
  }
  Setters& add_fn(const char* name, std::function<void(P&, py::handle)> f) {
    list.emplace_back(name, std::move(f));
    return *this;
  }
  P apply(const py::kwargs& kw, const char* what) const {
    P p;
    for (auto [k, v] : kw) {
      const std::string key = py::str(k);
      bool found = false;
      for (const auto& [name, set] : list) {
        if (key == name) {
          set(p, v);
          found = true;
        }
      }
      if (!found) {
        std::string names;
        for (const auto& [name, set] : list) names += (names.empty() ? "" : ", ") + std::string(name);
        throw py::type_error(std::string(what) + ": unknown parameter '" + key + "' (known: " + names + ")");
      }
    }
    return p;
  }
};

const Setters<vo::KltParams>& klt_setters() {
  static const Setters<vo::KltParams> s = [] {
    Setters<vo::KltParams> s;
    s.add("max_features", &vo::KltParams::max_features)
        .add("quality_level", &vo::KltParams::quality_level)
        .add("min_distance", &vo::KltParams::min_distance)
        .add("block_size", &vo::KltParams::block_size)
        .add_fn("win_size", [](vo::KltParams& p, py::handle v) { p.win_size = cv::Size(v.cast<int>(), v.cast<int>()); })
        .add("max_level", &vo::KltParams::max_level)
        .add("max_iterations", &vo::KltParams::max_iterations)
        .add("epsilon", &vo::KltParams::epsilon)
        .add("min_eig_threshold", &vo::KltParams::min_eig_threshold)
        .add("max_fb_error", &vo::KltParams::max_fb_error)
        .add("max_residual", &vo::KltParams::max_residual)
        .add("border", &vo::KltParams::border)
        .add("replenish_fraction", &vo::KltParams::replenish_fraction)
        .add("grid_cols", &vo::KltParams::grid_cols)
        .add("grid_rows", &vo::KltParams::grid_rows)
        .add("min_occupied_fraction", &vo::KltParams::min_occupied_fraction)
        .add("fb_max_level", &vo::KltParams::fb_max_level)
        .add("fb_win_size", &vo::KltParams::fb_win_size)
        .add("predict_motion", &vo::KltParams::predict_motion)
        .add("predicted_max_level", &vo::KltParams::predicted_max_level)
        .add("motion_prior", &vo::KltParams::motion_prior)
        .add("prior_level", &vo::KltParams::prior_level)
        .add("prior_normalize_sigma", &vo::KltParams::prior_normalize_sigma)
        .add("prior_min_response", &vo::KltParams::prior_min_response)
        .add("edge_mask", &vo::KltParams::edge_mask)
        .add("edge_mask_level", &vo::KltParams::edge_mask_level)
        .add("edge_mask_sigma", &vo::KltParams::edge_mask_sigma)
        .add("edge_mask_threshold", &vo::KltParams::edge_mask_threshold);
    return s;
  }();
  return s;
}

const Setters<vo::PhaseCorrelatorParams>& pc_setters() {
  static const Setters<vo::PhaseCorrelatorParams> s = [] {
    Setters<vo::PhaseCorrelatorParams> s;
    s.add_fn("window", [](vo::PhaseCorrelatorParams& p, py::handle v) {
         const std::string w = v.cast<std::string>();
         if (w == "hanning") p.window = vo::WindowType::kHanning;
         else if (w == "none") p.window = vo::WindowType::kNone;
         else throw py::value_error("window must be 'hanning' or 'none'");
       })
        .add_fn("subpixel", [](vo::PhaseCorrelatorParams& p, py::handle v) {
          const std::string w = v.cast<std::string>();
          if (w == "centroid") p.subpixel = vo::SubPixelMethod::kCentroid;
          else if (w == "sinc") p.subpixel = vo::SubPixelMethod::kSinc;
          else throw py::value_error("subpixel must be 'centroid' or 'sinc'");
        })
        .add("min_response", &vo::PhaseCorrelatorParams::min_response)
        .add("centroid_radius", &vo::PhaseCorrelatorParams::centroid_radius)
        .add("min_texture_stddev", &vo::PhaseCorrelatorParams::min_texture_stddev);
    return s;
  }();
  return s;
}

py::dict shift_dict(const vo::PhaseShift& s) {
  py::dict d;
  d["dx"] = s.shift.x;
  d["dy"] = s.shift.y;
  d["response"] = s.response;
  d["valid"] = s.valid;
  d["reset"] = s.reset;
  return d;
}

py::dict flow_dict(const vo::FlowField& f) {
  const auto n = static_cast<py::ssize_t>(f.tracks.size());
  py::array_t<float> prev({n, py::ssize_t{2}}), cur({n, py::ssize_t{2}});
  py::array_t<float> fb(n), res(n);
  py::array_t<std::int64_t> id(n);
  py::array_t<std::int32_t> age(n);
  auto p = prev.mutable_unchecked<2>();
  auto c = cur.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const vo::Track& t = f.tracks[i];
    p(i, 0) = t.prev_pt.x, p(i, 1) = t.prev_pt.y;
    c(i, 0) = t.cur_pt.x, c(i, 1) = t.cur_pt.y;
    fb.mutable_at(i) = t.fb_error;
    res.mutable_at(i) = t.residual;
    id.mutable_at(i) = t.id;
    age.mutable_at(i) = t.age;
  }
  py::dict d;
  d["prev"] = prev, d["cur"] = cur, d["fb_error"] = fb, d["residual"] = res, d["id"] = id, d["age"] = age;
  d["image_size"] = py::make_tuple(f.image_size.width, f.image_size.height);
  d["detected"] = f.detected, d["lost"] = f.lost, d["reset"] = f.reset;
  return d;
}

fusion::StationPose station_of(py::object s) {
  if (s.is_none()) return {};
  auto t = s.cast<std::tuple<double, double, double>>();
  return {std::get<0>(t), std::get<1>(t), std::get<2>(t)};
}

std::shared_ptr<const fusion::Gate> gate_of(const std::string& gate, double probability, double sigmas,
                                            double max_residual) {
  if (gate == "none") return std::make_shared<fusion::NoGate>();
  if (gate == "chi_square") return std::make_shared<fusion::ChiSquareGate>(probability);
  if (gate == "mahalanobis") return std::make_shared<fusion::MahalanobisGate>(sigmas);
  if (gate == "range_residual") return std::make_shared<fusion::RangeResidualGate>(max_residual);
  throw py::value_error("gate must be none, chi_square, mahalanobis or range_residual");
}

py::dict update_dict(const fusion::UpdateResult& r) {
  py::dict d;
  d["status"] = std::string(fusion::to_string(r.status));
  d["accepted"] = r.status == fusion::Status::kOk || r.status == fusion::Status::kInitialized ||
                  r.status == fusion::Status::kReinitialized;
  d["nis"] = r.nis;
  d["innovation"] = Eigen::Vector2d(r.innovation);
  d["innovation_covariance"] = Eigen::Matrix2d(r.innovation_covariance);
  return d;
}

}  // namespace

void bind_math(pybind11::module_& m) {
  using py::arg;
  py::module_ vo = m.def_submodule("vo", "Visual odometry (thesis chapter 4): the code the vo.* nodes run.");

  py::class_<vo::KltTracker>(vo, "KltTracker",
                             "Shi-Tomasi + pyramidal LK tracker (thesis 4.2.1), as vo.klt runs it. "
                             "KltTracker(**params) with the fields of vo::KltParams.")
      .def(py::init([](py::kwargs kw) { return std::make_unique<vo::KltTracker>(klt_setters().apply(kw, "KltTracker")); }))
      .def("process", [](vo::KltTracker& t, const py::array& image) {
             py::array keep;
             const cv::Mat mat = mat_of(image, &keep);
             vo::FlowField f;
             {
               py::gil_scoped_release nogil;
               f = t.process(mat);
             }
             return flow_dict(f);
           }, arg("image"),
           "Tracks into `image` (uint8 grey or BGR): dict of prev/cur (N, 2) px, fb_error, residual, "
           "id, age, detected, lost, reset.")
      .def("reset", &vo::KltTracker::reset)
      .def_property_readonly("live_features", &vo::KltTracker::live_features);

  py::class_<vo::PhaseCorrelator>(vo, "PhaseCorrelator",
                                  "FFT phase correlation of consecutive frames (thesis 4.1), as "
                                  "vo.phase_correlation runs it.")
      .def(py::init([](py::kwargs kw) { return std::make_unique<vo::PhaseCorrelator>(pc_setters().apply(kw, "PhaseCorrelator")); }))
      .def("process", [](vo::PhaseCorrelator& c, const py::array& image) {
        py::array keep;
        const cv::Mat mat = mat_of(image, &keep);
        vo::PhaseShift s;
        {
          py::gil_scoped_release nogil;
          s = c.process(mat);
        }
        return shift_dict(s);
      }, arg("image"), "Shift of `image` against the previous one: dict dx, dy (px), response, valid, reset.")
      .def("reset", &vo::PhaseCorrelator::reset);

  vo.def("phase_correlate", [](const py::array& previous, const py::array& current, py::kwargs kw) {
    const auto params = pc_setters().apply(kw, "phase_correlate");
    py::array k1, k2;
    const cv::Mat a = mat_of(previous, &k1), b = mat_of(current, &k2);
    vo::PhaseShift s;
    {
      py::gil_scoped_release nogil;
      s = vo::phase_correlate(a, b, params);
    }
    return shift_dict(s);
  }, arg("previous"), arg("current"), "One-shot phase correlation (same arithmetic as PhaseCorrelator).");

  vo.def("heading_from_camera_displacement", [](double dx, double dy, double offset) {
    const auto a = vo::heading_from_camera_displacement(dx, dy, offset);
    return py::make_tuple(a.ds, a.dtheta);
  }, arg("dx_m"), arg("dy_m"), arg("camera_offset_m"),
     "(ds, dtheta) of the axle from the camera ground point's displacement (thesis 4.1.1).");

  vo.def("estimate_icr", [](const Points& from, const Points& to, py::kwargs kw) {
    static const Setters<vo::IcrParams> setters = [] {
      Setters<vo::IcrParams> s;
      s.add("max_pairs", &vo::IcrParams::max_pairs)
          .add("seed", &vo::IcrParams::seed)
          .add("min_separation", &vo::IcrParams::min_separation)
          .add("min_crossing_sin", &vo::IcrParams::min_crossing_sin)
          .add("min_rotation_for_centre", &vo::IcrParams::min_rotation_for_centre)
          .add("min_flow_fraction", &vo::IcrParams::min_flow_fraction)
          .add("want_centre", &vo::IcrParams::want_centre)
          .add("compensate_scale", &vo::IcrParams::compensate_scale);
      return s;
    }();
    const auto params = setters.apply(kw, "estimate_icr");
    const auto a = points_of(from, "from"), b = points_of(to, "to");
    if (a.size() != b.size()) throw py::value_error("from and to must have the same number of points");
    vo::IcrEstimate e;
    {
      py::gil_scoped_release nogil;
      e = vo::estimate_icr(a, b, params);
    }
    py::dict d;
    d["dtheta"] = e.dtheta;
    d["translation"] = Eigen::Vector2d(e.translation);
    d["centre_valid"] = e.centre_valid;
    d["centre"] = Eigen::Vector2d(e.centre);
    d["dtheta_thesis"] = e.dtheta_thesis;
    d["cloud"] = array_of(e.cloud);
    d["scale"] = e.scale;
    d["vectors"] = e.vectors;
    d["pairs"] = e.pairs;
    d["valid"] = e.valid;
    return d;
  }, arg("from"), arg("to"),
     "ICR from flow-vector bisectors (thesis 4.2.2): from/to (N, 2); dict dtheta, translation, "
     "centre, cloud, ...");

  py::module_ fu = m.def_submodule("fusion", "The EKF of thesis chapter 6: the code fusion.ekf runs.");
  fu.def("process_model", &fusion::process_model, arg("q"), arg("d_distance"), arg("d_theta"), "eq. 6.1");
  fu.def("measurement_model", [](const Eigen::Vector3d& q, py::object station) {
    return fusion::measurement_model(q, station_of(station));
  }, arg("q"), arg("station") = py::none(), "eq. 6.4: [range, bearing] of q from station (x, y, theta)");
  fu.def("measurement_jacobian", [](const Eigen::Vector3d& q, py::object station) {
    return Eigen::Matrix<double, 2, 3>(fusion::measurement_jacobian(q, station_of(station)));
  }, arg("q"), arg("station") = py::none(), "eq. 6.6");
  fu.def("chi_square_threshold", [](double probability, int dof) {
    if (dof < 1 || dof > fusion::ChiSquareGate::kMaxDof) throw py::value_error("dof must be 1..3");
    return fusion::ChiSquareGate(probability).threshold(dof);
  }, arg("probability") = 0.95, arg("dof") = 2, "The gate's NIS threshold (eq. 6.10).");

  py::class_<fusion::Ekf>(fu, "Ekf",
                          "The planar EKF: Ekf(pose=(x, y, theta), covariance=3x3, k_ss, k_stheta, "
                          "k_thetatheta, gate='chi_square', gate_probability=0.95, ...).")
      .def(py::init([](const Eigen::Vector3d& pose, py::object covariance, double k_ss, double k_stheta,
                       double k_thetatheta, const std::string& gate, double probability, double sigmas,
                       double max_residual, double min_range) {
             fusion::EkfOptions o;
             o.initial_pose = pose;
             if (!covariance.is_none()) o.initial_covariance = covariance.cast<Eigen::Matrix3d>();
             o.process_noise = {k_ss, k_stheta, k_thetatheta};
             o.min_range = min_range;
             const std::string bad = o.validate();
             if (!bad.empty()) throw py::value_error(bad);
             return std::make_unique<fusion::Ekf>(o, gate_of(gate, probability, sigmas, max_residual));
           }),
           arg("pose") = Eigen::Vector3d::Zero(), arg("covariance") = py::none(), arg("k_ss") = 2.5e-3,
           arg("k_stheta") = 1e-3, arg("k_thetatheta") = 2.5e-3, arg("gate") = "chi_square",
           arg("gate_probability") = 0.95, arg("gate_max_mahalanobis") = 3.0,
           arg("gate_max_range_residual") = 1.0, arg("min_range") = 1e-3)
      .def("predict", [](fusion::Ekf& f, double d_distance, double d_theta, py::object covariance) {
        fusion::OdometryIncrement u;
        u.d_distance = d_distance;
        u.d_theta = d_theta;
        if (!covariance.is_none()) u.covariance = covariance.cast<Eigen::Matrix2d>();
        return std::string(fusion::to_string(f.predict(u)));
      }, arg("d_distance"), arg("d_theta"), arg("covariance") = py::none(),
         "Time propagation eq. 6.1, 6.11; returns the status name ('ok', ...).")
      .def("update", [](fusion::Ekf& f, double range, double bearing, const Eigen::Matrix2d& covariance,
                        py::object station) {
        fusion::RangeBearingMeasurement z;
        z.range = range;
        z.bearing = bearing;
        z.covariance = covariance;
        z.station = station_of(station);
        return update_dict(f.update(z));
      }, arg("range"), arg("bearing"), arg("covariance"), arg("station") = py::none(),
         "Measurement update eq. 6.9-6.14 with the gate: dict status, accepted, nis, innovation, "
         "innovation_covariance.")
      .def_property_readonly("mean", [](const fusion::Ekf& f) { return Eigen::Vector3d(f.state().mean); })
      .def_property_readonly("covariance", [](const fusion::Ekf& f) { return Eigen::Matrix3d(f.state().covariance); })
      .def_property_readonly("initialized", [](const fusion::Ekf& f) { return f.state().initialized; });

  py::module_ st = m.def_submodule("stereo", "Stereo range and bearing (thesis chapter 5).");
  st.def("range_bearing", [](double disparity, double u_left, double u_right, double pan, double focal_px,
                             double cx_px, double baseline_m, double doffs_px, double sigma_disparity,
                             double sigma_u, double sigma_pan, double min_depth, double max_depth) {
    stereo::StereoCalibration c;
    c.focal_px = focal_px;
    c.cx_px = cx_px;
    c.baseline_m = baseline_m;
    c.doffs_px = doffs_px;
    stereo::RangeBearingInput in{disparity, u_left, u_right, pan, sigma_disparity, sigma_u, sigma_pan};
    const auto r = stereo::range_bearing(c, in, nullptr, min_depth, max_depth);
    py::dict d;
    d["valid"] = r.valid;
    d["depth"] = r.depth;
    d["lateral"] = r.lateral;
    d["range"] = r.range;
    d["bearing"] = r.bearing;
    d["covariance"] = Eigen::Matrix2d(r.covariance);
    d["world_x"] = r.world_x;
    d["world_y"] = r.world_y;
    d["reason"] = r.reason;
    return d;
  }, arg("disparity"), arg("u_left"), arg("u_right"), arg("pan") = 0.0, arg("focal_px") = 700.0,
     arg("cx_px") = 319.5, arg("baseline_m") = 0.40, arg("doffs_px") = 0.0, arg("sigma_disparity") = 0.3,
     arg("sigma_u") = 0.5, arg("sigma_pan") = 0.0, arg("min_depth") = 0.1, arg("max_depth") = 1e3,
     "Range, world bearing and their 2x2 covariance of the tag from its disparity (eq. 5.12-5.13).");
}

}  // namespace furrow::pymod
