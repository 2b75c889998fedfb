# Microsoft 7-Scenes (Kinect v1, raw streams). The sequences ship only the depth camera's intrinsics
# (camera-intrinsics.txt: fx = fy = 585, cx = 320, cy = 240) and do not register depth to colour. The colour
# camera's intrinsics below are the Kinect v1 nominal values that work on 7-Scenes use for its colour images
# (fx = fy = 525, centred); the depth-to-colour offset of the two Kinect cameras is not published and left
# at identity. Depth in millimetres.
type: rgbd
width: 640
height: 480
fx: 525
fy: 525
cx: 320
cy: 240
depth_scale: 1000
baseline: 0.08
depth_camera:
  fx: 585
  fy: 585
  cx: 320
  cy: 240
