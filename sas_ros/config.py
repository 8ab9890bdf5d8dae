"""SAC-discrete's settings and presets, the headless trainer's (TrainConfig), and shared checks of configuration
mappings (ROS-free, torch-free)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from sas_ros.errors import ConfigError, TrainingStoppedError
from sas_ros.settings import param, with_preset


SAC_PRESETS: dict[str, dict[str, Any]] = {
    "sparse_maze": {"target_entropy_scale": 0.2, "initial_alpha": 0.05, "updates_per_transition": 8,
                    "hidden": (128, 128)},
}
"""Named changes of :class:`SacConfig`'s defaults (``SacConfig.from_preset``, the learner's and the
train command's ``preset``). ``sparse_maze``: the settings that learn the sparse mazes (results/README.md, "Choosing the SAC-discrete settings"); with 0.98·log|V| the
temperature grows until the entropy bonus of staying alive outweighs the terminal reward."""


def reject_unknown_keys(values: Mapping[str, Any], config_cls: type[Any], what: str) -> None:
    """Raise :class:`ConfigError` naming every key of ``values`` that is no field of ``config_cls``.

    Example:
        >>> reject_unknown_keys({"gama": 0.9}, SacConfig, "SAC")  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        sas_ros.errors.ConfigError: unknown SAC key(s) ['gama']; known: [...]
    """
    known = {field.name for field in dataclasses.fields(config_cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        msg = f"unknown {what} key(s) {unknown}; known: {sorted(known)}"
        raise ConfigError(msg)


MATMUL_DTYPE_NAMES = ("float32", "bfloat16")
"""The training matmul precisions SacConfig accepts (sas_ros.rl.sac_discrete maps them to torch dtypes)."""
MATMUL_BACKEND_NAMES = ("auto", "torch", "onednn")
"""The training matmul kernels SacConfig accepts (:func:`sas_ros.rl.sac_discrete.onednn_matmuls` resolves auto)."""


@dataclass(frozen=True)
class SacConfig:
    """Hyperparameters of SAC-discrete. Defaults are the Subwords-as-Skills paper's where it states them.

    The target entropy's scale: 0.98 is Christodoulou (2019), "Soft Actor-Critic for Discrete Action
    Settings", §4 (CleanRL's sac_atari uses 0.89); the Subwords-as-Skills paper uses −log|V| (Appendix E),
    below any policy's entropy, so its temperature only decreases. bfloat16 matmuls keep weights, optimiser
    state and losses float32; on CPUs with AMX (Sapphire Rapids) they are about 5× faster, at bfloat16's
    8-bit mantissa in activations and gradients. :data:`SAC_PRESETS` names other defaults.
    """

    gamma: float = param(0.99, "discount per primitive step (a skill of L steps bootstraps with gamma^L)")
    lr: float = param(3e-4, "Adam learning rate (actor, critics, temperature)")
    tau: float = param(0.005, "Polyak factor of the target critics")
    batch_size: int = param(256, "transitions per update")
    hidden: tuple[int, ...] = param((256, 256, 256, 256), "hidden widths of actor and critics")
    target_entropy_scale: float = param(
        0.98, "target entropy = scale * log|V|, scale in [-1, 1] (0.98: Christodoulou 2019; -1: the paper)")
    initial_alpha: float = param(1.0, "temperature before the first update")
    autotune: bool = param(True, "tune the temperature toward the target entropy; false keeps initial_alpha")
    buffer_size: int = param(1_000_000, "replay capacity in transitions")
    learning_starts: int = param(
        1_000, "transitions before the first update (the headless trainer draws skills uniformly until then)")
    updates_per_transition: int = param(1, "gradient updates per received transition")
    target_update_interval: int = param(1, "updates between Polyak steps of the target critics")
    device: str = param("cpu", "torch device ('cpu', 'cuda')")
    matmul_dtype: str = param(
        "float32", "training matmul precision: 'float32' or 'bfloat16' (CPUs with AMX or AVX512-BF16, GPUs; "
                   "elsewhere emulated, far slower)", choices=MATMUL_DTYPE_NAMES)
    matmul_backend: str = param(
        "auto", "training matmul kernels on a CPU: 'torch' (its BLAS, MKL on x86), 'onednn', or 'auto': oneDNN on a "
                "CPU with AVX-512 that is not Intel's, where MKL runs AVX2 code, else torch", choices=MATMUL_BACKEND_NAMES)
    authors_release_returns: bool = param(False, "undiscounted skill reward sum + fixed gamma (authors' release)")

    def __post_init__(self) -> None:
        checks = [
            (0.0 <= self.gamma <= 1.0, f"gamma must be in [0, 1], got {self.gamma}"),
            (self.lr > 0.0, f"lr must be > 0, got {self.lr}"),
            (0.0 < self.tau <= 1.0, f"tau must be in (0, 1], got {self.tau}"),
            (self.batch_size >= 1, f"batch_size must be >= 1, got {self.batch_size}"),
            (len(self.hidden) >= 1 and all(int(h) >= 1 for h in self.hidden),
             f"hidden must be one or more positive widths, got {self.hidden}"),
            (-1.0 <= self.target_entropy_scale <= 1.0,
             f"target_entropy_scale must be in [-1, 1], got {self.target_entropy_scale}"),
            (self.initial_alpha > 0.0, f"initial_alpha must be > 0, got {self.initial_alpha}"),
            (self.buffer_size >= 1, f"buffer_size must be >= 1, got {self.buffer_size}"),
            (self.learning_starts >= 0, f"learning_starts must be >= 0, got {self.learning_starts}"),
            (self.updates_per_transition >= 0,
             f"updates_per_transition must be >= 0, got {self.updates_per_transition}"),
            (self.target_update_interval >= 1,
             f"target_update_interval must be >= 1, got {self.target_update_interval}"),
            (self.matmul_dtype in MATMUL_DTYPE_NAMES,
             f"matmul_dtype must be one of {sorted(MATMUL_DTYPE_NAMES)}, got {self.matmul_dtype!r}"),
            (self.matmul_backend in MATMUL_BACKEND_NAMES,
             f"matmul_backend must be one of {list(MATMUL_BACKEND_NAMES)}, got {self.matmul_backend!r}"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ConfigError(msg)
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))
        if self.device == "cpu":
            return
        import torch  # noqa: PLC0415 - only to check another device: node parameters and the grid read this without torch

        try:
            torch.device(self.device)
        except (RuntimeError, TypeError) as err:
            msg = f"device {self.device!r} is not a torch device"
            raise ConfigError(msg) from err

    def to_dict(self) -> dict[str, Any]:
        """Plain values (the hidden tuple as a list), e.g. for checkpoints and logs."""
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SacConfig:
        """Build from a parameter mapping; unknown keys raise ConfigError."""
        reject_unknown_keys(values, cls, "SAC")
        kwargs = dict(values)
        if "hidden" in kwargs:
            kwargs["hidden"] = tuple(kwargs["hidden"])
        return cls(**kwargs)

    @classmethod
    def from_preset(cls, name: str | None, **changes: Any) -> SacConfig:  # noqa: ANN401
        """The preset ``name`` of :data:`SAC_PRESETS` (None: the defaults), with ``changes`` over it."""
        return with_preset(cls, SAC_PRESETS, name, **changes)


def run_stamp() -> str:
    """The UTC time that names a run's folder, ``runs/<stamp>/`` (``20261217-223459``)."""
    return time.strftime("%Y%m%d-%H%M%S", time.gmtime())


