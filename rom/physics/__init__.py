"""The poppet model of docs/physics.md and its analyses: fluid, parameters, flows, the 5-state
model, equilibrium, linear stability, the paper's ROM (Eq. 37), the linear ripple response,
acoustics (A-weighting, levels) and the coexisting attractors (hard excitation)."""
