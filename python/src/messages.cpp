// SPDX-License-Identifier: Apache-2.0
#include "messages.hpp"

#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include <cstring>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <type_traits>

#include "furrow/messages.hpp"

namespace furrow::pymod {

namespace {

using msg::ActuatorCommand;
using msg::Diagnostics;
using msg::FlowField;
using msg::GroundFlow;
using msg::GroundDisplacement;
using msg::ImageFrame;
using msg::ImagePair;
using msg::MotionIncrement;
using msg::Pose2D;
using msg::RangeBearing;
using msg::Scalar;
using msg::ServoCommand;
using msg::TagObservation;
using msg::VehicleState;

// A packet of a type Python has no class for: it can be passed on, not read.
struct OpaqueMessage {
  Packet packet;
};

struct Entry {
  std::string name;
  std::function<pyb::object(const Packet&)> to_py;
  std::function<bool(pyb::handle)> is;
  std::function<Packet(pyb::handle, Timestamp)> from_py;
};

std::vector<Entry>& entries() {
  static std::vector<Entry> e;
  return e;
}

template <class T>
void add_entry() {
  entries().push_back(Entry{
      std::string(message_type_name<T>()),
      [](const Packet& p) {
        return pyb::cast(std::const_pointer_cast<T>(p.shared<T>()));
      },
      [](pyb::handle h) { return pyb::isinstance<T>(h); },
      [](pyb::handle h, Timestamp stamp) {
        std::shared_ptr<T> sp = h.cast<std::shared_ptr<T>>();
        return Packet::share<T>(stamp, std::shared_ptr<const T>(std::move(sp)));
      }});
}

int numpy_type_of(int depth) {
  switch (depth) {
    case CV_8U: return pyb::detail::npy_api::NPY_UBYTE_;
    case CV_8S: return pyb::detail::npy_api::NPY_BYTE_;
    case CV_16U: return pyb::detail::npy_api::NPY_USHORT_;
    case CV_16S: return pyb::detail::npy_api::NPY_SHORT_;
    case CV_32S: return pyb::detail::npy_api::NPY_INT_;
    case CV_32F: return pyb::detail::npy_api::NPY_FLOAT_;
    case CV_64F: return pyb::detail::npy_api::NPY_DOUBLE_;
  }
  throw std::invalid_argument("image depth " + std::to_string(depth) + " has no numpy type");
}

pyb::dtype dtype_of(int depth) {
  switch (depth) {
    case CV_8U: return pyb::dtype::of<std::uint8_t>();
    case CV_8S: return pyb::dtype::of<std::int8_t>();
    case CV_16U: return pyb::dtype::of<std::uint16_t>();
    case CV_16S: return pyb::dtype::of<std::int16_t>();
    case CV_32S: return pyb::dtype::of<std::int32_t>();
    case CV_32F: return pyb::dtype::of<float>();
    case CV_64F: return pyb::dtype::of<double>();
  }
  throw std::invalid_argument("image depth " + std::to_string(depth) + " has no numpy type");
}

int depth_of(const pyb::dtype& dt) {
  const char kind = dt.kind();
  const auto size = dt.itemsize();
  if (kind == 'u' && size == 1) return CV_8U;
  if (kind == 'i' && size == 1) return CV_8S;
  if (kind == 'u' && size == 2) return CV_16U;
  if (kind == 'i' && size == 2) return CV_16S;
  if (kind == 'i' && size == 4) return CV_32S;
  if (kind == 'f' && size == 4) return CV_32F;
  if (kind == 'f' && size == 8) return CV_64F;
  throw std::invalid_argument("an image must be uint8, int8, uint16, int16, int32, float32 or "
                              "float64, not " + std::string(pyb::str(static_cast<const pyb::handle&>(dt))));
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

// (N, 2) float32 array of points.
pyb::array_t<float> points_array(const std::vector<msg::Track>& tracks, bool cur) {
  pyb::array_t<float> a({static_cast<pyb::ssize_t>(tracks.size()), pyb::ssize_t{2}});
  auto r = a.mutable_unchecked<2>();
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const cv::Point2f& p = cur ? tracks[i].cur : tracks[i].prev;
    r(i, 0) = p.x;
    r(i, 1) = p.y;
  }
  return a;
}

template <class T, class F>
pyb::array_t<T> column(const std::vector<msg::Track>& tracks, F get) {
  pyb::array_t<T> a(static_cast<pyb::ssize_t>(tracks.size()));
  auto r = a.template mutable_unchecked<1>();
  for (std::size_t i = 0; i < tracks.size(); ++i) r(i) = get(tracks[i]);
  return a;
}

Eigen::Matrix2d matrix2(const pyb::object& o) {
  if (o.is_none()) return Eigen::Matrix2d::Zero();
  return o.cast<Eigen::Matrix2d>();
}
Eigen::Matrix3d matrix3(const pyb::object& o) {
  if (o.is_none()) return Eigen::Matrix3d::Zero();
  return o.cast<Eigen::Matrix3d>();
}

const char* level_name(Diagnostics::Level l) {
  switch (l) {
    case Diagnostics::Level::kOk: return "ok";
    case Diagnostics::Level::kWarn: return "warn";
    case Diagnostics::Level::kError: return "error";
  }
  return "?";
}

ImageFrame make_frame(const pyb::array& image, const std::string& camera, std::int64_t index) {
  ImageFrame f;
  f.camera = camera;
  f.index = index;
  f.image = mat_copy(image);
  return f;
}

// FlowField (pixels, with image_size) and GroundFlow (metres): one binding, two classes.
template <class F>
void bind_flow(pyb::module_& m, const char* name, const char* doc) {
  namespace py = pybind11;
  using py::arg;
  const std::string type = name;
  auto make = [type](py::object prev, py::object cur, py::object quality, py::object id,
                     py::object age, const std::string& camera, double dt, double confidence) {
    F f;
    f.camera = camera;
    f.dt = dt;
    f.confidence = confidence;
    auto p = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(prev);
    auto c = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(cur);
    if (!p || !c || p.ndim() != 2 || c.ndim() != 2 || p.shape(1) != 2 || c.shape(1) != 2 ||
        p.shape(0) != c.shape(0)) {
      throw std::invalid_argument(type + ": prev and cur must be (N, 2) arrays of equal N");
    }
    const auto n = static_cast<std::size_t>(p.shape(0));
    using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;
    auto opt = [&](py::object o, const char* what) -> Arr {
      if (o.is_none()) return Arr();
      auto a = Arr::ensure(o);
      if (!a || a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != n) {
        throw std::invalid_argument(type + ": " + what + " must be an (N,) array");
      }
      return a;
    };
    const auto q = opt(quality, "quality"), ids = opt(id, "id"), ages = opt(age, "age");
    f.tracks.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      msg::Track& t = f.tracks[i];
      t.prev = cv::Point2f(static_cast<float>(p.at(i, 0)), static_cast<float>(p.at(i, 1)));
      t.cur = cv::Point2f(static_cast<float>(c.at(i, 0)), static_cast<float>(c.at(i, 1)));
      t.quality = q.size() ? static_cast<float>(q.at(i)) : 1.0f;
      t.id = ids.size() ? static_cast<std::int64_t>(ids.at(i)) : static_cast<std::int64_t>(i);
      t.age = ages.size() ? static_cast<int>(ages.at(i)) : 1;
    }
    return f;
  };
  py::class_<F, std::shared_ptr<F>> cls(m, name, doc);
  if constexpr (std::is_same_v<F, FlowField>) {
    cls.def(py::init([make](py::object prev, py::object cur, py::object quality, py::object id,
                            py::object age, const std::string& camera,
                            std::pair<int, int> image_size, double dt, double confidence) {
              F f = make(prev, cur, quality, id, age, camera, dt, confidence);
              f.image_size = cv::Size(image_size.first, image_size.second);
              return f;
            }),
            arg("prev"), arg("cur"), arg("quality") = py::none(), arg("id") = py::none(),
            arg("age") = py::none(), arg("camera") = "",
            arg("image_size") = std::pair<int, int>(0, 0), arg("dt") = 0.0,
            arg("confidence") = 0.0);
    cls.def_property_readonly("image_size", [](const F& f) {
      return py::make_tuple(f.image_size.width, f.image_size.height);
    });
  } else {
    cls.def(py::init(make), arg("prev"), arg("cur"), arg("quality") = py::none(),
            arg("id") = py::none(), arg("age") = py::none(), arg("camera") = "", arg("dt") = 0.0,
            arg("confidence") = 0.0);
  }
  cls.def_readonly("camera", &F::camera)
      .def_readonly("dt", &F::dt)
      .def_readonly("confidence", &F::confidence)
      .def_property_readonly("prev", [](const F& f) { return points_array(f.tracks, false); })
      .def_property_readonly("cur", [](const F& f) { return points_array(f.tracks, true); })
      .def_property_readonly("quality", [](const F& f) {
        return column<float>(f.tracks, [](const msg::Track& t) { return t.quality; });
      })
      .def_property_readonly("id", [](const F& f) {
        return column<std::int64_t>(f.tracks, [](const msg::Track& t) { return t.id; });
      })
      .def_property_readonly("age", [](const F& f) {
        return column<std::int32_t>(f.tracks, [](const msg::Track& t) { return t.age; });
      })
      .def("__len__", [](const F& f) { return f.tracks.size(); })
      .def("__repr__", [type](const F& f) {
        return "furrow." + type + "(camera='" + f.camera + "', " + std::to_string(f.tracks.size()) +
               " tracks, confidence=" + fmt(f.confidence) + ")";
      });
  add_entry<F>();
}

}  // namespace

