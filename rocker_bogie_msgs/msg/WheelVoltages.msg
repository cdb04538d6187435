# Armature voltage command for the drive motors, one entry per wheel.
# names and volts have the same length; names are the wheel names of the rover
# configuration (front, middle, rear for the planar model; front_left, front_right, middle_left,
# middle_right, rear_left, rear_right for the spatial model).
std_msgs/Header header
# Wheel names, e.g. ["front", "middle", "rear"].
string[] names
# Armature voltage per wheel, in volts; positive drives the rover forward (+X).
float64[] volts
