"""The rows a training fits and scores: the ok rows of a dataset's two splits, what was left
out, the dataset's space and its valve type, with the configured targets checked against
the outputs of that type."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from data_gen.generate import load_dataset
from data_gen.store import DatasetError, DatasetStore
from rom.config.loader import Config
from training.config import TrainingConfig
from training.registry import dataset_hash


@dataclass
class TrainData:
    train: pd.DataFrame  # ok rows
    holdout: pd.DataFrame  # ok rows
    excluded: dict  # failed rows left out, by split and status
    dataset: str
    dataset_hash: str
    space: dict
    valve: str = "poppet"  # the valve type of its designs (rom.valves)



def load_training_data(cfg: Config, tc: TrainingConfig, root: Path | None = None) -> TrainData:
    name = tc.dataset or cfg.dataset.name
    manifest = DatasetStore(name, root).read_manifest()
    frames, excluded = {}, {}
    for split in ("train", "holdout"):
        df = load_dataset(name, split, root)
        ok = df["status"] == "ok"
        excluded[split] = df.loc[~ok, "status"].value_counts().to_dict()
        frames[split] = df.loc[ok].reset_index(drop=True)
        if not len(frames[split]):
            raise DatasetError(f"dataset {name!r} split {split!r} has no ok rows to use")
    valve = str(manifest.get("valve", "poppet"))
    check_targets(tc.targets, valve, frames["train"].columns, name)
    return TrainData(frames["train"], frames["holdout"], excluded, name,
                     dataset_hash(name, root), manifest["config"]["space"], valve)


def check_targets(targets, valve: str, columns, dataset: str) -> None:
    """ConfigError unless every target is an output of the dataset's valve type."""
    from rom.errors import ConfigError
    from rom.valves import valve_type

    offered = valve_type(valve).targets
    bad = [t for t in targets if t not in offered or t not in columns]
    if bad:
        raise ConfigError(f"[training] targets {bad} are not outputs of dataset {dataset!r} "
                          f"(valve type {valve!r}); its targets: {list(offered)}")


__all__ = ["TrainData", "check_targets", "load_training_data"]
