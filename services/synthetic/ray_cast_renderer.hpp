// Ray-cast rendering of the textured room into ideal pinhole images: colour, exact depth and incidence for an
// RGB-D view, a grey pair for a rectified stereo rig. This is the exact signal the synthetic sensors record.
// Walking movers, frozen at the frame's instant (MoverSnapshot), are drawn in front of whatever they hide,
// and every view also says which pixels show a mover.
//
// One ray per pixel through its centre (OpenCV convention), textures prefiltered to the pixel footprint, and
// 2x2 supersampling only where neighbouring pixels see different faces (silhouettes), which keeps edges free
// of stair-step shimmer at little cost. Rendering is single-threaded; callers parallelise over frames.
#pragma once

#include <opencv2/core.hpp>

#include "core/camera/pinhole_camera.hpp"
#include "core/geometry/se3.hpp"
#include "services/synthetic/textured_room_scene.hpp"
#include "services/synthetic/walking_movers.hpp"

namespace modslam::synthetic {

struct RenderedRgbd {
  cv::Mat colour;            // CV_8UC3, BGR
  cv::Mat depth;             // CV_32FC1, metres along the optical axis (z), exact
  cv::Mat incidence_cosine;  // CV_32FC1, cosine of the angle between the viewing ray and the surface normal
  cv::Mat mover;             // CV_8UC1, 1 + index of the mover the pixel's central ray hits, 0 = the room
};

struct RenderedStereo {
  cv::Mat left;         // CV_8UC1
  cv::Mat right;        // CV_8UC1
  cv::Mat left_mover;   // CV_8UC1, as RenderedRgbd::mover
  cv::Mat right_mover;  // CV_8UC1
};

// `camera` must have no distortion. Throws std::invalid_argument otherwise. At most 255 movers.
RenderedRgbd renderRgbd(const TexturedRoomScene& scene, const PinholeCamera& camera,
                        const SE3& T_world_camera, const MoverSnapshot& movers = {});
// The right image is rendered from T_world_left * [I | (baseline, 0, 0)], at the same instant (`movers`).
RenderedStereo renderStereo(const TexturedRoomScene& scene, const StereoCamera& camera,
                            const SE3& T_world_left, const MoverSnapshot& movers = {});

}  // namespace modslam::synthetic
