"""The numba integrator kernels, one design per call and parallel over a batch: ROS34PW2 (the
default) and ROS2. The compiled model they step is rom.physics.compiled."""
