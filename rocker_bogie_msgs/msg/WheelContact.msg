# Ground contact of one wheel (planar model), in the contact frame: tangent t = (cos a, sin a),
# outward normal n = (-sin a, cos a), with a the contact angle in the rover's plane.
# Wheel name: front, middle or rear (planar); front_left, ..., rear_right (spatial).
string wheel
# Normal force of the ground on the wheel, in newtons (>= 0; all contacts of the wheel summed).
float64 normal_force
# Tangential (traction) force of the ground on the wheel along t, in newtons.
float64 tangential_force
# Contact angle a of the main contact, in radians (0 on flat ground, pi/2 against a face).
float64 contact_angle
# Slip velocity r omega - v_t of the main contact, in metres per second (> 0: wheel spins faster).
float64 slip
# True while the ground carries the wheel.
bool in_contact
# Added at the end for the spatial model (older bags, which carry their own definition, stay readable);
# 0 in the planar model. Lateral force of the ground on the wheel along n x t (t the rolling
# direction in the tangent plane), in newtons.
float64 lateral_force
# Contact point in the odom frame (x, y, z), in metres.
float64[3] contact_point
