"""A deep ensemble of MLPs (Lakshminarayanan et al. 2017) in torch, scikit-learn style.

All members train at once as one batched network (weights (M, in, out), `torch.baddbmm`), each
with its own initialization and minibatch order. Each member predicts, per regression target, a
mean and a variance (Gaussian NLL) and one logit for the classification label. The predictive
variance is the mean of the member variances plus the variance of the member means, scaled per
target so that the 90 % interval covers 90 % of the validation split (post-hoc calibration).
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Literal, cast, overload

import numpy as np
import numpy.typing as npt
import torch
from scipy.special import expit
from sklearn.base import BaseEstimator
from torch import nn

from rom.errors import FitError, RegistryError
from rom.surrogate.bounds import check_architecture
from rom.surrogate.estimator import Z90

if TYPE_CHECKING:
    from pathlib import Path

    # the numpy copy of the weights: the state dict, and (weight, bias) per layer
    _NumpyWeights = tuple[dict[str, np.ndarray], list[tuple[np.ndarray, np.ndarray]]]
    # the members' means, variances, probabilities and logits, (M, n[, t]) each
    _Members = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    _MeanStd = tuple[np.ndarray, np.ndarray]

log = logging.getLogger(__name__)


def pick_device(device: str = "auto") -> torch.device:
    """CUDA when present (device="auto"), else CPU; a CUDA device this machine does not
    have is an InvalidOptionError naming what it has.

    Parameters
    ----------
    device : str
        "auto", "cpu", "cuda" or "cuda:N" (any torch device name).

    Returns
    -------
    torch.device
        The device.

    Raises
    ------
    InvalidOptionError
        Not a torch device, or a CUDA device this machine does not have.

    Examples
    --------
    >>> from rom.surrogate.ensemble import pick_device
    >>> pick_device("cpu")
    device(type='cpu')
    >>> pick_device("cuda:99")
    Traceback (most recent call last):
    ...
    rom.errors.InvalidOptionError: device='cuda:99': this machine has ...
    """
    from rom.errors import InvalidOptionError

    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise InvalidOptionError(f"device={device!r} is not a torch device ({exc}); use "
                                 "'auto', 'cpu', 'cuda' or 'cuda:N'") from None
    if dev.type == "cuda":
        count = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if count == 0 or (dev.index or 0) >= count:
            have = (f"{count} CUDA device(s), cuda:0..cuda:{count - 1}" if count
                    else "no CUDA device (or a torch built without CUDA)")
            raise InvalidOptionError(f"device={device!r}: this machine has {have}; use "
                                     "'auto' or 'cpu'")
    return dev


class _EnsembleLinear(nn.Module):
    def __init__(self, members: int, n_in: int, n_out: int, gen: torch.Generator) -> None:
        super().__init__()
        bound = 1 / np.sqrt(n_in)
        self.weight = nn.Parameter((torch.rand(members, n_in, n_out, generator=gen) * 2 - 1)
                                   * bound * np.sqrt(3))
        self.bias = nn.Parameter(torch.zeros(members, 1, n_out))

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # x (M, B, n_in)
        return torch.baddbmm(self.bias, x, self.weight)


class _EnsembleNet(nn.Module):
    """M MLPs side by side; buffers hold the input and target scalers."""

    # the buffers (register_buffer), declared for the type checker
    x_mean: torch.Tensor
    x_scale: torch.Tensor
    y_mean: torch.Tensor
    y_scale: torch.Tensor
    std_calibration: torch.Tensor
    proba_calibration: torch.Tensor

    def __init__(self, members: int, n_in: int, n_targets: int, hidden: tuple[int, ...],
                 seed: int) -> None:
        super().__init__()
        gen = torch.Generator().manual_seed(seed)
        sizes = [n_in, *hidden]
        self.layers = nn.ModuleList(_EnsembleLinear(members, a, b, gen)
                                    for a, b in zip(sizes[:-1], sizes[1:]))
        self.head = _EnsembleLinear(members, sizes[-1], 2 * n_targets + 1, gen)
        self.n_targets = n_targets
        self.register_buffer("x_mean", torch.zeros(n_in))
        self.register_buffer("x_scale", torch.ones(n_in))
        self.register_buffer("y_mean", torch.zeros(n_targets))
        self.register_buffer("y_scale", torch.ones(n_targets))
        self.register_buffer("std_calibration", torch.ones(n_targets))
        # Platt scaling of the classifier: p = sigmoid(a * mean member logit + b)
        self.register_buffer("proba_calibration", torch.tensor([1.0, 0.0]))

    def forward(self, x: torch.Tensor  # x (M, B, n_in), already scaled
                ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        h = x
        for layer in self.layers:
            h = nn.functional.silu(layer(h))
        out = self.head(h)
        t = self.n_targets
        mean, log_var, logit = out[..., :t], out[..., t:2 * t], out[..., 2 * t]
        return mean, log_var.clamp(-12.0, 6.0), logit


def platt_scaling(logit: np.ndarray, label: np.ndarray) -> tuple[float, float]:
    """(a, b) minimizing the log loss of sigmoid(a logit + b) against 0/1 labels (Platt 1999,
    with his smoothed targets so that a split without positives stays finite).

    Parameters
    ----------
    logit : numpy.ndarray
        The classifier's logits, shape (n,).
    label : numpy.ndarray
        The 0/1 labels, shape (n,).

    Returns
    -------
    tuple of (float, float)
        (a, b); (1.0, 0.0) when the minimization does not give finite values.

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.ensemble import platt_scaling
    >>> a, b = platt_scaling(np.array([-2.0, -1.0, 1.0, 2.0]), np.array([0, 0, 1, 1]))
    >>> round(a, 2), round(b, 2)
    (0.67, 0.0)
    """
    from scipy.optimize import minimize

    logit = np.asarray(logit, float)
    y = np.asarray(label, float)
    n_pos, n_neg = y.sum(), len(y) - y.sum()
    t = np.where(y > 0.5, (n_pos + 1) / (n_pos + 2), 1 / (n_neg + 2))

    def loss(ab: np.ndarray) -> float:
        z = ab[0] * logit + ab[1]
        return float(np.sum(np.logaddexp(0, z) - t * z))

    res = minimize(loss, np.array([1.0, 0.0]), method="Nelder-Mead",
                   options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 2000})
    a, b = res.x
    return (float(a), float(b)) if np.isfinite(res.x).all() else (1.0, 0.0)


class MLPEnsemble(BaseEstimator):  # type: ignore[misc]  # sklearn is untyped (Any base)
    """Deep ensemble regressor with a classification head.

    fit(X, Y, labels=None): X (n, d); Y (n, t) regression targets; labels (n,) 0/1 or None.
    predict(X, return_std=False) -> mean (n, t) [and std (n, t)];
    predict_proba(X) -> P(label = 1) (n,), the members' mean logit, Platt-calibrated.

    Parameters
    ----------
    n_members : int
        Members of the ensemble.
    hidden : tuple of int
        Widths of the hidden layers (SiLU).
    epochs : int
        Most training epochs.
    batch_size : int
        Minibatch rows per member.
    lr : float
        AdamW learning rate (cosine schedule down to 0.02 of it).
    weight_decay : float
        AdamW weight decay.
    patience : int
        Epochs without validation improvement after which training stops.
    val_fraction : float
        Share of the rows held out for early stopping and calibration.
    class_weight : float
        Weight of the positive class in the classifier's loss.
    seed : int
        Seed of the split, the initialization and the minibatch order.
    device : str
        Where it trains and runs: "auto", "cpu", "cuda" (`pick_device`).
    progress : bool, optional
        Show a progress bar: False never, None where tqdm decides (a terminal).

    Examples
    --------
    >>> import numpy as np
    >>> from rom.surrogate.ensemble import MLPEnsemble
    >>> est = MLPEnsemble(n_members=2, hidden=(16,), epochs=30, device="cpu", progress=False)
    >>> est.get_params()["hidden"]
    (16,)
    >>> X = np.linspace(0.0, 1.0, 40)[:, None]
    >>> mean, std = est.fit(X, 2.0 * X).predict(X[:1], return_std=True)  # doctest: +SKIP
    """

    kind = "ensemble"
    feature_names: Sequence[str] | None = None  # set before fit for readable logs (not saved)
    target_names: Sequence[str] | None = None
    files = ("weights.pt",)  # what save() writes into a version folder

    def __init__(self, n_members: int = 5, hidden: tuple[int, ...] = (128, 128, 128),
                 epochs: int = 400, batch_size: int = 128, lr: float = 2e-3,
                 weight_decay: float = 1e-5, patience: int = 40, val_fraction: float = 0.15,
                 class_weight: float = 1.0, seed: int = 0, device: str = "auto",
                 progress: bool | None = None) -> None:
        self.n_members = n_members
        self.hidden = hidden
        self.epochs = epochs
        self.batch_size = batch_size
        self.lr = lr
        self.weight_decay = weight_decay
        self.patience = patience
        self.val_fraction = val_fraction
        self.class_weight = class_weight
        self.seed = seed
        self.device = device
        self.progress = progress

    # ---- fitting -------------------------------------------------------------------------
    def fit(self, X: npt.ArrayLike, Y: npt.ArrayLike,
            labels: npt.ArrayLike | None = None) -> MLPEnsemble:
        """Train the members at once with early stopping on a validation split, then
        calibrate the 90 % interval and (with labels) the classifier on that split.

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).
        Y : array_like
            Regression targets, shape (n, t) or (n,).
        labels : array_like, optional
            0/1 labels, shape (n,), for `predict_proba`.

        Returns
        -------
        MLPEnsemble
            self, fitted.

        Raises
        ------
        FitError
            X or Y is not all finite.
        """
        X = np.asarray(X, dtype=np.float32)
        Y = np.asarray(Y, dtype=np.float32)
        if Y.ndim == 1:
            Y = Y[:, None]
        if not (np.isfinite(X).all() and np.isfinite(Y).all()):
            raise FitError("MLPEnsemble.fit: X and Y must be finite (drop failed rows first)")
        # the numpy copy of the weights, made on first small prediction
        self._np_: _NumpyWeights | None = None
        has_labels = labels is not None
        lab = (np.asarray(labels, dtype=np.float32) if has_labels
               else np.zeros(len(X), np.float32))
        perm = np.random.default_rng(self.seed).permutation(len(X))
        n_val = max(1, int(round(self.val_fraction * len(X))))
        val, tr = perm[:n_val], perm[n_val:]
        torch.manual_seed(self.seed)
        net = self._scaled_net(X[tr], Y[tr])
        self.n_epochs_ = self._train(net, X, Y, lab, tr, val, has_labels)
        self.net_ = net
        self.n_features_in_ = X.shape[1]
        self.n_targets_ = Y.shape[1]
        self.has_labels_ = has_labels
        self._calibrate(X[val], Y[val], lab[val] if has_labels else None)
        return self

    def _scaled_net(self, X: np.ndarray, Y: np.ndarray) -> _EnsembleNet:
        """A fresh network with the input and target scalers of the training rows."""
        net = _EnsembleNet(self.n_members, X.shape[1], Y.shape[1], tuple(self.hidden),
                           self.seed)
        x_scale, y_scale = X.std(0), Y.std(0)
        for name, v in (("x_mean", X.mean(0)), ("x_scale", np.where(x_scale > 1e-12, x_scale,
                                                                    1.0)),
                        ("y_mean", Y.mean(0)), ("y_scale", np.where(y_scale > 1e-12, y_scale,
                                                                    1.0))):
            getattr(net, name).copy_(torch.as_tensor(v))
        return net.to(pick_device(self.device))

    def _train(self, net: _EnsembleNet, X: np.ndarray, Y: np.ndarray, lab: np.ndarray,
               tr: np.ndarray, val: np.ndarray, has_labels: bool) -> int:
        """AdamW with a cosine schedule; each member keeps its best validation state and stops
        with the others after `patience` epochs without improvement. Returns the epochs run."""
        dev = net.x_mean.device
        xs = (torch.as_tensor(X, device=dev) - net.x_mean) / net.x_scale
        ys = (torch.as_tensor(Y, device=dev) - net.y_mean) / net.y_scale
        ls = torch.as_tensor(lab, device=dev)
        opt = torch.optim.AdamW(net.parameters(), lr=self.lr, weight_decay=self.weight_decay)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=self.epochs,
                                                           eta_min=self.lr * 0.02)
        m = self.n_members
        tr_t = torch.as_tensor(tr, device=dev)
        val_t = torch.as_tensor(val, device=dev)
        best = torch.full((m,), float("inf"), device=dev)
        best_state = copy.deepcopy(net.state_dict())
        since = 0
        gen = torch.Generator(device="cpu").manual_seed(self.seed + 1)
        steps = max(1, len(tr) // self.batch_size)
        from tqdm.auto import tqdm
        bar = tqdm(range(self.epochs), desc="ensemble", unit="epoch", leave=False,
                   disable=True if self.progress is False else None)
        self.history_: list[float] = []
        n_epochs = 0
        for _ in bar:
            n_epochs += 1
            net.train()
            order = torch.stack([torch.randperm(len(tr), generator=gen) for _ in range(m)])
            order = tr_t[order.to(dev)]
            for s in range(steps):
                idx = order[:, s * self.batch_size:(s + 1) * self.batch_size]  # (M, B)
                loss = self._loss(net, xs[idx], ys[idx], ls[idx], has_labels).sum()
                opt.zero_grad(set_to_none=True)
                loss.backward()  # type: ignore[no-untyped-call]  # torch leaves it unannotated
                opt.step()
            sched.step()
            net.eval()
            with torch.no_grad():
                vl = self._loss(net, xs[val_t].expand(m, -1, -1), ys[val_t].expand(m, -1, -1),
                                ls[val_t].expand(m, -1), has_labels, score=True)
            improved = vl < best - 1e-4
            if improved.any():
                best = torch.where(improved, vl, best)
                for k, v in net.state_dict().items():
                    if v.dim() >= 1 and v.shape[0] == m and k.startswith(("layers", "head")):
                        best_state[k][improved] = v[improved].detach().clone()
                since = 0
            else:
                since += 1
            self.history_.append(float(vl.mean()))
            bar.set_postfix(val=f"{float(vl.mean()):.3f}")
            if since >= self.patience:
                break
        bar.close()
        net.load_state_dict(best_state)
        return n_epochs

    def _calibrate(self, X_val: np.ndarray, Y_val: np.ndarray,
                   lab_val: np.ndarray | None) -> None:
        """Scale the std so that the 90 % interval covers 90 % of the validation split; Platt-
        scale the classifier on it."""
        net = self.net_
        net.std_calibration.fill_(1.0)
        mu, sd = self._predict_scaled(X_val)
        z = np.abs(Y_val - mu) / np.maximum(sd, 1e-12)
        scale = np.quantile(z, 0.9, axis=0) / Z90
        net.std_calibration.copy_(torch.as_tensor(np.clip(scale, 0.2, 20.0), dtype=torch.float32))
        names = self.target_names or [f"target {j}" for j in range(len(scale))]
        log.info("ensemble: %d epochs; std scale for 90 %% coverage on the validation split: "
                 "%s", self.n_epochs_, ", ".join(f"{n} {v:.3g}" for n, v in zip(names, scale)))
        if lab_val is not None:
            a, b = platt_scaling(self._members(X_val)[3].mean(0), lab_val)
            net.proba_calibration.copy_(torch.tensor([a, b], dtype=torch.float32))

    def _loss(self, net: _EnsembleNet, x: torch.Tensor, y: torch.Tensor, lab: torch.Tensor,
              has_labels: bool, score: bool = False) -> torch.Tensor:
        """Per-member mean Gaussian NLL, or squared error with score=True (+ BCE with the
        positive class weighted by class_weight), shape (M,)."""
        mean, log_var, logit = net(x)
        if score:  # early-stopping score: standardized squared error (+ BCE)
            nll = ((y - mean) ** 2).mean(dim=(1, 2))
        else:
            nll = 0.5 * (log_var + (y - mean) ** 2 / log_var.exp()).mean(dim=(1, 2))
        if has_labels:
            weight = 1.0 + (self.class_weight - 1.0) * lab
            nll = nll + nn.functional.binary_cross_entropy_with_logits(
                logit, lab, weight=weight, reduction="none").mean(dim=1)
        return cast(torch.Tensor, nll)  # net(x) is Any to the type checker (nn.Module)

    # ---- prediction ----------------------------------------------------------------------
    SMALL_BATCH = 256  # rows up to which prediction runs in numpy (no torch dispatch/threads)

    def _members(self, X: npt.ArrayLike, chunk: int = 8192) -> _Members:
        """Member means, variances and probabilities (numpy, (M, n, t)), in row chunks."""
        X = np.asarray(X, dtype=np.float32)
        if len(X) <= self.SMALL_BATCH:
            return self._members_numpy(X)
        net = self.net_
        dev = net.x_mean.device
        x_all = torch.as_tensor(X, device=dev)
        outs: list[tuple[torch.Tensor, torch.Tensor, torch.Tensor]] = []
        with torch.inference_mode():
            for s in range(0, len(x_all), chunk):
                x = ((x_all[s:s + chunk] - net.x_mean) / net.x_scale).expand(
                    self.n_members, -1, -1)
                outs.append(net(x))
        mean, log_var, logit = (torch.cat(o, dim=1).cpu().numpy() for o in zip(*outs))
        return self._unscale(mean, log_var, logit)

    def _members_numpy(self, X: np.ndarray) -> _Members:
        """The same forward pass in numpy: a single query costs microseconds, not a torch
        dispatch per layer, and is not slowed by intra-op threads on a busy machine."""
        if getattr(self, "_np_", None) is None:
            sd = {k: v.detach().cpu().numpy() for k, v in self.net_.state_dict().items()}
            n_layers = len(self.net_.layers)
            self._np_ = (sd, [(sd[f"layers.{i}.weight"], sd[f"layers.{i}.bias"])
                              for i in range(n_layers)] + [(sd["head.weight"], sd["head.bias"])])
        sd, layers = cast("_NumpyWeights", self._np_)  # made just above when missing
        h = ((X - sd["x_mean"]) / sd["x_scale"])[None]
        for w, b in layers[:-1]:
            h = h @ w + b
            with np.errstate(over="ignore"):  # exp(-h) = inf gives the right limit, -0
                h = h / (1 + np.exp(-h))  # SiLU
        out = h @ layers[-1][0] + layers[-1][1]
        t = self.n_targets_
        return self._unscale(out[..., :t], np.clip(out[..., t:2 * t], -12.0, 6.0),
                             out[..., 2 * t])

    def _unscale(self, mean: np.ndarray, log_var: np.ndarray,
                 logit: np.ndarray) -> _Members:
        """(means, variances, member probabilities, member logits), all (M, n[, t])."""
        net = self.net_
        ys = net.y_scale.cpu().numpy()
        ym = net.y_mean.cpu().numpy()
        logit = logit.astype(float)
        return ((mean * ys + ym).astype(float), (np.exp(log_var) * ys**2).astype(float),
                expit(logit), logit)

    def _predict_scaled(self, X: npt.ArrayLike,
                        members: _Members | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(mean, calibrated std) of the members' mixture (`members`: _members(X) already)."""
        mean, var, _, _ = self._members(X) if members is None else members
        total = var.mean(0) + mean.var(0)
        return mean.mean(0), np.sqrt(total) * self.net_.std_calibration.cpu().numpy()

    def _proba(self, logit: np.ndarray) -> np.ndarray:
        """Platt-calibrated P(label = 1) of the members' logits (M, n)."""
        a, b = self.net_.proba_calibration.cpu().numpy().astype(float)
        return cast(np.ndarray, 1 / (1 + np.exp(-(a * logit.mean(0) + b))))

    @overload
    def predict(self, X: npt.ArrayLike, return_std: Literal[False] = ...) -> np.ndarray: ...
    @overload
    def predict(self, X: npt.ArrayLike, return_std: Literal[True]) -> _MeanStd: ...
    @overload
    def predict(self, X: npt.ArrayLike, return_std: bool) -> np.ndarray | _MeanStd: ...

    def predict(self, X: npt.ArrayLike,
                return_std: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """The mixture's mean (and calibrated standard deviation) of each target.

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).
        return_std : bool
            Also return the standard deviation.

        Returns
        -------
        numpy.ndarray or tuple of numpy.ndarray
            The mean (n, t), or (mean, std) when `return_std`.
        """
        mu, sd = self._predict_scaled(X)
        return (mu, sd) if return_std else mu

    def predict_with_proba(self, X: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(mean, std, P(label = 1)) from one forward pass (predict(return_std=True) and
        predict_proba together run the members twice).

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).

        Returns
        -------
        tuple of numpy.ndarray
            mean (n, t), std (n, t) and P(label = 1) (n,).

        Raises
        ------
        RegistryError
            The ensemble was fitted without labels (as `predict_proba`).
        """
        if not self.has_labels_:
            raise RegistryError("this ensemble was fitted without labels")
        members = self._members(X)
        return (*self._predict_scaled(X, members), self._proba(members[3]))

    def predict_proba(self, X: npt.ArrayLike) -> np.ndarray:
        """P(label = 1): the members' mean logit, Platt-calibrated on the validation split.

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).

        Returns
        -------
        numpy.ndarray
            Probabilities, shape (n,).

        Raises
        ------
        RegistryError
            The ensemble was fitted without labels.
        """
        if not self.has_labels_:
            raise RegistryError("this ensemble was fitted without labels")
        return self._proba(self._members(X)[3])

    def sample(self, X: npt.ArrayLike, n_samples: int, rng: np.random.Generator) -> np.ndarray:
        """(S, n, t) draws of the calibrated predictive distribution: a member, then a Gaussian
        with its variance; deviations from the ensemble mean scaled by the calibration, so the
        draws' spread is the calibrated std (correlated across targets through the member).

        Parameters
        ----------
        X : array_like
            Inputs, shape (n, d).
        n_samples : int
            Draws S per input.
        rng : numpy.random.Generator
            The random source.

        Returns
        -------
        numpy.ndarray
            Shape (S, n, t).
        """
        mean, var, _, _ = self._members(X)
        scale = self.net_.std_calibration.cpu().numpy().astype(float)
        mu = mean.mean(0)
        m = rng.integers(0, mean.shape[0], size=(n_samples, mean.shape[1]))
        rows = np.arange(mean.shape[1])
        z = rng.standard_normal((n_samples, *mu.shape))
        return cast(np.ndarray, mu + scale * (mean[m, rows] - mu + np.sqrt(var[m, rows]) * z))

    # ---- persistence ---------------------------------------------------------------------
    def save(self, folder: Path | str) -> tuple[list[str], dict[str, Any]]:
        """weights.pt (tensors only, read back with weights_only=True) + hyperparameters.

        Parameters
        ----------
        folder : pathlib.Path or str
            A version folder (must exist).

        Returns
        -------
        tuple of (list of str, dict)
            ["weights.pt"] and `hyperparameters` (for model.json).
        """
        from pathlib import Path

        torch.save(self.state_dict(), Path(folder) / "weights.pt")
        return ["weights.pt"], self.hyperparameters()

    @classmethod
    def load(cls, folder: Path | str, hyperparameters: dict[str, Any],
             device: str = "auto") -> MLPEnsemble:
        """Read weights.pt of a version folder (tensors only) and rebuild the ensemble.

        Parameters
        ----------
        folder : pathlib.Path or str
            The version folder.
        hyperparameters : dict
            What `hyperparameters` returned (from model.json).
        device : str
            Where it runs: "auto", "cpu" or "cuda".

        Returns
        -------
        MLPEnsemble
            The fitted ensemble (`from_state`).

        Raises
        ------
        RegistryError
            Sizes out of range, or tensors that do not match them.
        """
        from pathlib import Path

        state = torch.load(Path(folder) / "weights.pt", map_location="cpu", weights_only=True)
        return cls.from_state(hyperparameters, state, device=device)

    def hyperparameters(self) -> dict[str, Any]:
        """The constructor's arguments (less progress) with the fitted sizes, for model.json.

        Returns
        -------
        dict
            get_params() plus hidden (a list), n_features_in, n_targets, has_labels and n_epochs.
        """
        params = {k: v for k, v in self.get_params().items() if k != "progress"}
        return {**params, "hidden": list(self.hidden),
                "n_features_in": self.n_features_in_, "n_targets": self.n_targets_,
                "has_labels": self.has_labels_, "n_epochs": self.n_epochs_}

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The network's tensors (weights, scalers, calibrations), on the CPU.

        Returns
        -------
        dict of str to torch.Tensor
            What weights.pt holds.
        """
        return {k: v.detach().cpu() for k, v in self.net_.state_dict().items()}

    @classmethod
    def from_state(cls, hyper: dict[str, Any], state: dict[str, torch.Tensor],
                   device: str = "auto") -> MLPEnsemble:
        """Rebuild a fitted ensemble from `hyperparameters` and `state_dict`, the sizes checked
        before anything is allocated.

        Parameters
        ----------
        hyper : dict
            What `hyperparameters` returned.
        state : dict of str to torch.Tensor
            What `state_dict` returned.
        device : str
            Where it runs: "auto", "cpu" or "cuda".

        Returns
        -------
        MLPEnsemble
            The fitted ensemble.

        Raises
        ------
        RegistryError
            Sizes out of range, or tensors of other shapes (`check_architecture`).
        InvalidOptionError
            A device this machine does not have.
        """
        check_architecture(hyper, state)  # model.json's sizes, before anything is allocated
        keys = ("n_members", "hidden", "epochs", "batch_size", "lr", "weight_decay", "patience",
                "val_fraction", "class_weight", "seed")
        est = cls(**{k: hyper[k] for k in keys}, device=device)
        net = _EnsembleNet(est.n_members, hyper["n_features_in"], hyper["n_targets"],
                           est.hidden, est.seed)
        state = dict(state)
        state.setdefault("proba_calibration", torch.tensor([1.0, 0.0]))  # older versions
        net.load_state_dict(state)  # strict: a shape or key mismatch raises
        net.to(pick_device(device)).eval()
        est.net_ = net
        est._np_ = None
        est.n_features_in_ = hyper["n_features_in"]
        est.n_targets_ = hyper["n_targets"]
        est.has_labels_ = hyper["has_labels"]
        est.n_epochs_ = hyper.get("n_epochs", 0)
        return est


__all__ = ["pick_device", "platt_scaling", "MLPEnsemble"]
