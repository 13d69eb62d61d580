// SPDX-License-Identifier: Apache-2.0
// Synthetic sensors: projection, calibration files, rendered motion checked by an independent
// brute-force correlation search, stereo disparity (eq. 5.12), determinism, texture properties.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "sim/render/camera_model.hpp"
#include "sim/render/ground_texture.hpp"
#include "sim/render/renderer.hpp"
#include "sim/render/stereo_station.hpp"
#include "sim/render/terrain.hpp"
#include "test_data.hpp"

namespace furrow::sim {
namespace {

std::shared_ptr<const GroundTexture> soil() {
  static const auto texture = std::make_shared<const ProceduralGroundTexture>();
  return texture;
}

// Integer NCC search of a centred patch of `a` over `b`, refined by a parabola per axis.
// Returns the shift s such that b(p + s) ~ a(p).
Eigen::Vector2d ncc_shift(const cv::Mat& a, const cv::Mat& b, int patch, int search) {
  cv::Mat fa, fb;
  a.convertTo(fa, CV_64F);
  b.convertTo(fb, CV_64F);
  const int x0 = a.cols / 2 - patch / 2, y0 = a.rows / 2 - patch / 2;
  const cv::Mat t = fa(cv::Rect(x0, y0, patch, patch));
  cv::Scalar tm, ts;
  cv::meanStdDev(t, tm, ts);
  const int n = 2 * search + 1;
  cv::Mat score(n, n, CV_64F, cv::Scalar(-2));
  for (int dy = -search; dy <= search; ++dy) {
    for (int dx = -search; dx <= search; ++dx) {
      const cv::Mat w = fb(cv::Rect(x0 + dx, y0 + dy, patch, patch));
      cv::Scalar wm, ws;
      cv::meanStdDev(w, wm, ws);
      const double cross = (t - tm[0]).dot(w - wm[0]) / (patch * patch);
      score.at<double>(dy + search, dx + search) = cross / (ts[0] * ws[0] + 1e-12);
    }
  }
  cv::Point best;
  cv::minMaxLoc(score, nullptr, nullptr, nullptr, &best);
  auto parabola = [](double l, double c, double r) {
    const double den = l - 2 * c + r;
    return std::abs(den) < 1e-12 ? 0.0 : 0.5 * (l - r) / den;
  };
  double sx = best.x - search, sy = best.y - search;
  if (best.x > 0 && best.x < n - 1)
    sx += parabola(score.at<double>(best.y, best.x - 1), score.at<double>(best.y, best.x),
                   score.at<double>(best.y, best.x + 1));
  if (best.y > 0 && best.y < n - 1)
    sy += parabola(score.at<double>(best.y - 1, best.x), score.at<double>(best.y, best.x),
                   score.at<double>(best.y + 1, best.x));
  return {sx, sy};
}

// Renders two frames a known ground translation apart and checks the brute-force NCC shift
// against the shift the camera model predicts at the image centre.
void check_translation(std::shared_ptr<const GroundTexture> texture) {
  RealismParams realism;
  realism.shadow_strength = 0;  // the vehicle's shadow moves with the camera and would pin NCC at 0
  GroundCameraRenderer renderer(tractor_downward_setup(), texture, realism, 3);
  FrameState f1;
  f1.index = 10;
  f1.time_s = 1.0;
  f1.world_T_body = world_T_body_from_planar(7.3, 4.1, 0.35);
  FrameState f2 = f1;
  f2.index = 11;
  f2.time_s = 1.0 + 1.0 / 30;
  // 23.4 mm forward, 6.3 mm left in the body frame.
  f2.world_T_body = f1.world_T_body * world_T_body_from_planar(0.0234, 0.0063, 0.0);
  const cv::Mat a = renderer.render(f1), b = renderer.render(f2);
  const Eigen::Vector2d centre(319.5, 239.5);
  const auto ground = pixel_to_ground(renderer.camera(), renderer.world_T_camera(f1), centre);
  ASSERT_TRUE(ground);
  const auto moved = ground_to_pixel(renderer.camera(), renderer.world_T_camera(f2), *ground);
  ASSERT_TRUE(moved);
  const Eigen::Vector2d expected = *moved - centre;
  const Eigen::Vector2d measured = ncc_shift(a, b, 128, 36);
  EXPECT_NEAR(measured.x(), expected.x(), 0.3) << "expected " << expected.transpose();
  EXPECT_NEAR(measured.y(), expected.y(), 0.3) << "expected " << expected.transpose();
  EXPECT_GT(expected.norm(), 20.0);  // the motion is large enough to be a real test
}

TEST(SimRenderCamera, PixelGroundPixelRoundTripWithDistortion) {
  VibrationGenerator vibration({}, 5);
  for (const CameraSetup& setup : {tractor_downward_setup(), rover_downward_setup(), forward_tilted_setup()}) {
    const CameraModel& cam = setup.camera;
    for (int k = 0; k < 5; ++k) {
      const Eigen::Isometry3d world_T_camera =
          perturbed(world_T_body_from_planar(3.0 + k, 2.0 * k, 0.7 * k), vibration.at(0.13 * k)) *
          setup.body_T_camera;
      int checked = 0;
      for (double v = 0; v < cam.height(); v += 23.7) {
        for (double u = 0; u < cam.width(); u += 31.3) {
          const auto g = pixel_to_ground(cam, world_T_camera, {u, v});
          if (!g) continue;  // above the horizon
          const auto p = ground_to_pixel(cam, world_T_camera, *g);
          ASSERT_TRUE(p);
          EXPECT_NEAR(p->x(), u, 0.01);
          EXPECT_NEAR(p->y(), v, 0.01);
          ++checked;
        }
      }
      EXPECT_GT(checked, 100);
    }
  }
}

TEST(SimRenderCamera, DownwardCameraScaleAndTilt) {
  // Straight down at h: one pixel covers h / f on the ground (thesis 4.3.1 calibration factors).
  const CameraSetup rover = rover_downward_setup(320, 240);
  const Eigen::Isometry3d w_T_c = rover.body_T_camera;
  const auto a = pixel_to_ground(rover.camera, w_T_c, {159.5, 119.5});
  const auto b = pixel_to_ground(rover.camera, w_T_c, {160.5, 120.5});
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(std::abs(b->y() - a->y()) * 100, 0.072, 0.002);  // cm per px across the image
  EXPECT_NEAR(std::abs(b->x() - a->x()) * 100, 0.071, 0.002);  // cm per px along it
  // Eq. 4.7: the principal ray of the forward camera meets the ground D ahead.
  const CameraSetup fwd = forward_tilted_setup();
  const auto c = pixel_to_ground(fwd.camera, fwd.body_T_camera, {fwd.camera.cx(), fwd.camera.cy()});
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->x(), 0.9 + 3.0, 1e-9);
  EXPECT_NEAR(c->y(), 0.0, 1e-9);
}

TEST(SimRenderCamera, YamlRoundTrip) {
  const auto dir = std::filesystem::temp_directory_path() / "furrow_test_sim_render";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "camera.yaml").string();
  const CameraModel cam = tractor_downward_setup().camera;
  std::string error;
  ASSERT_TRUE(save_camera_yaml(cam, path, &error)) << error;
  const auto loaded = load_camera_yaml(path, &error);
  ASSERT_TRUE(loaded) << error;
  EXPECT_TRUE(*loaded == cam);
  // Written with the keys the undistort node and OpenCV's calibration sample use.
  cv::FileStorage fs(path, cv::FileStorage::READ);
  EXPECT_EQ(static_cast<int>(fs["image_width"]), 640);
  cv::Mat k;
  fs["camera_matrix"] >> k;
  EXPECT_DOUBLE_EQ(k.at<double>(0, 0), 600.0);
  // Errors name the file and the problem.
  const std::string bad = (dir / "bad.yaml").string();
  {
    cv::FileStorage out(bad, cv::FileStorage::WRITE);
    out << "image_width" << 640;
  }
  EXPECT_FALSE(load_camera_yaml(bad, &error));
  EXPECT_NE(error.find("bad.yaml"), std::string::npos);
  EXPECT_NE(error.find("camera_matrix"), std::string::npos);
  EXPECT_FALSE(load_camera_yaml((dir / "missing.yaml").string(), &error));
}

