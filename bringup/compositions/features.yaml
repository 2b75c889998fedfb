# The frame's features and its pose against the map, one block that both compositions extend: ORB-SLAM2-style
# tracking and RTAB-Map-style odometry build the same FrameFeatures (F: extractor, depth or stereo
# association) and track it with the same C2 matcher and X pose optimiser. A config that overrides
# `features.<slot>` therefore changes both compositions alike (bringup/compositions/features_brisk.yaml).
# The matcher sits beside the extractor because it must take the extractor's descriptors (the start-up
# descriptor contract). Not a composition by itself: it has no `composition` and no other section.
features:
  extractor: {component: orb_extractor, params: {features: 1000, levels: 8, scale_factor: 1.2,
                                                  fast_threshold: 20, min_fast_threshold: 7}}
  rgbd_depth: {component: rgbd_depth_association, params: {min_depth: 0.1, max_depth: 8.0}}
  stereo_depth: {component: stereo_depth_association}
  matcher: {component: projection_matcher, params: {max_descriptor_distance: 0.39, ratio: 0.8}}
  pose: {component: ceres_pose_optimizer, params: {rounds: 4, iterations_per_round: 10}}
