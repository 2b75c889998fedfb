# KITTI odometry stereo (1241x376 grey, 10 Hz, baseline 0.54 m), sequences 00-02 and the others alike:
# calibration from the sequence's calib.txt. Far points matter outdoors, so the depth range is wide: up to
# 400 m (a disparity of one pixel); beyond the close depth (35 baselines, 19 m) they are monocular
# observations for the pose, which pin the rotation.
extends: ../compositions/orbslam2.yaml
camera: {calibration: dataset}
features:
  extractor: {params: {features: 2000}}
  stereo_depth: {params: {max_depth: 400}}
tracking:
  keyframes: {params: {max_frames: 10}}
  landmarks: {params: {close_depth_baselines: 35}}
  settings: {close_depth_baselines: 35}
