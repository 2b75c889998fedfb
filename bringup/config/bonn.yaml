# Bonn RGB-D Dynamic dataset (Asus Xtion Pro Live), from the dataset's published calibration; depth factor 5000.
extends: ../compositions/orbslam2.yaml
camera: {calibration: ../calibration/bonn.yaml}
