# All coded-sign detections in one sign-camera image (possibly none).

# stamp: image exposure time; frame_id: the camera's sensor id.
std_msgs/Header header

SignDetection[] detections
