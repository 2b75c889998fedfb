# TUM RGB-D freiburg2 (Kinect), from the benchmark's published calibration; depth factor 5000.
extends: ../compositions/orbslam2.yaml
camera: {calibration: ../calibration/tum_fr2.yaml}
