// Camera trajectories through the synthetic room (TexturedRoomScene's layout): every pose keeps clear of the
// walls and objects and looks at textured surfaces about 0.8-4 m away. Paths are parameterised over the whole
// sequence, so speeds are handheld-like (< 0.6 m/s, < 60 deg/s) for the default 600 frames at 30 fps and
// scale with frames / fps otherwise; `shake` is parameterised by time and so keeps its speeds at any length.
#pragma once

#include <string>

#include "core/geometry/trajectory.hpp"

namespace modslam::synthetic {

enum class TrajectoryKind {
  kLoop,     // closed loop around the room looking outward; the last pose is the first (loop closure)
  kLine,     // straight traverse of 4.1 m looking obliquely at a wall; never revisits a place
  kFigure8,  // lemniscate through the room centre, looking along the direction of travel
  kShake,    // handheld hovering: centimetre translations and degree rotations, sums of sinusoids, no drift
};

// "loop", "line", "figure8", "shake"; anything else throws std::invalid_argument listing the names.
TrajectoryKind parseTrajectoryKind(const std::string& name);
std::string trajectoryKindName(TrajectoryKind kind);

// `frames` poses (at least 2) of T_world_camera, stamps 0, 1/fps, 2/fps, ... With `laps` > 1 the path is
// flown that many times over the frames (each lap of frames / laps poses, at the speeds of one lap), so a
// long sequence revisits every place: loop and figure8 are closed paths, line and shake are not, and refuse.
// `dwell_seconds` > 0 holds the camera still at the path's start for that long at the start of every lap
// (a robot waiting at its dock), and flies the rest of the lap correspondingly faster: the frames a
// memory-managed SLAM merges by rehearsal into one heavy location that stays in working memory. Throws
// std::invalid_argument for a dwell that is negative or not under half a lap, or on a path that is not
// closed.
Trajectory makeSyntheticTrajectory(TrajectoryKind kind, int frames, double fps, int laps = 1,
                                   double dwell_seconds = 0);

}  // namespace modslam::synthetic
