// The 256-bit ORB descriptor's kind (role F constants of the ORB extractor). "orb256" descriptors are
// OpenCV's ORB descriptor bit for bit (cv::ORB's learned rotated-BRIEF pattern, WTA_K 2), the one DBoW2 ORB
// vocabularies such as ORB-SLAM2's ORBvoc.txt were trained on: CV_8UC1 rows of 32 bytes. Components that
// compare descriptors do not use these constants: they take any binary kind through
// core/entities/descriptor.hpp and components/features/descriptor_matching.hpp. No parameters.
#pragma once

#include "core/entities/descriptor.hpp"

namespace modslam {

inline constexpr int kOrbDescriptorBytes = 32;
inline const DescriptorKind kOrbDescriptorKind{"orb256", 8 * kOrbDescriptorBytes, DescriptorMetric::kHamming};

}  // namespace modslam
