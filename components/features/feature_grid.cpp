#include "components/features/feature_grid.hpp"

#include <algorithm>
#include <cmath>

namespace modslam {

FeatureGrid::FeatureGrid(const FeatureSet& features, int width, int height, int cell_size)
    : features_(&features),
      cell_size_(cell_size),
      cols_(std::max(1, (width + cell_size - 1) / cell_size)),
      rows_(std::max(1, (height + cell_size - 1) / cell_size)) {
  const std::size_t cells = static_cast<std::size_t>(cols_) * rows_;
  std::vector<std::uint32_t> cell_of(features.size());
  cell_start_.assign(cells + 1, 0);
  for (std::size_t i = 0; i < features.size(); ++i) {
    const auto& p = features.keypoints[i].undistorted;
    const int c = std::clamp(static_cast<int>(std::floor(p.x() / cell_size)), 0, cols_ - 1);
    const int r = std::clamp(static_cast<int>(std::floor(p.y() / cell_size)), 0, rows_ - 1);
    cell_of[i] = static_cast<std::uint32_t>(r * cols_ + c);
    ++cell_start_[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c)
    cell_start_[c + 1] += cell_start_[c];
  indices_.resize(features.size());
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < features.size(); ++i)
    indices_[fill[cell_of[i]]++] = static_cast<FeatureIndex>(i);
}

void FeatureGrid::query(float u, float v, float radius, int min_octave, int max_octave,
                        std::vector<FeatureIndex>& out) const {
  if (!features_ || features_->size() == 0) return;
  // Clamp both ends: features outside the image live in the border cells, so a window lying wholly beyond a
  // border must still scan them.
  const int c0 = std::clamp(static_cast<int>(std::floor((u - radius) / cell_size_)), 0, cols_ - 1);
  const int c1 = std::clamp(static_cast<int>(std::floor((u + radius) / cell_size_)), 0, cols_ - 1);
  const int r0 = std::clamp(static_cast<int>(std::floor((v - radius) / cell_size_)), 0, rows_ - 1);
  const int r1 = std::clamp(static_cast<int>(std::floor((v + radius) / cell_size_)), 0, rows_ - 1);
  const float radius2 = radius * radius;
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      const std::size_t cell = static_cast<std::size_t>(r) * cols_ + c;
      for (std::uint32_t k = cell_start_[cell]; k < cell_start_[cell + 1]; ++k) {
        const FeatureIndex i = indices_[k];
        const auto& kp = features_->keypoints[i];
        if (min_octave >= 0 && kp.octave < min_octave) continue;
        if (max_octave >= 0 && kp.octave > max_octave) continue;
        const float du = kp.undistorted.x() - u, dv = kp.undistorted.y() - v;
        if (du * du + dv * dv <= radius2) out.push_back(i);
      }
    }
}

}  // namespace modslam
