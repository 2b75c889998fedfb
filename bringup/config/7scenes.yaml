# Microsoft 7-Scenes (Kinect v1): intrinsics from the sequence's camera-intrinsics.txt, depth in millimetres.
extends: ../compositions/orbslam2.yaml
camera: {calibration: dataset}
