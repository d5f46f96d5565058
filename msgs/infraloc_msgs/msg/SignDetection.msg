# One decoded coded sign ("SmartCode") in an IR sign-camera image.

# The code id as decoded: lower-case hex string.
string code_id

# The code's axis-aligned pixel box, OpenCV image convention (u right, v down), pixels.
float64 u_min
float64 v_min
float64 u_max
float64 v_max
