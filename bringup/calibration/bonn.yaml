# Bonn RGB-D Dynamic dataset (Asus Xtion Pro Live), from the dataset's published calibration; depth factor 5000.
type: rgbd
width: 640
height: 480
fx: 542.822841
fy: 542.576870
cx: 315.593520
cy: 237.756098
distortion: [0.039903, -0.099343, -0.000730, -0.000144, 0.000000]
depth_scale: 5000
baseline: 0.08
