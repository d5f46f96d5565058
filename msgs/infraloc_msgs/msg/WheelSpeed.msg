# Vehicle speed from the wheel-speed sensors / CAN bus.

# stamp: measurement time; frame_id: the sensor id (e.g. "can").
std_msgs/Header header

# Speed along the body x axis (m/s), signed: negative when reversing.
float64 speed