pyb::array mat_view(const cv::Mat& mat, pyb::handle owner) {
  std::vector<pyb::ssize_t> shape{mat.rows, mat.cols};
  std::vector<pyb::ssize_t> strides{static_cast<pyb::ssize_t>(mat.step[0]),
                                    static_cast<pyb::ssize_t>(mat.elemSize())};
  if (mat.channels() > 1) {
    shape.push_back(mat.channels());
    strides.push_back(static_cast<pyb::ssize_t>(mat.elemSize1()));
  }
  pyb::array a(dtype_of(mat.depth()), shape, strides, mat.data, owner);
  // Packets are immutable: numpy refuses writes into the view (and setflags(write=True) too,
  // since the array does not own its memory).
  pyb::detail::array_proxy(a.ptr())->flags &= ~pyb::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

cv::Mat mat_of(const pyb::array& in, pyb::array* keep) {
  if (in.ndim() != 2 && in.ndim() != 3) {
    throw std::invalid_argument("an image must be a 2-D (H, W) or 3-D (H, W, C) array, got " +
                                std::to_string(in.ndim()) + " dimensions");
  }
  const int depth = depth_of(in.dtype());
  const int channels = in.ndim() == 3 ? static_cast<int>(in.shape(2)) : 1;
  if (channels < 1 || channels > 4) {
    throw std::invalid_argument("an image has 1 to 4 channels, got " + std::to_string(channels));
  }
  pyb::array a = in;
  const auto item = static_cast<pyb::ssize_t>(in.itemsize());
  const bool inner_ok = in.strides(1) == item * channels && (in.ndim() == 2 || in.strides(2) == item);
  if (!inner_ok || in.strides(0) < 0) {
    a = pyb::array::ensure(in, pyb::array::c_style);
  }
  if (keep) *keep = a;
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)),
                 CV_MAKETYPE(depth, channels), const_cast<void*>(a.data()),
                 static_cast<std::size_t>(a.strides(0)));
}

