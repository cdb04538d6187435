"""The spatial rover: parameters, 2.5D terrain, kinematics, corner steering and settling."""
