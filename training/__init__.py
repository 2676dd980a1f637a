"""Training: fitting and scoring the surrogates (train, estimators, spectrum_fit, scoring,
plots), the registry's write side (registry), active learning (acquisition) and the nightly
job (nightly); its config sections (config). The applications of the models (search,
analyses, ...) are in `studies`. `python -m training` is a shim for the command line."""
