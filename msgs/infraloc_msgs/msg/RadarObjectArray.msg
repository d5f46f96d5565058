# The object list of one radar frame from the radar's on-chip tracker.

# stamp: frame time; frame_id: the radar's sensor id.
std_msgs/Header header

RadarObject[] objects