TEST(SimRenderImage, KnownTranslationOnProceduralSoil) { check_translation(soil()); }

TEST(SimRenderImage, KnownTranslationOnRealGrassPhoto) {
  FURROW_REQUIRE_SHARED_DATA("textures/grass.png");
  std::string error;
  auto texture = ImageGroundTexture::load(
      (furrow::test::shared_data_dir() / "textures/grass.png").string(), {}, &error);
  ASSERT_TRUE(texture) << error;
  check_translation(std::shared_ptr<const GroundTexture>(std::move(texture)));
}

TEST(SimRenderImage, BitIdenticalForSameSeedAndFrame) {
  FrameState f;
  f.index = 42;
  f.time_s = 3.2;
  f.world_T_body = world_T_body_from_planar(12.0, 3.0, -1.1);
  f.forward_speed_m_s = 0.8;
  f.perturbation = VibrationGenerator({}, 9).at(f.time_s);
  // Two independent textures and renderers built from the same seeds.
  GroundCameraRenderer r1(tractor_downward_setup(), std::make_shared<ProceduralGroundTexture>(), {}, 5);
  GroundCameraRenderer r2(tractor_downward_setup(), std::make_shared<ProceduralGroundTexture>(), {}, 5);
  const cv::Mat a = r1.render(f), b = r2.render(f);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  FrameState g = f;
  g.index = 43;  // only the sensor noise changes
  const cv::Mat c = r1.render(g);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1) / a.total(), 0.3);
  EXPECT_LT(cv::norm(a, c, cv::NORM_L1) / a.total(), 10.0);
}

