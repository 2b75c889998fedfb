#include "core/entities/feature.hpp"

#include <stdexcept>

namespace modslam {

ScalePyramid ScalePyramid::make(int levels, float scale_factor) {
  if (levels < 1) throw std::invalid_argument("a scale pyramid needs at least one level");
  if (!(scale_factor >= 1.0f)) throw std::invalid_argument("pyramid scale factor must be >= 1");
  ScalePyramid p;
  p.levels = levels;
  p.scale_factor = scale_factor;
  p.scale.resize(levels);
  p.sigma2.resize(levels);
  float s = 1.0f;
  for (int i = 0; i < levels; ++i) {
    p.scale[i] = s;
    p.sigma2[i] = s * s;
    s *= scale_factor;
  }
  return p;
}

}  // namespace modslam
