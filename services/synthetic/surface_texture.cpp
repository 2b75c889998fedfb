#include "services/synthetic/surface_texture.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace modslam::synthetic {

namespace {

// Primitives are drawn with fractional (fixed-point) coordinates so that edges land between texels and are
// antialiased instead of snapping to the texel grid.
constexpr int kShift = 3;
constexpr double kFixedScale = 1 << kShift;

// Primitive sizes come in octaves from kSmallestPrimitive upwards; smaller octaves are more numerous so every
// octave covers a similar share of the face, giving corners at every viewing distance.
constexpr int kOctaves = 5;
constexpr double kSmallestPrimitive = 0.025;  // metres
constexpr double kSmallPrimitivesPerSquareMetre = 300.0;

cv::Point toFixed(const cv::Point2d& p) {
  return {cvRound(p.x * kFixedScale), cvRound(p.y * kFixedScale)};
}

cv::Scalar randomColour(cv::RNG& rng) {
  if (rng.uniform(0, 2) == 0) {
    const double grey = rng.uniform(0.0, 255.0);
    return {grey, grey, grey};
  }
  return {rng.uniform(0.0, 255.0), rng.uniform(0.0, 255.0), rng.uniform(0.0, 255.0)};
}

void fillPolygon(cv::Mat& image, const std::vector<cv::Point2d>& corners, const cv::Scalar& colour) {
  std::vector<cv::Point> fixed;
  fixed.reserve(corners.size());
  for (const auto& c : corners)
    fixed.push_back(toFixed(c));
  cv::fillConvexPoly(image, fixed, colour, cv::LINE_AA, kShift);
}

std::vector<cv::Point2d> orientedRectangle(const cv::Point2d& centre, const cv::Point2d& axis,
                                           const cv::Point2d& normal, double half_a, double half_b) {
  return {centre + half_a * axis + half_b * normal, centre - half_a * axis + half_b * normal,
          centre - half_a * axis - half_b * normal, centre + half_a * axis - half_b * normal};
}

// One random primitive of about `size` texels centred at `centre`.
void drawPrimitive(cv::Mat& image, const cv::Point2d& centre, double size, double brightness, cv::RNG& rng) {
  const double angle = rng.uniform(0.0, CV_PI);
  const cv::Point2d axis(std::cos(angle), std::sin(angle));
  const cv::Point2d normal(-axis.y, axis.x);
  const cv::Scalar colour = randomColour(rng) * brightness;
  switch (rng.uniform(0, 6)) {
    case 0:
      fillPolygon(
          image,
          orientedRectangle(centre, axis, normal, size * rng.uniform(0.2, 0.5), size * rng.uniform(0.2, 0.5)),
          colour);
      break;
    case 1: {
      const cv::Size axes(std::max(1, cvRound(size * rng.uniform(0.2, 0.5) * kFixedScale)),
                          std::max(1, cvRound(size * rng.uniform(0.2, 0.5) * kFixedScale)));
      cv::ellipse(image, toFixed(centre), axes, angle * 180.0 / CV_PI, 0, 360, colour, cv::FILLED,
                  cv::LINE_AA, kShift);
      break;
    }
    case 2: {
      const double half_length = size * rng.uniform(0.3, 0.6);
      const int thickness = std::max(1, cvRound(size * rng.uniform(0.04, 0.15)));
      cv::line(image, toFixed(centre - half_length * axis), toFixed(centre + half_length * axis), colour,
               thickness, cv::LINE_AA, kShift);
      break;
    }
    case 3: {
      // Bar code: bars of random width and spacing, so that no two look alike.
      const double half_width = size * rng.uniform(0.25, 0.5);
      const double half_height = size * rng.uniform(0.15, 0.3);
      double position = -half_width;
      bool draw = true;
      while (position < half_width) {
        const double bar = std::max(1.0, 2.0 * half_width * rng.uniform(0.05, 0.2));
        const double end = std::min(half_width, position + bar);
        if (draw) {
          fillPolygon(image,
                      orientedRectangle(centre + 0.5 * (position + end) * axis, axis, normal,
                                        0.5 * (end - position), half_height),
                      colour);
        }
        draw = !draw;
        position = end;
      }
      break;
    }
    case 4: {
      std::vector<cv::Point2d> corners;
      for (int i = 0; i < 3; ++i) {
        const double a = angle + i * 2.0 * CV_PI / 3.0 + rng.uniform(-0.6, 0.6);
        const double r = size * rng.uniform(0.2, 0.55);
        corners.push_back(centre + r * cv::Point2d(std::cos(a), std::sin(a)));
      }
      fillPolygon(image, corners, colour);
      break;
    }
    default: {
      const auto corners =
          orientedRectangle(centre, axis, normal, size * rng.uniform(0.2, 0.5), size * rng.uniform(0.2, 0.5));
      std::vector<cv::Point> fixed;
      for (const auto& c : corners)
        fixed.push_back(toFixed(c));
      const int thickness = std::max(1, cvRound(size * rng.uniform(0.04, 0.12)));
      cv::polylines(image, fixed, true, colour, thickness, cv::LINE_AA, kShift);
      break;
    }
  }
}

// Uniform noise on a grid of `cell`-sized cells, interpolated bicubically to `size`.
cv::Mat smoothNoise(const cv::Size& size, double cell, int channels, double amplitude, cv::RNG& rng) {
  cv::Mat coarse(static_cast<int>(std::ceil(size.height / cell)) + 2,
                 static_cast<int>(std::ceil(size.width / cell)) + 2, CV_32FC(channels));
  rng.fill(coarse, cv::RNG::UNIFORM, cv::Scalar::all(-amplitude), cv::Scalar::all(amplitude));
  cv::Mat fine;
  cv::resize(coarse, fine, size, 0, 0, cv::INTER_CUBIC);
  return fine;
}

// Low-frequency colour variation (35 cm cells) plus a finer grey shading with one random value per 5 cm cell,
// both built on the 5 cm grid and only then interpolated to texel resolution, which keeps the float work
// tiny.
cv::Mat background(int width, int height, double texels_per_metre, double brightness, cv::RNG& rng) {
  constexpr double kShadeCell = 0.05, kColourCell = 0.35;  // metres
  const double cell_texels = kShadeCell * texels_per_metre;
  const cv::Size grid(static_cast<int>(std::ceil(width / cell_texels)) + 1,
                      static_cast<int>(std::ceil(height / cell_texels)) + 1);
  const cv::Scalar mean(rng.uniform(70.0, 190.0), rng.uniform(70.0, 190.0), rng.uniform(70.0, 190.0));
  const cv::Mat colour = smoothNoise(grid, kColourCell / kShadeCell, 3, 55.0, rng);
  cv::Mat shade(grid, CV_32FC1);
  rng.fill(shade, cv::RNG::UNIFORM, cv::Scalar(-20.0), cv::Scalar(20.0));
  cv::Mat shade3;
  cv::merge(std::vector<cv::Mat>{shade, shade, shade}, shade3);
  cv::Mat grid_texels8;
  cv::Mat(colour + shade3 + mean).convertTo(grid_texels8, CV_8UC3, brightness);
  cv::Mat texels;
  cv::resize(grid_texels8, texels, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
  return texels;
}

// Halves the resolution with the separable [1 3 3 1] / 8 kernel ([1 2 1] / 4 followed by a 2x2 mean): texel i
// of the result covers exactly texels 2i and 2i+1 of the source, so mip levels stay aligned to the surface.
cv::Mat downsample(const cv::Mat& source) {
  cv::Mat blurred;
  cv::GaussianBlur(source, blurred, cv::Size(3, 3), 0, 0, cv::BORDER_REPLICATE);
  cv::copyMakeBorder(blurred, blurred, 0, source.rows % 2, 0, source.cols % 2, cv::BORDER_REPLICATE);
  cv::Mat half;
  cv::resize(blurred, half, cv::Size(blurred.cols / 2, blurred.rows / 2), 0, 0, cv::INTER_AREA);
  return half;
}

}  // namespace

SurfaceTexture SurfaceTexture::generate(double extent_s, double extent_t, double texels_per_metre,
                                        std::uint64_t seed, double brightness) {
  if (!(extent_s > 0) || !(extent_t > 0) || !(texels_per_metre > 0))
    throw std::invalid_argument("surface texture extent and density must be positive");
  const int width = std::max(2, static_cast<int>(std::ceil(extent_s * texels_per_metre)));
  const int height = std::max(2, static_cast<int>(std::ceil(extent_t * texels_per_metre)));
  cv::RNG rng(seed);
  cv::Mat texels = background(width, height, texels_per_metre, brightness, rng);

  // Coarse octaves first so that small primitives sit on top of large ones rather than being buried.
  const double area = extent_s * extent_t;
  for (int octave = kOctaves - 1; octave >= 0; --octave) {
    const double expected = area * kSmallPrimitivesPerSquareMetre / std::pow(4.0, octave);
    const int count =
        static_cast<int>(expected) + (rng.uniform(0.0, 1.0) < expected - std::floor(expected) ? 1 : 0);
    const double size_min = kSmallestPrimitive * std::pow(2.0, octave) * texels_per_metre;
    for (int i = 0; i < count; ++i) {
      const cv::Point2d centre(rng.uniform(0.0, static_cast<double>(width)),
                               rng.uniform(0.0, static_cast<double>(height)));
      drawPrimitive(texels, centre, size_min * rng.uniform(1.0, 2.0), brightness, rng);
    }
  }

  SurfaceTexture texture;
  texture.levels_.push_back({texels, texels_per_metre, texels_per_metre});
  while (std::min(texture.levels_.back().texels.cols, texture.levels_.back().texels.rows) > 4) {
    const Level& finer = texture.levels_.back();
    texture.levels_.push_back({downsample(finer.texels), finer.scale_s / 2, finer.scale_t / 2});
  }
  return texture;
}

cv::Vec3f SurfaceTexture::bilinear(const Level& level, double s, double t) const {
  const int w = level.texels.cols, h = level.texels.rows;
  const double x = std::clamp(s * level.scale_s - 0.5, 0.0, w - 1.0);
  const double y = std::clamp(t * level.scale_t - 0.5, 0.0, h - 1.0);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int step_x = x0 + 1 < w ? 3 : 0;
  const float ax = static_cast<float>(x - x0), ay = static_cast<float>(y - y0);
  const uchar* top = level.texels.ptr<uchar>(y0) + 3 * x0;
  const uchar* bottom = level.texels.ptr<uchar>(std::min(y0 + 1, h - 1)) + 3 * x0;
  const float w00 = (1.f - ax) * (1.f - ay), w01 = ax * (1.f - ay), w10 = (1.f - ax) * ay, w11 = ax * ay;
  cv::Vec3f result;
  for (int c = 0; c < 3; ++c)
    result[c] = w00 * top[c] + w01 * top[c + step_x] + w10 * bottom[c] + w11 * bottom[c + step_x];
  return result;
}

cv::Vec3f SurfaceTexture::sample(double s, double t, double footprint) const {
  const double texels = footprint * levels_.front().scale_s;
  if (texels <= 1.0) return bilinear(levels_.front(), s, t);
  // Level of detail log2(texels) = octave + log2(mantissa); the mantissa's logarithm is approximated by a
  // quadratic that is exact at both ends of the octave, which keeps the blend continuous and monotonic and
  // avoids a libm call per pixel.
  int exponent = 0;
  const double mantissa = 2.0 * std::frexp(texels, &exponent) - 1.0;  // in [0, 1)
  const int finer = exponent - 1;
  if (finer >= static_cast<int>(levels_.size()) - 1) return bilinear(levels_.back(), s, t);
  const float blend = static_cast<float>(mantissa * (1.3466 - 0.3466 * mantissa));
  return bilinear(levels_[finer], s, t) * (1.f - blend) + bilinear(levels_[finer + 1], s, t) * blend;
}

}  // namespace modslam::synthetic