// The AVX2 kernels (picked at run time) and the portable scalar ones must give the same bytes,
// so a frame does not depend on the machine: rigid and vibrating downward cameras, blur along
// either axis and diagonal, a tilted camera with sky, and sizes that are not multiples of the
// kernels' block widths.
TEST(SimRenderImage, VectorAndScalarKernelsGiveTheSameBytes) {
  if (!detail::simd_enabled()) GTEST_SKIP() << "no AVX2 on this CPU: only the scalar path exists";
  ProceduralTextureParams grass_params;
  grass_params.surface = SurfaceKind::kCutGrass;
  const auto grass = std::make_shared<const ProceduralGroundTexture>(grass_params);
  struct Case {
    const char* name;
    CameraSetup setup;
    std::shared_ptr<const GroundTexture> texture;
    bool vibrate;
    double forward, lateral, yaw;
  };
  const std::vector<Case> cases = {
      {"rigid", tractor_downward_setup(), soil(), false, 1.0, 0.0, 0.0},
      {"still", tractor_downward_setup(), soil(), false, 0.0, 0.0, 0.0},
      {"diagonal blur", tractor_downward_setup(), soil(), false, 0.7, 1.3, 0.4},
      {"sideways blur", tractor_downward_setup(), soil(), false, 0.1, 2.5, 0.0},
      {"vibrating", tractor_downward_setup(), soil(), true, 1.0, 0.0, 0.1},
      {"cut grass", tractor_downward_setup(), grass, false, 1.0, 0.0, 0.0},
      {"tilted", forward_tilted_setup(), soil(), true, 1.0, 0.0, 0.0},
      {"odd size", rover_downward_setup(301, 203), soil(), false, 0.4, 0.3, 0.2},
      {"small odd size", rover_downward_setup(157, 97), grass, true, 0.6, 0.0, 0.5},
  };
  const VibrationGenerator vibration({}, 3);
  for (const Case& c : cases) {
    GroundCameraRenderer renderer(c.setup, c.texture, {}, 7);
    FrameState f;
    f.index = 17;
    f.time_s = 1.7;
    f.world_T_body = world_T_body_from_planar(3.9, 4.3, 1.3);
    f.forward_speed_m_s = c.forward;
    f.lateral_speed_m_s = c.lateral;
    f.yaw_rate_rad_s = c.yaw;
    if (c.vibrate) f.perturbation = vibration.at(f.time_s);
    const cv::Mat vector = renderer.render(f);
    detail::set_simd_enabled(false);
    const cv::Mat scalar = renderer.render(f);
    detail::set_simd_enabled(true);
    ASSERT_EQ(vector.size(), scalar.size()) << c.name;
    EXPECT_EQ(cv::norm(vector, scalar, cv::NORM_INF), 0.0) << c.name;
  }
}

