"""The simulated aircraft: a JSBSim Matrice 100-class quadrotor under a PX4-style controller."""
