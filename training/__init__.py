"""Training, evaluation, the model registry, design search and the nightly job.

Not built yet: see the open issues (surrogates #5, search #6, nightly #7). The command-line
entry point says so and exits non-zero, so that no target pretends to have done the work."""
