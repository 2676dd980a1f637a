"""The virtual test rig: the paper's bench procedures (flow staircase, ramps,
steps) as simulations, batched over designs."""
