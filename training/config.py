"""The [training] section of the config: a frozen dataclass, strict keys (data_gen's rules)."""

from __future__ import annotations

from dataclasses import dataclass

from data_gen.config import Config, ConfigError, typed_section
from rom.surrogate.features import INPUT_KINDS
from rom.surrogate.model import ESTIMATORS, REGRESSION_TARGETS


@dataclass(frozen=True)
class TrainingConfig:
    model_name: str = "default"  # registry name: $ARTIFACTS_DIR/models/<model_name>/
    dataset: str = ""  # "" = [dataset] name
    targets: tuple = tuple(REGRESSION_TARGETS)  # regression targets (stable is always added)
    estimator: str = "ensemble"  # the champion's estimator: "ensemble" | "gp"
    inputs: str = "released"  # the champion's inputs: "params" | "hybrid" | "released"
    compare: tuple = ("ensemble:params", "ensemble:hybrid", "ensemble:released", "gp:params",
                      "gp:hybrid")
    learning_curve: tuple = (500, 1000, 2000, 4000)  # training sizes for the champion variant
    seed: int = 0
    device: str = "auto"  # torch device: "auto" = CUDA when present
    members: int = 5
    hidden: tuple = (128, 128, 128)
    epochs: int = 400
    patience: int = 40
    batch_size: int = 128
    lr: float = 2e-3
    weight_decay: float = 1e-5
    gp_max_points: int = 800
    gp_max_iter: int = 60
    band_halfwidth: float = 0.1  # |margin| <= this is the band that decides designs
    spectrum: bool = True  # also fit the spectrum model (issue #16; needs the band columns)

    def variant(self) -> str:
        return f"{self.estimator}:{self.inputs}"


def parse_variant(text: str) -> tuple[str, str]:
    est, _, inputs = str(text).partition(":")
    if est not in ESTIMATORS or inputs not in INPUT_KINDS:
        raise ConfigError(f"[training] variant {text!r} must be <estimator>:<inputs> with "
                          f"estimator in {ESTIMATORS} and inputs in {INPUT_KINDS}")
    return est, inputs


def training_config(cfg: Config) -> TrainingConfig:
    raw = dict(cfg.extra.get("training", {}))
    for k in ("targets", "compare", "learning_curve", "hidden"):
        if k in raw and not isinstance(raw[k], list):
            raise ConfigError(f"[training] {k} must be a list, got {raw[k]!r}")
    for k in ("targets", "compare", "learning_curve", "hidden"):
        if k in raw:
            raw[k] = tuple(raw[k])
    tc = typed_section("training", TrainingConfig, raw)
    bad = [t for t in tc.targets if t not in REGRESSION_TARGETS]
    if bad or not tc.targets:
        raise ConfigError(f"[training] targets {bad or '[]'} not valid; choose from "
                          f"{list(REGRESSION_TARGETS)}")
    if tc.targets[0] != "stability_margin":
        raise ConfigError("[training] targets must start with 'stability_margin' (the stable "
                          f"label and the search constraint read it); got {tc.targets}")
    parse_variant(tc.variant())
    for v in tc.compare:
        parse_variant(v)
    if tc.members < 1 or tc.epochs < 1 or tc.gp_max_points < 10:
        raise ConfigError("[training] members and epochs must be >= 1, gp_max_points >= 10")
    if any(int(n) < 20 for n in tc.learning_curve):
        raise ConfigError(f"[training] learning_curve sizes {tc.learning_curve} must be >= 20")
    return tc
