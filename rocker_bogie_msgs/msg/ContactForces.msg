# Contact forces of every wheel, stamped with the simulation time (sim) or the wall-clock time of
# the tick that read the controllers (hardware backends).
std_msgs/Header header
# False: the simulated plant's contact forces. True: estimates from the motor currents and the
# quasi-static model of the measured pose (hardware backends; slip is then unknown, NaN).
bool estimated
WheelContact[] wheels
