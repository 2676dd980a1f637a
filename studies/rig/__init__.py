"""The virtual test rig (issue #25): the paper's bench procedures (flow staircase, ramps,
steps) as simulations, batched over designs."""
