"""numba kernels, one design per call and parallel over a batch: the scalar copy of the model
(tested against rom.physics.model), the ROS2 integrator, the equilibrium."""