@dataclass(frozen=True)
class TrainConfig:
    """What the headless trainer runs and records."""

    total_steps: int = param(1_000_000, "budget in primitive env steps")
    max_wall_s: float | None = param(
        None, "also stop once training took this many seconds of wall time, resumed runs' time included (an "
              "equal-compute budget; the steps reached are reported)", off="no limit")
    eval_every: int = param(10_000, "primitive steps between deterministic evaluations (also at the end)")
    eval_episodes: int = param(10, "episodes per evaluation")
    final_eval_episodes: int | None = param(None, "episodes of the evaluation at the end of the budget",
                                            off="eval_episodes")
    checkpoint_every: int | None = param(50_000, "primitive steps between checkpoints (also at the end)",
                                         off="only at the end")
    checkpoint_minutes: float | None = param(
        5.0, "also checkpoint after this much wall time since the last one (bounds what a kill loses)", off="off")
    stop_file: str | None = param(None, "once this file exists, checkpoint and stop (resuming goes on from there)",
                                  off="never")
    seed: int = param(0, "seeds the agent, the replay sampler, exploration and the environments' resets")
    log_dir: str = param("runs/sas", "where progress.csv, TensorBoard events and checkpoint.pt go")
    log_every_updates: int = param(100, "updates between TensorBoard loss scalars")
    progress_bar: bool = param(True, "show a tqdm bar over primitive steps")
    tensorboard: bool = param(True, "write TensorBoard events next to the CSV")

    @property
    def first_checkpoint_step(self) -> int:
        """The step of the first periodic checkpoint (past the budget without ``checkpoint_every``)."""
        return self.total_steps + 1 if self.checkpoint_every is None else self.checkpoint_every

    def checkpoint_overdue(self, seconds_since_last: float) -> bool:
        """Whether ``checkpoint_minutes`` have passed since the last checkpoint (never when None)."""
        return self.checkpoint_minutes is not None and seconds_since_last >= self.checkpoint_minutes * 60.0

    def stop_requested(self) -> bool:
        """Whether ``stop_file`` exists."""
        return self.stop_file is not None and Path(self.stop_file).exists()

    def stopped(self, step: int) -> TrainingStoppedError:
        """The error that ends a run stopped on request at the checkpoint of ``step``."""
        return TrainingStoppedError(f"stopped at the checkpoint of step {step:,} ({self.stop_file} exists); "
                                    "resuming goes on from it")

    def out_of_time(self, wall_s: float) -> bool:
        """Whether ``wall_s`` of training (resumed runs' included) reached ``max_wall_s``."""
        return self.max_wall_s is not None and wall_s >= self.max_wall_s

    def __post_init__(self) -> None:
        for name in ("total_steps", "eval_every", "eval_episodes", "log_every_updates"):
            if getattr(self, name) < 1:
                msg = f"{name} must be >= 1, got {getattr(self, name)}"
                raise ConfigError(msg)
        if self.max_wall_s is not None and not self.max_wall_s > 0:
            msg = f"max_wall_s must be > 0, got {self.max_wall_s}"
            raise ConfigError(msg)
        if self.final_eval_episodes is not None and self.final_eval_episodes < 1:
            msg = f"final_eval_episodes must be >= 1, got {self.final_eval_episodes}"
            raise ConfigError(msg)
        if self.checkpoint_every is not None and self.checkpoint_every < 1:
            msg = f"checkpoint_every must be >= 1 (None: only at the end), got {self.checkpoint_every}"
            raise ConfigError(msg)
        if self.checkpoint_minutes is not None and not self.checkpoint_minutes > 0:
            msg = f"checkpoint_minutes must be > 0 (None: off), got {self.checkpoint_minutes}"
            raise ConfigError(msg)