// Largest normalized autocorrelation away from the zero-shift peak (|shift| > 24 px).
double secondary_autocorrelation_peak(const cv::Mat& image) {
  cv::Mat f;
  image.convertTo(f, CV_32F);
  f -= cv::mean(f)[0];
  cv::Mat padded = cv::Mat::zeros(2 * f.rows, 2 * f.cols, CV_32F);  // linear, not circular
  f.copyTo(padded(cv::Rect(0, 0, f.cols, f.rows)));
  cv::Mat spectrum, power, ac;
  cv::dft(padded, spectrum, cv::DFT_COMPLEX_OUTPUT);
  cv::mulSpectrums(spectrum, spectrum, power, 0, true);
  cv::idft(power, ac, cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
  const float zero = ac.at<float>(0, 0);
  double best = 0;
  for (int y = 0; y < ac.rows; ++y) {
    for (int x = 0; x < ac.cols; ++x) {
      const int dy = y < ac.rows / 2 ? y : y - ac.rows, dx = x < ac.cols / 2 ? x : x - ac.cols;
      if (std::abs(dx) >= f.cols / 2 || std::abs(dy) >= f.rows / 2) continue;  // too little overlap
      if (dx * dx + dy * dy < 24 * 24) continue;
      // Normalize by the overlap so a shifted repeat scores 1.
      const double overlap = double(f.cols - std::abs(dx)) * (f.rows - std::abs(dy)) / f.total();
      best = std::max(best, ac.at<float>(y, x) / (zero * overlap));
    }
  }
  return best;
}

TEST(SimRenderImage, ProceduralTextureShowsNoPeriod) {
  RealismParams realism;
  realism.shadow_strength = 0;
  realism.vignetting = 0;
  GroundCameraRenderer renderer(tractor_downward_setup(), soil(), realism);
  double worst = 0;
  for (int k = 0; k < 3; ++k) {
    FrameState f;
    f.index = k;
    f.world_T_body = world_T_body_from_planar(1.0 + 6.1 * k, 17.0 - 5.3 * k, 0.9 * k);
    worst = std::max(worst, secondary_autocorrelation_peak(renderer.render(f)));
  }
  EXPECT_LT(worst, 0.35);
  // The measure does see a period: the same frame made periodic scores high.
  FrameState f;
  const cv::Mat frame = renderer.render(f);
  cv::Mat periodic;
  cv::repeat(frame(cv::Rect(0, 0, 160, 120)), 3, 4, periodic);
  EXPECT_GT(secondary_autocorrelation_peak(periodic), 0.8);
}

double gradient_energy(const cv::Mat& image) {
  cv::Mat gx, gy;
  cv::Sobel(image, gx, CV_32F, 1, 0);
  cv::Sobel(image, gy, CV_32F, 0, 1);
  return cv::mean(gx.mul(gx) + gy.mul(gy))[0];
}

TEST(SimRenderImage, CutGrassHasMuchLessTexture) {
  ProceduralTextureParams grass;
  grass.surface = SurfaceKind::kCutGrass;
  RealismParams realism;
  realism.shadow_strength = 0;
  GroundCameraRenderer soil_renderer(tractor_downward_setup(), soil(), realism);
  GroundCameraRenderer grass_renderer(tractor_downward_setup(),
                                      std::make_shared<ProceduralGroundTexture>(grass), realism);
  FrameState f;
  f.world_T_body = world_T_body_from_planar(9.0, 9.0, 0.2);
  const double e_soil = gradient_energy(soil_renderer.render(f));
  const double e_grass = gradient_energy(grass_renderer.render(f));
  EXPECT_LT(e_grass, 0.2 * e_soil) << "soil " << e_soil << ", grass " << e_grass;
}

TEST(SimRenderImage, RealismEffectsChangeTheImage) {
  FrameState f;
  f.world_T_body = world_T_body_from_planar(4.0, 4.0, 0.0);
  RealismParams clean;
  clean.read_noise_dn = 0;
  clean.conversion_gain_e_per_dn = 1e12;
  clean.shadow_strength = 0;
  clean.vignetting = 0;
  GroundCameraRenderer plain(tractor_downward_setup(), soil(), clean);
  const cv::Mat base = plain.render(f);
  // Motion blur: a fast frame loses high-frequency energy.
  FrameState fast = f;
  fast.forward_speed_m_s = 2.0;  // 8 mm in 4 ms = 8 px
  EXPECT_NEAR(plain.blur_vector(fast).norm(), 8.0, 0.5);
  EXPECT_LT(gradient_energy(plain.render(fast)), 0.6 * gradient_energy(base));
  // The vehicle's shadow darkens part of the frame.
  RealismParams shadowed = clean;
  shadowed.shadow_strength = 1.0;
  GroundCameraRenderer with_shadow(tractor_downward_setup(), soil(), shadowed);
  const cv::Mat s = with_shadow.render(f);
  cv::Mat darker = s < base * 0.7;
  const double share = cv::countNonZero(darker) / double(s.total());
  EXPECT_GT(share, 0.05);
  EXPECT_LT(share, 0.95);
  // Vibration moves the view.
  FrameState shaken = f;
  shaken.perturbation = {0.01, 0.01, 0.01};
  EXPECT_GT(cv::norm(plain.render(shaken), base, cv::NORM_L1) / base.total(), 2.0);
}

TEST(SimRenderVibration, DeterministicWithRequestedSpread) {
  VibrationParams params;
  const VibrationGenerator a(params, 11), b(params, 11);
  double sum2 = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double t = i * 0.013;
    EXPECT_EQ(a.at(t).pitch_rad, b.at(t).pitch_rad);
    sum2 += a.at(t).pitch_rad * a.at(t).pitch_rad;
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), params.pitch_std_rad, 0.3 * params.pitch_std_rad);
}

