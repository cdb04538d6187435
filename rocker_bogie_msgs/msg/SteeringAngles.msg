# Steering angle commands for the corner steering servos of the spatial rover, one entry per servo.
# names and angles have the same length; names are the steered wheels of the rover configuration
# (front_left, front_right, rear_left, rear_right); a subset may be sent, the others hold.
std_msgs/Header header
# Steered wheel names, e.g. ["front_left", "front_right", "rear_left", "rear_right"].
string[] names
# Steering angle per wheel, in radians, counter-clockwise seen from above (positive turns left).
float64[] angles
