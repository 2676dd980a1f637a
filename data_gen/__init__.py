"""Data generation: the design space (from config), Latin hypercube sampling with stable ids,
execution in-process or on Dask, the Parquet store with a manifest, resume."""
from data_gen.generate import generate, load_dataset
from data_gen.store import DatasetError, DatasetStore

__all__ = ["DatasetError", "DatasetStore", "generate", "load_dataset"]
