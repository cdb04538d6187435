# Drive motor states, one entry per wheel (same order as names).
std_msgs/Header header
# Wheel names: front, middle, rear (planar); front_left, front_right, middle_left, ... (spatial).
string[] names
# Armature current, in amperes.
float64[] current
# Torque at the wheel (after the gearhead, before losses), in newton metres.
float64[] torque
# Armature voltage applied, in volts (after the plant's clamp to voltage_limit).
float64[] voltage
