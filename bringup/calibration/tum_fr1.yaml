# TUM RGB-D freiburg1 (Kinect), from the benchmark's published calibration; depth factor 5000.
type: rgbd
width: 640
height: 480
fx: 517.306408
fy: 516.469215
cx: 318.643040
cy: 255.313989
distortion: [0.262383, -0.953104, -0.005358, 0.002628, 1.163314]
depth_scale: 5000
baseline: 0.08
