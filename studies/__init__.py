"""Applications of the models: what engineers do with them (the functional spec of a valve,
the design search, the engineering analyses, the paper reproduction). They need of a model
only the small protocol of `studies.protocol`, not a concrete Workbench."""
