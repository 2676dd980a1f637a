"""Training and everything that learns or decides: fitting and scoring the surrogates
(train, scoring, plots), the registry's write side (registry), the design search (search/),
active learning (acquisition) and the nightly job (nightly). `python -m training` is the
command-line face."""