cv::Mat mat_copy(const pyb::array& array) {
  pyb::array keep;
  return mat_of(array, &keep).clone();
}

const std::vector<std::string>& message_type_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& e : entries()) n.push_back(e.name);
    return n;
  }();
  return names;
}

pyb::object to_python(const Packet& packet) {
  const std::string_view type = packet.type_name();
  for (const auto& e : entries()) {
    if (e.name == type) return e.to_py(packet);
  }
  return pyb::cast(OpaqueMessage{packet});
}

Packet from_python(pyb::handle object, Timestamp stamp, const std::string& expected) {
  if (pyb::isinstance<OpaqueMessage>(object)) {
    const Packet& p = object.cast<const OpaqueMessage&>().packet;
    if (expected != "Any" && p.type_name() != expected) {
      throw std::invalid_argument("got a " + std::string(p.type_name()) + ", expected " + expected);
    }
    return p.at(stamp);
  }
  for (const auto& e : entries()) {
    if (!e.is(object)) continue;
    if (expected != "Any" && e.name != expected) {
      throw std::invalid_argument("got a furrow." + e.name + ", expected furrow." + expected);
    }
    return e.from_py(object, stamp);
  }
  throw std::invalid_argument("got a " + std::string(pyb::str(pyb::type::handle_of(object).attr("__name__"))) +
                              ", expected furrow." + expected +
                              " (a message object: furrow.Pose2D(...), furrow.Scalar(...), ...)");
}

