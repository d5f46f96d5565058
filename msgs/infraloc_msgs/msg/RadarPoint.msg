# One raw radar detection in the radar's frame (x boresight, y left, z up).
# Same quantities as radar_msgs/RadarReturn, in float64 so that logs are lossless.

# Range (m).
float64 range
# Azimuth (rad), counter-clockwise (left) positive from boresight (REP 103).
float64 azimuth
# Radial velocity (m/s), positive when the target moves away from the radar.
float64 range_rate
# Signal-to-noise ratio (dB).
float64 snr
