# EuRoC MAV stereo (752x480 grey, 20 Hz) with the RTAB-Map-style composition: calibration from
# mav0/cam*/sensor.yaml, rectified on load; the extractor as euroc.yaml's.
extends: ../compositions/rtabmap.yaml
camera: {calibration: dataset}
features:
  extractor: {params: {features: 1200}}
