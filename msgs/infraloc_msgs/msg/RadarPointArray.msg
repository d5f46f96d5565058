# One raw radar frame (point cloud), lossless float64 variant of radar_msgs/RadarScan.

# stamp: frame time; frame_id: the radar's sensor id.
std_msgs/Header header

RadarPoint[] points
