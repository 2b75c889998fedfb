# KITTI odometry stereo (1241x376 grey, 10 Hz, baseline 0.54 m), sequences 00-02 and the others alike:
# calibration from the sequence's calib.txt. Far points matter outdoors, so the depth range is wide.
extends: ../compositions/orbslam2.yaml
camera: {calibration: dataset}
tracking:
  extractor: {params: {features: 2000}}
  stereo_depth: {params: {max_depth: 80}}
  keyframes: {params: {max_frames: 10}}
  landmarks: {params: {close_depth_baselines: 35}}
  settings: {close_depth_baselines: 35}
