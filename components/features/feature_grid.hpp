// Spatial index over one frame's features (undistorted pixel coordinates), so that projection matchers find
// the features near a predicted pixel without scanning the whole set. Built once per frame; cells are stored
// in one contiguous array (counting sort), so a query allocates nothing.
#pragma once

#include <vector>

#include "core/entities/feature.hpp"

namespace modslam {

class FeatureGrid {
 public:
  FeatureGrid() = default;
  // `width`/`height` bound the undistorted coordinates of interest; features outside are clamped into the
  // border cells so none is lost.
  FeatureGrid(const FeatureSet& features, int width, int height, int cell_size = 10);

  // Appends to `out` the features within `radius` pixels of (u, v) whose octave is in [min_octave,
  // max_octave] (pass -1 for no bound).
  void query(float u, float v, float radius, int min_octave, int max_octave,
             std::vector<FeatureIndex>& out) const;

 private:
  const FeatureSet* features_ = nullptr;
  int cell_size_ = 10;
  int cols_ = 0, rows_ = 0;
  std::vector<std::uint32_t> cell_start_;  // cols*rows+1 offsets into indices_
  std::vector<FeatureIndex> indices_;
};

}  // namespace modslam
