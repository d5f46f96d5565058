# Steering-wheel angle from the CAN bus.

# stamp: measurement time; frame_id: the sensor id (e.g. "can").
std_msgs/Header header

# Steering-wheel angle (rad), counter-clockwise (left turn) positive.
# This is the hand-wheel angle: divide by the steering ratio for the road-wheel angle.
float64 steering_wheel_angle