// Centroid of clearly red pixels (the ball's colour, not the orange/rust/pink clutter).
std::optional<Eigen::Vector2d> red_centroid(const cv::Mat& bgr, int* count) {
  double sx = 0, sy = 0;
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      if (p[2] > 70 && p[2] > 3 * p[1] && p[2] > 3 * p[0]) {
        sx += x;
        sy += y;
        ++n;
      }
    }
  }
  *count = n;
  if (n == 0) return std::nullopt;
  return Eigen::Vector2d(sx / n, sy / n);
}

TEST(SimRenderStereo, BallDisparityMatchesEq512) {
  const StereoStation station;
  for (const double range : {4.0, 8.0, 13.0}) {
    StationFrame f;
    f.index = static_cast<int>(range);
    f.time_s = range;
    const double bearing = 0.8;  // from world +x
    f.world_T_body = world_T_body_from_planar(range * std::cos(bearing), range * std::sin(bearing), 2.0);
    const Eigen::Vector3d ball = station.ball_world(f.world_T_body);
    f.pan_rad = std::atan2(ball.y(), ball.x()) - M_PI / 2 + 0.05;  // ball near, not at, the centre
    const StereoImages pair = station.render(f);
    int nl = 0, nr = 0;
    const auto cl = red_centroid(pair.left, &nl), cr = red_centroid(pair.right, &nr);
    ASSERT_TRUE(cl && cr) << "range " << range;
    const double d_expected = station.predicted_disparity(ball, f.pan_rad);
    const double z = (station.world_T_rig(f.pan_rad).inverse() * ball).z();
    EXPECT_NEAR(d_expected, station.camera().fx() * 0.40 / z, 1e-9);
    EXPECT_NEAR(cl->x() - cr->x(), d_expected, 0.5) << "range " << range << ", " << nl << " px";
    EXPECT_NEAR(cl->y(), cr->y(), 0.5);  // rectified: same scan line (eq. 5.8)
    const auto pl = station.project_left(ball, f.pan_rad);
    ASSERT_TRUE(pl);
    // The colour centroid leans to the sunlit side (shading), by the same amount in both images,
    // so it cancels in the disparity; it stays within half the ball's image radius of the centre.
    const double radius_px = station.camera().fx() * station.ball().radius_m / z;
    EXPECT_NEAR(cl->x(), pl->x(), 0.5 * radius_px);
    EXPECT_NEAR(cl->y(), pl->y(), 0.5 * radius_px);
  }
}

