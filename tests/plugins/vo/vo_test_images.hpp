// SPDX-License-Identifier: Apache-2.0
#pragma once
// Shared helpers for the VO tests: real textures from ../shared/data and known warps of them.
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "test_data.hpp"

namespace furrow::vo::test {

inline cv::Mat load_texture(const std::string& name) {
  return cv::imread((::furrow::test::shared_data_dir() / "textures" / name).string(),
                    cv::IMREAD_GRAYSCALE);
}

// The texture with its content moved by (dx, dy) pixels (bicubic), then the same crop as `crop`.
inline cv::Mat shifted_crop(const cv::Mat& texture, double dx, double dy, const cv::Rect& crop) {
  const cv::Matx23d m(1, 0, dx, 0, 1, dy);
  cv::Mat moved;
  cv::warpAffine(texture, moved, m, texture.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  return moved(crop).clone();
}

// Content rotated by `angle` (rad, counter-clockwise in x-right/y-down pixel coordinates, i.e. the
// matrix [[c, -s], [s, c]]) about `centre` (texture pixels), then cropped.
inline cv::Mat rotated_crop(const cv::Mat& texture, double angle, cv::Point2d centre,
                            const cv::Rect& crop) {
  const double c = std::cos(angle), s = std::sin(angle);
  const cv::Matx23d m(c, -s, centre.x - c * centre.x + s * centre.y,  //
                      s, c, centre.y - s * centre.x - c * centre.y);
  cv::Mat moved;
  cv::warpAffine(texture, moved, m, texture.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT_101);
  return moved(crop).clone();
}

inline cv::Mat with_noise(const cv::Mat& img, double sigma, std::uint64_t seed) {
  cv::Mat noise(img.size(), CV_32F);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, sigma);
  cv::Mat f, out;
  img.convertTo(f, CV_32F);
  f += noise;
  f.convertTo(out, CV_8U);  // saturates
  return out;
}

}  // namespace furrow::vo::test
