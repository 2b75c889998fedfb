// What every keypoint extractor (role F) shares, so that an extractor is only its detector and descriptor:
// the input check, the even spread of detections over the image, the pyramid level of a keypoint from its
// size, undistortion with the input's camera, and the FeatureSet built from OpenCV keypoints and their
// descriptor rows. Inputs: OpenCV keypoints (level-0 pixels) and descriptor matrices; outputs: selections,
// levels and FeatureSets. No parameters.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "core/camera/pinhole_camera.hpp"
#include "core/entities/descriptor.hpp"
#include "core/entities/feature.hpp"

namespace modslam {

// Throws std::invalid_argument naming `component` for an image that is neither empty nor CV_8UC1.
void requireGreyImage(const cv::Mat& image, const char* component);

// Indices (ascending) of at most `target` keypoints spread evenly over `region`: nodes are split into
// quadrants until there are `target` non-empty nodes (or none can be split), then each node keeps its
// strongest keypoint (largest response; on a tie the lower index). Even spread matters more than raw
// strength for pose estimation: clustered features constrain the pose poorly.
std::vector<int> distributeEvenly(const std::vector<cv::KeyPoint>& keypoints, const cv::Rect& region,
                                  int target);

// Indices (ascending) of at most `target` keypoints bucketed by response over a grid of about
// `cell_size`-pixel square cells covering `image`: each cell ranks its keypoints by response (on a tie the
// lower index first), and the keypoints are taken rank by rank over all cells (every cell's strongest, then
// every cell's second strongest, ...), the strongest first within the last, partly taken rank. No cell then
// holds more than ceil(target / cells) while every cell has that many keypoints, and what a bare cell leaves
// of the budget goes to the others. Unlike the quadtree above, which splits crowded areas further, it bounds
// every cell's count; it suits detectors that report all scales at once.
std::vector<int> bucketByResponse(const std::vector<cv::KeyPoint>& keypoints, cv::Size image, int target,
                                  int cell_size);

// The grid bucketByResponse uses: round(width / cell_size) x round(height / cell_size) cells, at least one
// each way; the cell of pixel (x, y) is (floor(x * columns / width), floor(y * rows / height)), clamped.
cv::Size bucketGrid(cv::Size image, int cell_size);

// The level of `pyramid` whose scale is nearest (in log scale) to size / finest_size, clamped to the
// pyramid: round(log(size / finest_size) / log(scale_factor)) in [0, levels - 1]. `finest_size` is the
// detector's nominal size at its finest scale (a constant of the detector, never the smallest size seen in
// one image, so that a feature gets the same level in every frame).
int pyramidLevelOfSize(float size, float finest_size, const ScalePyramid& pyramid);

// Sets each keypoint's undistorted pixel from its raw one with `camera`; without a camera or with zero
// distortion the undistorted pixel is the raw one, exactly.
void undistortKeypoints(std::vector<Keypoint>& keypoints, const PinholeCamera* camera);

// A FeatureSet of `kind` and `pyramid` from detections in level-0 pixels: keypoint i is keypoints[i] at
// level octaves[i] and its descriptor is row i of `descriptors` (CV_8UC1, kind.bytes() columns), copied with
// the padding bits past kind.bits in the last byte cleared, so that Hamming distances count only real bits.
// Angles are mapped into [0, 360) (a negative angle, a detector without orientation, stays -1); the
// undistorted pixels come from `camera` (undistortKeypoints). Throws std::invalid_argument when the sizes
// disagree or a level lies outside the pyramid.
FeatureSet featureSetFromDetections(const DescriptorKind& kind, const ScalePyramid& pyramid,
                                    const std::vector<cv::KeyPoint>& keypoints,
                                    const std::vector<int>& octaves, const cv::Mat& descriptors,
                                    const PinholeCamera* camera);

}  // namespace modslam