TEST(SimRenderStereo, ClutterIsRedDishButNotTheBall) {
  const StereoStation station;
  StationFrame f;
  f.world_T_body = world_T_body_from_planar(6.0, 7.0, 0.4);
  f.pan_rad = -0.75;
  const StereoImages pair = station.render(f);
  // Pixels a loose "reddish" filter accepts (hue within 30 deg of red, some saturation) far
  // outnumber the ball: a detector must do better than a loose threshold.
  cv::Mat hsv;
  cv::cvtColor(pair.left, hsv, cv::COLOR_BGR2HSV);
  cv::Mat loose1, loose2;
  cv::inRange(hsv, cv::Scalar(0, 60, 50), cv::Scalar(15, 255, 255), loose1);
  cv::inRange(hsv, cv::Scalar(165, 60, 50), cv::Scalar(180, 255, 255), loose2);
  int ball_px = 0;
  ASSERT_TRUE(red_centroid(pair.left, &ball_px));
  EXPECT_GT(cv::countNonZero(loose1 | loose2), 3 * ball_px);
  // Determinism of the station too.
  const StereoImages again = station.render(f);
  EXPECT_EQ(cv::norm(pair.left, again.left, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(pair.right, again.right, cv::NORM_INF), 0.0);
}


// Rolling shutter (RealismParams::readout_time_s): each row sees the ground where the vehicle was
// when that row was read. Driving forward (the ground moving down the image) the top rows are
// read earlier, so against a global-shutter frame of the centre row's time the top band is
// shifted up and the bottom band down by speed x readout / 2 on the ground.
TEST(SimRenderImage, RollingShutterShiftsEachRowByItsReadTime) {
  RealismParams gs;
  gs.shadow_strength = 0;
  gs.exposure_time_s = 0;
  RealismParams rs = gs;
  rs.readout_time_s = 0.030;
  GroundCameraRenderer global(tractor_downward_setup(), soil(), gs, 3);
  GroundCameraRenderer rolling(tractor_downward_setup(), soil(), rs, 3);
  FrameState f;
  f.index = 4;
  f.time_s = 2.0;
  f.world_T_body = world_T_body_from_planar(5.0, 5.0, 0.2);
  f.forward_speed_m_s = 1.3;
  const cv::Mat a = global.render(f), b = rolling.render(f);
  // 1.3 m/s x 15 ms = 19.5 mm = 19.5 px at 1 mm per pixel (image top = forward, so a point seen
  // earlier lies further up).
  const double expect = 1.3 * 0.015 / 0.001;
  auto band_shift = [&](int y0) {
    const cv::Rect r(0, y0, 640, 160);
    return ncc_shift(a(r).clone(), b(r).clone(), 64, 30);
  };
  // Band centres at rows 80, 240 and 400: read 159.5 / 240 x 15 ms before, 0.5 / 240 x 15 ms
  // after and 160.5 / 240 x 15 ms after the centre row.
  const Eigen::Vector2d top = band_shift(0), bottom = band_shift(320);
  EXPECT_NEAR(top.y(), -expect * (159.5 / 240), 1.5) << top.transpose();
  EXPECT_NEAR(bottom.y(), expect * (160.5 / 240), 1.5) << bottom.transpose();
  EXPECT_NEAR(top.x(), 0.0, 1.0);
  // The centre row is the frame time: no shift there.
  const Eigen::Vector2d mid = band_shift(160);
  EXPECT_NEAR(mid.y(), 0.0, 1.0) << mid.transpose();
}

// Parallax of the relief: the ground raised by h under a camera at height H is seen magnified
// by H / (H - h) about the foot of the camera, so points off the image centre move outwards.
TEST(SimRenderImage, TerrainReliefMagnifiesNearerGround) {
  RealismParams p;
  p.shadow_strength = 0;
  p.exposure_time_s = 0;
  GroundCameraRenderer flat(tractor_downward_setup(), soil(), p, 3);
  GroundCameraRenderer raised(tractor_downward_setup(), soil(), p, 3);
  TerrainParams tp;
  tp.ridge_amplitude_m = 0.05;
  tp.ridge_spacing_m = 1000.0;  // a crest 5 cm high, flat over the camera's view
  raised.set_terrain(std::make_shared<Terrain>(tp));
  FrameState f;
  f.index = 2;
  f.world_T_body = world_T_body_from_planar(4.25, 0.0, 0.0);  // camera at x = 5, y = 0: the crest
  const cv::Mat a = flat.render(f), b = raised.render(f);
  const double zoom = 0.60 / (0.60 - 0.05);
  // A patch 160 px right of the centre moves out by 160 (zoom - 1) = 14.5 px.
  const cv::Rect r(319 + 160 - 60, 239 - 60, 120, 120);
  const Eigen::Vector2d s = ncc_shift(a(r).clone(), b(r).clone(), 48, 24);
  EXPECT_NEAR(s.x(), 160 * (zoom - 1), 1.5) << s.transpose();
  EXPECT_NEAR(s.y(), 0.0, 1.0) << s.transpose();
  const cv::Rect c(319 - 60, 239 - 60, 120, 120);
  const Eigen::Vector2d sc = ncc_shift(a(c).clone(), b(c).clone(), 48, 24);
  EXPECT_NEAR(sc.norm(), 0.0, 1.0) << sc.transpose();
}

// Lens dust darkens fixed spots of the image, the same in every frame.
TEST(SimRenderImage, LensDustIsFixedInTheImage) {
  RealismParams p;
  p.shadow_strength = 0;
  p.lens_dust_spots = 6;
  p.lens_dust_opacity = 0.5;
  RealismParams clean = p;
  clean.lens_dust_spots = 0;
  GroundCameraRenderer dusty(tractor_downward_setup(), soil(), p, 8), plain(tractor_downward_setup(), soil(), clean, 8);
  cv::Mat ratio_sum(480, 640, CV_64F, cv::Scalar(0));
  for (int k = 0; k < 2; ++k) {
    FrameState f;
    f.index = k;
    f.time_s = k;
    f.world_T_body = world_T_body_from_planar(3.0 + 0.7 * k, 2.0, 0.1);
    cv::Mat a, b;
    dusty.render(f).convertTo(a, CV_64F);
    plain.render(f).convertTo(b, CV_64F);
    cv::Mat ra, rb;
    cv::blur(a, ra, cv::Size(31, 31));
    cv::blur(b, rb, cv::Size(31, 31));
    cv::Mat ratio = ra / (rb + 1.0);
    double lo = 0;
    cv::Point where;
    cv::minMaxLoc(ratio, &lo, nullptr, &where);
    EXPECT_LT(lo, 0.85) << "frame " << k;
    ratio_sum += ratio;
  }
  double lo = 0;
  cv::minMaxLoc(ratio_sum / 2, &lo);
  EXPECT_LT(lo, 0.85);  // the darkest spot is where it was in both frames
}

// Unsynchronised cameras: the right camera exposed 33 ms after the left while the tractor
// crosses the view at 1.3 m/s; the ball moves f x 4.3 cm / Z in the right image only, and the
// measured disparity is off by that much.
TEST(SimRenderStereo, UnsynchronisedExposureShiftsTheDisparity) {
  const StereoStation station;
  StationFrame f;
  f.index = 3;
  f.time_s = 5.0;
  const double range = 8.0, bearing = 0.8;
  f.world_T_body = world_T_body_from_planar(range * std::cos(bearing), range * std::sin(bearing), bearing + M_PI / 2);
  const Eigen::Vector3d ball = station.ball_world(f.world_T_body);
  f.pan_rad = std::atan2(ball.y(), ball.x()) - M_PI / 2;
  const StereoImages sync = station.render(f);
  StationFrame u = f;
  const Eigen::Isometry3d body0 = f.world_T_body;
  u.left_time_s = 5.0;
  u.right_time_s = 5.0 + 1.0 / 30;
  u.state_at = [&](double t, double* pan, Eigen::Isometry3d* body) {
    *pan = f.pan_rad;
    *body = body0 * world_T_body_from_planar(1.3 * (t - 5.0), 0, 0);  // forward = across the view
  };
  const StereoImages unsync = station.render(u);
  int n = 0;
  const auto l0 = red_centroid(sync.left, &n), r0 = red_centroid(sync.right, &n);
  const auto l1 = red_centroid(unsync.left, &n), r1 = red_centroid(unsync.right, &n);
  ASSERT_TRUE(l0 && r0 && l1 && r1);
  EXPECT_NEAR(l1->x(), l0->x(), 0.3);  // the left camera saw the same moment
  const double z = (station.world_T_rig(f.pan_rad).inverse() * ball).z();
  const double shift = station.camera().fx() * 1.3 / 30 / z;  // 3.8 px
  EXPECT_NEAR(std::abs((l1->x() - r1->x()) - (l0->x() - r0->x())), shift, 0.5);
}

// The rig as built: the right camera turned by 5 mrad about the vertical moves the ball by
// f x 5 mrad = 3.5 px in the right image only (a disparity offset the range law has to absorb).
TEST(SimRenderStereo, BuiltCameraTurnedOnThePlatformShiftsItsImage) {
  StationParams p;
  StationCameraBuild right;
  right.yaw_rad = 0.005;
  p.right_build = right;
  const StereoStation built(p);
  const StereoStation ideal;
  EXPECT_FALSE(built.ideal());
  EXPECT_TRUE(ideal.ideal());
  StationFrame f;
  f.index = 1;
  f.world_T_body = world_T_body_from_planar(5.0, 6.0, 0.3);
  const Eigen::Vector3d ball = ideal.ball_world(f.world_T_body);
  f.pan_rad = std::atan2(ball.y(), ball.x()) - M_PI / 2;
  const StereoImages a = ideal.render(f), b = built.render(f);
  int n = 0;
  const auto la = red_centroid(a.left, &n), ra = red_centroid(a.right, &n);
  const auto lb = red_centroid(b.left, &n), rb = red_centroid(b.right, &n);
  ASSERT_TRUE(la && ra && lb && rb);
  EXPECT_NEAR(lb->x(), la->x(), 0.05);
  EXPECT_NEAR(std::abs(rb->x() - ra->x()), 700 * 0.005, 0.3);
  EXPECT_NEAR(rb->y(), ra->y(), 0.3);
}

}  // namespace
}  // namespace furrow::sim
