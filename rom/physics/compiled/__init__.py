"""The compiled (numba) copy of the model: the scalar vector field and Jacobian, the equilibrium
solver and 5 x 5 linear algebra the integrators and the queries run; tested against the
numpy definition in rom.physics."""
