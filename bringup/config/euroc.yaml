# EuRoC MAV stereo (752x480 grey, 20 Hz): calibration from mav0/cam*/sensor.yaml, rectified on load.
extends: ../compositions/orbslam2.yaml
camera: {calibration: dataset}
features:
  extractor: {params: {features: 1200}}
tracking:
  keyframes: {params: {max_frames: 20}}
  settings: {close_depth_baselines: 35}