void bind_messages(pyb::module_& m) {
  namespace py = pybind11;
  using py::arg;

  py::class_<OpaqueMessage>(m, "OpaqueMessage",
                            "A packet of a message type Python has no class for: it can be "
                            "forwarded on a port of that type or 'Any', not read.")
      .def_property_readonly("type", [](const OpaqueMessage& o) { return std::string(o.packet.type_name()); })
      .def("__repr__", [](const OpaqueMessage& o) {
        return "furrow.OpaqueMessage(" + std::string(o.packet.type_name()) + ")";
      });

  py::class_<ImageFrame, std::shared_ptr<ImageFrame>>(
      m, "ImageFrame",
      "One camera image. `image` is a read-only numpy array: a view of the packet's pixels, not "
      "a copy. Made from Python, the array is copied (packets are immutable).")
      .def(py::init(&make_frame), arg("image"), arg("camera") = "", arg("index") = 0)
      .def_readonly("camera", &ImageFrame::camera)
      .def_readonly("index", &ImageFrame::index)
      .def_property_readonly(
          "image", [](py::object self) { return mat_view(self.cast<const ImageFrame&>().image, self); })
      .def_property_readonly("shape", [](const ImageFrame& f) {
        return f.image.channels() > 1 ? py::make_tuple(f.image.rows, f.image.cols, f.image.channels())
                                      : py::make_tuple(f.image.rows, f.image.cols);
      })
      .def("__repr__", [](const ImageFrame& f) {
        return "furrow.ImageFrame(camera='" + f.camera + "', index=" + std::to_string(f.index) + ", " +
               std::to_string(f.image.cols) + "x" + std::to_string(f.image.rows) + "x" +
               std::to_string(f.image.channels()) + ")";
      });
  add_entry<ImageFrame>();

  py::class_<ImagePair, std::shared_ptr<ImagePair>>(m, "ImagePair", "Two images grabbed together (stereo).")
      .def(py::init([](const pyb::array& left, const pyb::array& right, const std::string& camera,
                       std::int64_t index) {
             return ImagePair{make_frame(left, camera, index), make_frame(right, camera, index)};
           }),
           arg("left"), arg("right"), arg("camera") = "stereo", arg("index") = 0)
      .def_property_readonly("left", [](py::object self) {
        // Shares the pair: the frame object keeps the whole pair alive.
        auto pair = self.cast<std::shared_ptr<ImagePair>>();
        return py::cast(std::shared_ptr<ImageFrame>(pair, &pair->left));
      })
      .def_property_readonly("right", [](py::object self) {
        auto pair = self.cast<std::shared_ptr<ImagePair>>();
        return py::cast(std::shared_ptr<ImageFrame>(pair, &pair->right));
      })
      .def("__repr__", [](const ImagePair& p) {
        return "furrow.ImagePair(index=" + std::to_string(p.left.index) + ")";
      });
  add_entry<ImagePair>();

  bind_flow<FlowField>(m, "FlowField",
                       "Pixel flow: tracked features between consecutive frames, as arrays: prev "
                       "and cur (N, 2) float32 px of an image of image_size, quality (N,) float32 "
                       "0..1, id (N,) int64, age (N,) int32.");
  bind_flow<GroundFlow>(m, "GroundFlow",
                        "Ground flow (vo.ground_projection's output): the arrays of FlowField, "
                        "prev and cur in metres on the ground in the body frame; no image_size.");

  py::class_<GroundDisplacement, std::shared_ptr<GroundDisplacement>>(
      m, "GroundDisplacement",
      "Planar displacement of the body between two frames (body frame: m, rad) with variances.")
      .def(py::init([](double dx, double dy, double dtheta, double var_dx, double var_dy,
                       double var_dtheta, double confidence, const std::string& camera) {
             return GroundDisplacement{camera, dx, dy, dtheta, var_dx, var_dy, var_dtheta, confidence};
           }),
           arg("dx") = 0.0, arg("dy") = 0.0, arg("dtheta") = 0.0, arg("var_dx") = 0.0,
           arg("var_dy") = 0.0, arg("var_dtheta") = 0.0, arg("confidence") = 0.0, arg("camera") = "")
      .def_readonly("camera", &GroundDisplacement::camera)
      .def_readonly("dx", &GroundDisplacement::dx)
      .def_readonly("dy", &GroundDisplacement::dy)
      .def_readonly("dtheta", &GroundDisplacement::dtheta)
      .def_readonly("var_dx", &GroundDisplacement::var_dx)
      .def_readonly("var_dy", &GroundDisplacement::var_dy)
      .def_readonly("var_dtheta", &GroundDisplacement::var_dtheta)
      .def_readonly("confidence", &GroundDisplacement::confidence)
      .def("__repr__", [](const GroundDisplacement& g) {
        return "furrow.GroundDisplacement(dx=" + fmt(g.dx) + ", dy=" + fmt(g.dy) +
               ", dtheta=" + fmt(g.dtheta) + ", confidence=" + fmt(g.confidence) + ")";
      });
  add_entry<GroundDisplacement>();

  py::class_<MotionIncrement, std::shared_ptr<MotionIncrement>>(
      m, "MotionIncrement", "Odometry increment dD (m), dtheta (rad) with 2x2 covariance.")
      .def(py::init([](double d_distance, double d_theta, py::object covariance, double dt,
                       double confidence) {
             return MotionIncrement{d_distance, d_theta, matrix2(covariance), dt, confidence};
           }),
           arg("d_distance") = 0.0, arg("d_theta") = 0.0, arg("covariance") = py::none(),
           arg("dt") = 0.0, arg("confidence") = 0.0)
      .def_readonly("d_distance", &MotionIncrement::d_distance)
      .def_readonly("d_theta", &MotionIncrement::d_theta)
      .def_readonly("covariance", &MotionIncrement::covariance)
      .def_readonly("dt", &MotionIncrement::dt)
      .def_readonly("confidence", &MotionIncrement::confidence)
      .def("__repr__", [](const MotionIncrement& i) {
        return "furrow.MotionIncrement(d_distance=" + fmt(i.d_distance) + ", d_theta=" + fmt(i.d_theta) + ")";
      });
  add_entry<MotionIncrement>();

  py::class_<TagObservation, std::shared_ptr<TagObservation>>(m, "TagObservation",
                                                              "The tag (red ball) seen by the station.")
      .def(py::init([](bool found, double confidence, std::pair<double, double> left_px,
                       std::pair<double, double> right_px, double disparity, double match_score,
                       double pan_angle) {
             TagObservation t;
             t.found = found;
             t.confidence = confidence;
             t.left_px = cv::Point2d(left_px.first, left_px.second);
             t.right_px = cv::Point2d(right_px.first, right_px.second);
             t.disparity = disparity;
             t.match_score = match_score;
             t.pan_angle = pan_angle;
             return t;
           }),
           arg("found") = false, arg("confidence") = 0.0,
           arg("left_px") = std::pair<double, double>(0, 0),
           arg("right_px") = std::pair<double, double>(0, 0), arg("disparity") = 0.0,
           arg("match_score") = 0.0, arg("pan_angle") = 0.0)
      .def_readonly("found", &TagObservation::found)
      .def_readonly("confidence", &TagObservation::confidence)
      .def_property_readonly("left_px", [](const TagObservation& t) { return py::make_tuple(t.left_px.x, t.left_px.y); })
      .def_property_readonly("right_px", [](const TagObservation& t) { return py::make_tuple(t.right_px.x, t.right_px.y); })
      .def_readonly("disparity", &TagObservation::disparity)
      .def_readonly("match_score", &TagObservation::match_score)
      .def_readonly("pan_angle", &TagObservation::pan_angle)
      .def("__repr__", [](const TagObservation& t) {
        return "furrow.TagObservation(found=" + std::string(t.found ? "True" : "False") +
               ", disparity=" + fmt(t.disparity) + ")";
      });
  add_entry<TagObservation>();

  py::class_<RangeBearing, std::shared_ptr<RangeBearing>>(
      m, "RangeBearing", "Range (m) and world bearing (rad) of the vehicle from the station, 2x2 R.")
      .def(py::init([](bool valid, double range, double bearing, py::object covariance,
                       double station_x, double station_y, double station_theta, double world_x,
                       double world_y) {
             return RangeBearing{valid,     range,         bearing, matrix2(covariance), station_x,
                                 station_y, station_theta, world_x, world_y};
           }),
           arg("valid") = true, arg("range") = 0.0, arg("bearing") = 0.0,
           arg("covariance") = py::none(), arg("station_x") = 0.0, arg("station_y") = 0.0,
           arg("station_theta") = 0.0, arg("world_x") = 0.0, arg("world_y") = 0.0)
      .def_readonly("valid", &RangeBearing::valid)
      .def_readonly("range", &RangeBearing::range)
      .def_readonly("bearing", &RangeBearing::bearing)
      .def_readonly("covariance", &RangeBearing::covariance)
      .def_readonly("station_x", &RangeBearing::station_x)
      .def_readonly("station_y", &RangeBearing::station_y)
      .def_readonly("station_theta", &RangeBearing::station_theta)
      .def_readonly("world_x", &RangeBearing::world_x)
      .def_readonly("world_y", &RangeBearing::world_y)
      .def("__repr__", [](const RangeBearing& r) {
        return "furrow.RangeBearing(valid=" + std::string(r.valid ? "True" : "False") +
               ", range=" + fmt(r.range) + ", bearing=" + fmt(r.bearing) + ")";
      });
  add_entry<RangeBearing>();

  py::class_<Pose2D, std::shared_ptr<Pose2D>>(m, "Pose2D",
                                              "Planar pose world_T_body with 3x3 covariance over (x, y, theta).")
      .def(py::init([](double x, double y, double theta, py::object covariance, bool degraded) {
             return Pose2D{x, y, theta, matrix3(covariance), degraded};
           }),
           arg("x") = 0.0, arg("y") = 0.0, arg("theta") = 0.0, arg("covariance") = py::none(),
           arg("degraded") = false)
      .def_readonly("x", &Pose2D::x)
      .def_readonly("y", &Pose2D::y)
      .def_readonly("theta", &Pose2D::theta)
      .def_readonly("covariance", &Pose2D::covariance)
      .def_readonly("degraded", &Pose2D::degraded)
      .def("__repr__", [](const Pose2D& p) {
        return "furrow.Pose2D(x=" + fmt(p.x) + ", y=" + fmt(p.y) + ", theta=" + fmt(p.theta) + ")";
      });
  add_entry<Pose2D>();

  py::class_<VehicleState, std::shared_ptr<VehicleState>>(m, "VehicleState", "Simulator state (ground truth).")
      .def(py::init([](double x, double y, double theta, double v_forward, double v_lateral,
                       double yaw_rate, double wl, double wr, double engine) {
             return VehicleState{x, y, theta, v_forward, v_lateral, yaw_rate, wl, wr, engine};
           }),
           arg("x") = 0.0, arg("y") = 0.0, arg("theta") = 0.0, arg("v_forward") = 0.0,
           arg("v_lateral") = 0.0, arg("yaw_rate") = 0.0, arg("wheel_speed_left") = 0.0,
           arg("wheel_speed_right") = 0.0, arg("engine_speed") = 0.0)
      .def_readonly("x", &VehicleState::x)
      .def_readonly("y", &VehicleState::y)
      .def_readonly("theta", &VehicleState::theta)
      .def_readonly("v_forward", &VehicleState::v_forward)
      .def_readonly("v_lateral", &VehicleState::v_lateral)
      .def_readonly("yaw_rate", &VehicleState::yaw_rate)
      .def_readonly("wheel_speed_left", &VehicleState::wheel_speed_left)
      .def_readonly("wheel_speed_right", &VehicleState::wheel_speed_right)
      .def_readonly("engine_speed", &VehicleState::engine_speed);
  add_entry<VehicleState>();

  py::class_<ServoCommand, std::shared_ptr<ServoCommand>>(m, "ServoCommand", "Pan servo command (rad).")
      .def(py::init([](double pan, double applied) { return ServoCommand{pan, applied}; }),
           arg("pan_angle") = 0.0, arg("applied_pan_angle") = 0.0)
      .def_readonly("pan_angle", &ServoCommand::pan_angle)
      .def_readonly("applied_pan_angle", &ServoCommand::applied_pan_angle);
  add_entry<ServoCommand>();

  py::class_<ActuatorCommand, std::shared_ptr<ActuatorCommand>>(
      m, "ActuatorCommand", "Clutches, brake, throttle (0..1) and gear of the power tiller.")
      .def(py::init([](double l, double r, double main, double brake, double throttle, int gear) {
             ActuatorCommand c;
             c.left_clutch = l;
             c.right_clutch = r;
             c.main_clutch = main;
             c.brake = brake;
             c.throttle = throttle;
             c.gear = gear;
             return c;
           }),
           arg("left_clutch") = 1.0, arg("right_clutch") = 1.0, arg("main_clutch") = 0.0,
           arg("brake") = 1.0, arg("throttle") = 0.0, arg("gear") = 0)
      .def_static("safe", [] { return ActuatorCommand::safe(); })
      .def_readonly("left_clutch", &ActuatorCommand::left_clutch)
      .def_readonly("right_clutch", &ActuatorCommand::right_clutch)
      .def_readonly("main_clutch", &ActuatorCommand::main_clutch)
      .def_readonly("brake", &ActuatorCommand::brake)
      .def_readonly("throttle", &ActuatorCommand::throttle)
      .def_readonly("gear", &ActuatorCommand::gear);
  add_entry<ActuatorCommand>();

  py::class_<Diagnostics, std::shared_ptr<Diagnostics>>(
      m, "Diagnostics", "Free-form diagnostics: level 'ok' | 'warn' | 'error', a message, numbers.")
      .def(py::init([](const std::string& source, const std::string& level,
                       const std::string& message, std::map<std::string, double> values) {
             Diagnostics d;
             d.source = source;
             if (level == "ok") d.level = Diagnostics::Level::kOk;
             else if (level == "warn") d.level = Diagnostics::Level::kWarn;
             else if (level == "error") d.level = Diagnostics::Level::kError;
             else throw std::invalid_argument("Diagnostics level must be 'ok', 'warn' or 'error', not '" + level + "'");
             d.message = message;
             d.values = std::move(values);
             return d;
           }),
           arg("source") = "", arg("level") = "ok", arg("message") = "",
           arg("values") = std::map<std::string, double>{})
      .def_readonly("source", &Diagnostics::source)
      .def_property_readonly("level", [](const Diagnostics& d) { return level_name(d.level); })
      .def_readonly("message", &Diagnostics::message)
      .def_property_readonly("values", [](const Diagnostics& d) { return d.values; })
      .def("__repr__", [](const Diagnostics& d) {
        return "furrow.Diagnostics(source='" + d.source + "', level='" + level_name(d.level) +
               "', message='" + d.message + "')";
      });
  add_entry<Diagnostics>();

  py::class_<Scalar, std::shared_ptr<Scalar>>(m, "Scalar", "A plain number.")
      .def(py::init([](double v) { return Scalar{v}; }), arg("value") = 0.0)
      .def_readonly("value", &Scalar::value)
      .def("__float__", [](const Scalar& s) { return s.value; })
      .def("__repr__", [](const Scalar& s) { return "furrow.Scalar(" + fmt(s.value) + ")"; });
  add_entry<Scalar>();

  m.attr("MESSAGE_TYPES") = message_type_names();
}

}  // namespace furrow::pymod
