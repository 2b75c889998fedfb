// Synthetic textured images for feature tests: no data files, deterministic for a seed.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace modslam::testing {

// A richly textured synthetic scene: smooth random shading, a few hundred random shapes (discs, boxes,
// triangles, strokes) and mild sensor noise. Deterministic for a given seed.
inline cv::Mat texturedImage(cv::Size size, std::uint64_t seed) {
  cv::RNG rng(seed);
  cv::Mat coarse(size.height / 16 + 2, size.width / 16 + 2, CV_8UC1);
  rng.fill(coarse, cv::RNG::UNIFORM, 40, 216);
  cv::Mat image;
  cv::resize(coarse, image, size, 0, 0, cv::INTER_CUBIC);
  const int shapes = size.area() / 900;
  for (int i = 0; i < shapes; ++i) {
    const cv::Scalar grey(rng.uniform(0, 256));
    const cv::Point c(rng.uniform(0, size.width), rng.uniform(0, size.height));
    const int r = rng.uniform(4, 28);
    switch (i % 4) {
      case 0:
        cv::circle(image, c, r, grey, cv::FILLED, cv::LINE_AA);
        break;
      case 1:
        cv::rectangle(image, cv::Rect(c.x, c.y, r, rng.uniform(4, 28)), grey, cv::FILLED);
        break;
      case 2: {
        std::vector<cv::Point> corners;
        for (int k = 0; k < 3; ++k)
          corners.push_back(c + cv::Point(rng.uniform(-r, r), rng.uniform(-r, r)));
        cv::fillConvexPoly(image, corners, grey, cv::LINE_AA);
        break;
      }
      default:
        cv::line(image, c, c + cv::Point(rng.uniform(-40, 40), rng.uniform(-40, 40)), grey, rng.uniform(1, 4),
                 cv::LINE_AA);
    }
  }
  cv::Mat noise(size, CV_16SC1);
  rng.fill(noise, cv::RNG::NORMAL, 0, 3);
  cv::Mat noisy;
  cv::add(image, noise, noisy, cv::noArray(), CV_8UC1);
  cv::GaussianBlur(noisy, image, cv::Size(3, 3), 0.7);
  return image;
}

}  // namespace modslam::testing
