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
    """The rows a training fits and scores, and where they came from.

    Attributes
    ----------
    train, holdout : pandas.DataFrame
        The ok rows of each split, on a fresh index.
    excluded : dict
        The failed rows left out: split -> {status: count}.
    dataset : str
        The dataset's name.
    dataset_hash : str
        Its content hash (``training.registry.dataset_hash``).
    space : dict
        Its recorded [space] table.
    valve : str
        The valve type of its designs (``rom.valves``).

    Examples
    --------
    >>> from training.data import load_training_data  # doctest: +SKIP
    >>> data = load_training_data(cfg, cfg.training)  # doctest: +SKIP
    >>> data.valve, len(data.holdout) > 0  # doctest: +SKIP
    ('poppet', True)
    """

    train: pd.DataFrame  # ok rows
    holdout: pd.DataFrame  # ok rows
    excluded: dict  # failed rows left out, by split and status
    dataset: str
    dataset_hash: str
    space: dict
    valve: str = "poppet"  # the valve type of its designs (rom.valves)



def load_training_data(cfg: Config, tc: TrainingConfig, root: Path | None = None) -> TrainData:
    """The ok rows of both splits of the dataset [training] names, its targets checked.

    Parameters
    ----------
    cfg : Config
        The loaded config (its [dataset] name when ``tc.dataset`` is '').
    tc : TrainingConfig
        The [training] section.
    root : path-like, optional
        The folder that holds the datasets; None is ``$ARTIFACTS_DIR/datasets``.

    Returns
    -------
    TrainData
        The rows, what was left out, and the dataset's name, hash, space and valve type.

    Raises
    ------
    DatasetError
        No such dataset, a damaged one, or a split without ok rows.
    ConfigError
        A target that is not an output of the dataset's valve type.

    Examples
    --------
    >>> from rom.config import load_config
    >>> from training.data import load_training_data
    >>> cfg = load_config()
    >>> data = load_training_data(cfg, cfg.training)  # doctest: +SKIP
    >>> data.excluded  # doctest: +SKIP
    {'train': {}, 'holdout': {}}
    """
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
    """ConfigError unless every target is an output of the dataset's valve type.

    Parameters
    ----------
    targets : sequence of str
        The [training] targets.
    valve : str
        The dataset's valve type (``rom.valves``).
    columns : collection of str
        The dataset's columns.
    dataset : str
        The dataset's name, for the message.

    Raises
    ------
    ConfigError
        A target that the valve type does not offer, or that the dataset lacks.
    ValveTypeError
        A valve type that is not registered.

    Examples
    --------
    >>> from training.data import check_targets
    >>> check_targets(["stability_margin"], "poppet", ["stability_margin"], "demo")
    >>> check_targets(["freq_hz"], "poppet", ["stability_margin"], "demo")
    Traceback (most recent call last):
    ...
    rom.errors.ConfigError: [training] targets ['freq_hz'] are not outputs of dataset 'demo' ...
    """
    from rom.errors import ConfigError
    from rom.valves import valve_type

    offered = valve_type(valve).targets
    bad = [t for t in targets if t not in offered or t not in columns]
    if bad:
        raise ConfigError(f"[training] targets {bad} are not outputs of dataset {dataset!r} "
                          f"(valve type {valve!r}); its targets: {list(offered)}")


__all__ = ["TrainData", "check_targets", "load_training_data"]
