# Microsoft 7-Scenes (Kinect v1): colour intrinsics and the unregistered depth camera from
# bringup/calibration/7scenes.yaml; depth in millimetres.
extends: ../compositions/orbslam2.yaml
camera: {calibration: ../calibration/7scenes.yaml}
