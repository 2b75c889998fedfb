# TUM RGB-D freiburg3 (Asus Xtion): images are already undistorted; depth factor 5000.
extends: ../compositions/orbslam2.yaml
camera: {calibration: ../calibration/tum_fr3.yaml}
