# One object from a radar's on-chip tracker, in polar form in the radar's frame.

# The radar's own track id.
uint32 id

# The object's centroid measurement (range, azimuth, range rate, SNR).
RadarPoint point
