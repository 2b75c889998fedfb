# TUM RGB-D freiburg2 (Kinect), from the benchmark's published calibration; depth factor 5000.
type: rgbd
width: 640
height: 480
fx: 520.908620
fy: 521.007327
cx: 325.141442
cy: 249.701764
distortion: [0.231222, -0.784899, -0.003257, -0.000105, 0.917205]
depth_scale: 5000
baseline: 0.08
