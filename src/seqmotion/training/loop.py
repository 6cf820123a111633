"""The loop every training stage shares, and the model folder it trains into.

:class:`TrainingLoop` runs optimiser steps over a dataset, one epoch at a time, and owns
everything that is the same for every stage:

* **resume after a kill**: ``state/<stage>_latest.pt`` holds the weights, optimiser, grad
  scaler, RNG states, the step / epoch / batch-in-epoch counters and the stage's own
  counters (``extra``, e.g. the curriculum). It is written atomically every
  ``checkpoint_every`` steps, when ``max_steps`` stops a run and at every epoch end. The order
  of batches is a function of (seed, epoch) alone, so a resumed run skips the batches it
  already did and continues bit for bit as if it had never stopped (on CPU);
* a tqdm progress bar on stderr (rank 0), a CSV log per stage (``logs/<stage>_train.csv``
  and ``logs/<stage>_val.csv``) and optionally TensorBoard (``logs/tensorboard/<stage>``);
* mixed precision on CUDA only (``torch.autocast`` float16 + ``GradScaler``);
* data-parallel training under ``torchrun``: DistributedDataParallel and a
  :class:`~torch.utils.data.DistributedSampler` shard; only rank 0 writes files.

Validation runs in a forked RNG seeded with the training seed, so it sees the same noise each
time and does not shift the training RNG stream (a resumed run would otherwise diverge).

:func:`run_epoch_stage` drives it for the epoch-based stages; the folder it trains into is
:mod:`seqmotion.training.run_folder`'s.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch import nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DataLoader, Dataset, DistributedSampler
from tqdm import tqdm

from seqmotion.errors import CheckpointError
from seqmotion.modelio.checkpoint import load_training_state, save_training_state
from seqmotion.training.config import StageTrainConfig
from seqmotion.training.csvlog import MetricsLog
from seqmotion.training.distributed import Runtime
from seqmotion.training.run_folder import LOG_DIR, STATE_DIR, StageResult, reset_stage_files, write_stage_record

log = logging.getLogger(__name__)

_STATE_FORMAT = 1

TrainStep = Callable[[nn.Module, Any], tuple[torch.Tensor, dict[str, float]]]
"""(network, batch) -> (loss to backpropagate, float metrics of the batch)."""
EvalStep = Callable[[nn.Module, Any], dict[str, float]]
"""(model, batch) -> float metrics of the batch (means over its items), one of them ``loss``."""


def batch_size_of(batch: Any) -> int:
    """Number of items in a collated batch (a tensor's first dim, or ``len``)."""
    return int(batch.shape[0]) if isinstance(batch, torch.Tensor) else len(batch)


# Settings a resume may change: how long and how verbosely to run, and where. Any other
# (learning rate, batch size, window, ...) changes the recipe half-way and is refused.
_RESUMABLE_SETTINGS = frozenset({"max_steps", "epochs", "progress", "log_every", "checkpoint_every", "eval_every",
                                 "val_max_batches", "device", "workers", "max_sub_epochs", "final_stage_sub_epochs"})


def _changed_recipe(saved: Mapping[str, Any] | None, current: Mapping[str, Any]) -> list[str]:
    """``name: old -> new`` for every recipe setting that differs (none for a state without them)."""
    if not saved:
        return []
    return [f"{name}: {saved[name]!r} -> {current.get(name)!r}" for name in sorted(saved)
            if name not in _RESUMABLE_SETTINGS and name != "seed" and saved[name] != current.get(name)]


# Key of the running epoch sums in the resume state (``LoopState.extra``).
_EPOCH_TOTALS_KEY = "epoch_totals"


@dataclasses.dataclass
class LoopState:
    """Counters that a checkpoint saves; ``extra`` is the stage's own (plain numbers, containers, tensors)."""

    step: int = 0
    epoch: int = 0  # epochs completed
    batch_in_epoch: int = 0  # batches of the current epoch already trained
    elapsed_s: float = 0.0
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True)
class EpochResult:
    """What one :meth:`TrainingLoop.train_epoch` call did: mean metrics, and whether the epoch is done."""

    metrics: dict[str, float]
    steps: int
    completed: bool


class TrainingLoop:
    """Optimiser steps, checkpoints, logs and validation of one stage (see the module docstring).

    ``clip_groups`` are the parameter groups whose gradient norm is clipped separately to
    ``config.grad_clip`` (default: all trainable parameters together). ``save_weights`` writes
    the stage's weights file; it is called with every checkpoint, on rank 0.
    """

    def __init__(self, *, stage: str, model: nn.Module, optimizer: torch.optim.Optimizer,
                 config: StageTrainConfig, runtime: Runtime, run_dir: Path, train_step: TrainStep,
                 eval_step: EvalStep, save_weights: Callable[[], None],
                 clip_groups: Sequence[Sequence[nn.Parameter]] | None = None, tensorboard: bool = False,
                 before_step: Callable[[int], None] | None = None) -> None:
        self.stage = stage
        self.model = model
        self.optimizer = optimizer
        self.config = config
        self.runtime = runtime
        self.run_dir = Path(run_dir)
        self.train_step_fn = train_step
        self.eval_step_fn = eval_step
        self.save_weights_fn = save_weights
        self.before_step_fn = before_step
        trainable = [p for p in model.parameters() if p.requires_grad]
        self.clip_groups = [list(g) for g in clip_groups] if clip_groups is not None else [trainable]
        self.network: nn.Module = model
        if runtime.distributed:
            device_ids = [runtime.device.index] if runtime.device.type == "cuda" else None
            self.network = DistributedDataParallel(model, device_ids=device_ids)
        self.scaler = torch.amp.GradScaler("cuda", enabled=runtime.use_amp)
        self.state = LoopState()
        self._session_start = time.perf_counter()
        self._elapsed_at_start = 0.0
        self.train_log: MetricsLog | None = None
        self.val_log: MetricsLog | None = None
        if runtime.is_main:
            logs = self.run_dir / LOG_DIR
            board = logs / "tensorboard" / stage if tensorboard else None
            self.train_log = MetricsLog(logs / f"{stage}_train.csv", board)
            self.val_log = MetricsLog(logs / f"{stage}_val.csv", board)

    # Paths ---------------------------------------------------------------------------------

    @property
    def state_path(self) -> Path:
        return self.run_dir / STATE_DIR / f"{self.stage}_latest.pt"

    @property
    def reached_max_steps(self) -> bool:
        return self.config.max_steps is not None and self.state.step >= self.config.max_steps

    @property
    def elapsed_s(self) -> float:
        """Training wall time over all sessions of this stage (resumes included)."""
        return self._elapsed_at_start + time.perf_counter() - self._session_start

    # Resume --------------------------------------------------------------------------------

    def resume(self) -> bool:
        """Load ``state/<stage>_latest.pt`` if it exists; True when training continues from it."""
        if not self.state_path.exists():
            return False
        saved = load_training_state(self.state_path)
        if not isinstance(saved, dict) or saved.get("format") != _STATE_FORMAT or saved.get("stage") != self.stage:
            raise CheckpointError(f"{self.state_path} is not a {self.stage} training state of this seqmotion")
        try:
            self.model.load_state_dict(saved["model"])
            self.optimizer.load_state_dict(saved["optimizer"])
        except (KeyError, RuntimeError, ValueError) as exc:
            raise CheckpointError(
                f"cannot resume from {self.state_path} (it was written for another model or optimiser): {exc}; "
                "pass --no-resume to start over"
            ) from exc
        # A state saved before the seed was recorded has none: it resumes as before.
        if saved.get("seed", self.config.seed) != self.config.seed:
            raise CheckpointError(
                f"{self.state_path} was trained with --seed {saved['seed']}, not {self.config.seed}: resume with "
                "the same seed, or pass --force-new (--no-resume) to start over"
            )
        changed = _changed_recipe(saved.get("train_config"), self.config.to_dict())
        if changed:
            raise CheckpointError(
                f"{self.state_path} was trained with other settings ({', '.join(changed)}): resume with the same "
                "ones, or pass --force-new (--no-resume) to start over"
            )
        self.scaler.load_state_dict(saved["scaler"])
        counters = saved["counters"]
        self.state = LoopState(step=int(counters["step"]), epoch=int(counters["epoch"]),
                               batch_in_epoch=int(counters["batch_in_epoch"]),
                               elapsed_s=float(counters["elapsed_s"]), extra=dict(saved["extra"]))
        self._elapsed_at_start = self.state.elapsed_s
        self._session_start = time.perf_counter()
        if self.runtime.is_main:
            for metrics_log in (self.train_log, self.val_log):
                if metrics_log is not None:
                    metrics_log.truncate_after(self.state.step)
            torch.set_rng_state(saved["rng_cpu"])
            if self.runtime.device.type == "cuda" and "rng_cuda" in saved:
                torch.cuda.set_rng_state(saved["rng_cuda"], self.runtime.device)
        else:
            # Only rank 0's RNG is saved; other ranks get a fresh stream of their own.
            torch.manual_seed(self.config.seed + 7919 * self.runtime.rank + self.state.step)
        log.info("resumed %s from %s at step %d (epoch %d, batch %d)", self.stage, self.state_path,
                 self.state.step, self.state.epoch, self.state.batch_in_epoch)
        return True

    def checkpoint(self) -> None:
        """Write the resume state and the stage's weights (rank 0, atomically)."""
        if not self.runtime.is_main:
            return
        self.state.elapsed_s = self.elapsed_s
        saved: dict[str, Any] = {
            "format": _STATE_FORMAT,
            "stage": self.stage,
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "scaler": self.scaler.state_dict(),
            "rng_cpu": torch.get_rng_state(),
            "counters": {"step": self.state.step, "epoch": self.state.epoch,
                         "batch_in_epoch": self.state.batch_in_epoch, "elapsed_s": self.state.elapsed_s},
            "extra": dict(self.state.extra),
            "seed": self.config.seed,
            "train_config": self.config.to_dict(),
        }
        if self.runtime.device.type == "cuda":
            saved["rng_cuda"] = torch.cuda.get_rng_state(self.runtime.device)
        save_training_state(self.state_path, saved)
        self.save_weights_fn()

    # Training ------------------------------------------------------------------------------

    def epoch_batches(self, num_items: int, max_batches: int | None = None) -> list[list[int]]:
        """This rank's batches of the current epoch: a (seed, epoch) shuffle, sharded over ranks.

        The last partial batch is dropped (T2M's ``drop_last``) unless it is the only one.
        """
        if num_items == 0:
            return []
        sampler = DistributedSampler(range(num_items), num_replicas=self.runtime.world_size, rank=self.runtime.rank,
                                     shuffle=True, seed=self.config.seed, drop_last=True)
        sampler.set_epoch(self.state.epoch)
        indices = list(sampler)
        size = self.config.batch_size
        batches = [indices[i : i + size] for i in range(0, len(indices), size)]
        if len(batches) > 1 and len(batches[-1]) < size:
            batches.pop()
        return batches[:max_batches] if max_batches is not None else batches

    def train_epoch(self, dataset: Dataset, collate: Callable[[list], Any], *, max_batches: int | None = None,
                    description: str = "", validation: tuple[Dataset, Callable[[list], Any]] | None = None,
                    ) -> EpochResult:
        """Train the rest of the current epoch (from ``state.batch_in_epoch``) or until ``max_steps``.

        Does not end the epoch: call :meth:`finish_epoch` after any validation the stage does at
        the epoch's end. ``validation`` is used for the extra ``eval_every`` validations.
        """
        batches = self.epoch_batches(len(dataset), max_batches)
        start = min(self.state.batch_in_epoch, len(batches))
        loader = DataLoader(
            dataset, batch_sampler=batches[start:], collate_fn=collate, num_workers=self.config.workers,
            # An own generator: creating the iterator must not draw from the global RNG.
            generator=torch.Generator().manual_seed(self.config.seed),
        )
        bar = tqdm(total=len(batches), initial=start, desc=description or self.stage, unit="step",
                   file=sys.stderr, leave=False, disable=not (self.runtime.is_main and self.config.progress))
        # A resumed epoch carries on the sums of the steps done before the kill, so the epoch's
        # means cover all of it (they are checkpointed with the state, see _carry_epoch_totals).
        carried = self.state.extra.get(_EPOCH_TOTALS_KEY) if start > 0 else None
        totals: dict[str, float] = dict(carried["sums"]) if carried else {}
        steps = int(carried["steps"]) if carried else 0
        window: dict[str, float] = {}
        window_steps = 0
        window_start = time.perf_counter()
        self.model.train()
        try:
            for batch in loader:
                if self.reached_max_steps:
                    break
                metrics = self._optimizer_step(batch)
                self.state.step += 1
                self.state.batch_in_epoch += 1
                steps += 1
                window_steps += 1
                for key, value in metrics.items():
                    totals[key] = totals.get(key, 0.0) + value
                    window[key] = window.get(key, 0.0) + value
                bar.update(1)
                bar.set_postfix(loss=f"{metrics.get('loss', float('nan')):.4f}")
                if self.state.step % self.config.log_every == 0:
                    seconds = time.perf_counter() - window_start
                    self._log_train({k: v / window_steps for k, v in window.items()}, window_steps / seconds)
                    window, window_steps, window_start = {}, 0, time.perf_counter()
                if validation is not None and self.config.eval_every and self.state.step % self.config.eval_every == 0:
                    self.log_validation(self.evaluate(*validation))
                if self.state.step % self.config.checkpoint_every == 0:
                    self._carry_epoch_totals(totals, steps)
                    self.checkpoint()
        finally:
            bar.close()
        completed = self.state.batch_in_epoch >= len(batches)
        if not completed:
            self._carry_epoch_totals(totals, steps)
            self.checkpoint()  # stopped by max_steps: keep the exact position for a resume
        return EpochResult(metrics={k: v / steps for k, v in totals.items()} if steps else {}, steps=steps,
                           completed=completed)

    def _carry_epoch_totals(self, totals: Mapping[str, float], steps: int) -> None:
        self.state.extra[_EPOCH_TOTALS_KEY] = {"steps": steps, "sums": dict(totals)}

    def finish_epoch(self, extra: Mapping[str, Any] | None = None) -> None:
        """End the current epoch (counters and the stage's ``extra``) and checkpoint."""
        self.state.epoch += 1
        self.state.batch_in_epoch = 0
        if extra is not None:
            self.state.extra = dict(extra)
        self.state.extra.pop(_EPOCH_TOTALS_KEY, None)
        self.checkpoint()

    def _optimizer_step(self, batch: Any) -> dict[str, float]:
        amp = self.runtime.use_amp
        if self.before_step_fn is not None:
            self.before_step_fn(self.state.step)
        with torch.autocast(device_type="cuda", dtype=torch.float16, enabled=amp):
            loss, metrics = self.train_step_fn(self.network, batch)
        self.optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(loss).backward()
        if amp:
            self.scaler.unscale_(self.optimizer)
        norms = [torch.nn.utils.clip_grad_norm_(group, self.config.grad_clip or math.inf) for group in self.clip_groups
                 if group]
        if amp:
            self.scaler.step(self.optimizer)  # skips the update itself when a gradient is inf / NaN
            self.scaler.update()
        elif all(bool(torch.isfinite(n)) for n in norms):
            self.optimizer.step()
        else:
            # Every rank sees the same all-reduced gradients, so they all skip together.
            log.warning("%s step %d: non-finite gradient, update skipped", self.stage, self.state.step + 1)
        return metrics

    # Validation ----------------------------------------------------------------------------

    @torch.no_grad()
    def evaluate(self, dataset: Dataset, collate: Callable[[list], Any], max_batches: int | None = None,
                 ) -> dict[str, float]:
        """Item-weighted mean metrics over (the first ``max_batches`` batches of) ``dataset``, all ranks together."""
        limit = self.config.val_max_batches if max_batches is None else max_batches
        count = len(dataset)
        if limit is not None:
            count = min(count, limit * self.config.batch_size * self.runtime.world_size)
        indices = list(range(self.runtime.rank, count, self.runtime.world_size))
        size = self.config.batch_size
        batches = [indices[i : i + size] for i in range(0, len(indices), size)]
        sums: dict[str, float] = {}
        items = 0
        devices = [self.runtime.device] if self.runtime.device.type == "cuda" else []
        self.model.eval()
        try:
            with torch.random.fork_rng(devices=devices):
                torch.manual_seed(self.config.seed)
                for batch in DataLoader(dataset, batch_sampler=batches, collate_fn=collate, num_workers=0):
                    with torch.autocast(device_type="cuda", dtype=torch.float16, enabled=self.runtime.use_amp):
                        metrics = self.eval_step_fn(self.model, batch)
                    weight = batch_size_of(batch)
                    items += weight
                    for key, value in metrics.items():
                        sums[key] = sums.get(key, 0.0) + value * weight
        finally:
            self.model.train()
        keys = sorted(sums)
        if self.runtime.distributed:
            # A rank whose shard was empty has no keys; agree on the union first.
            gathered: list[list[str] | None] = [None] * self.runtime.world_size
            dist.all_gather_object(gathered, keys)
            keys = sorted({k for rank_keys in gathered for k in rank_keys or ()})
            totals = torch.tensor([*(sums.get(k, 0.0) for k in keys), float(items)], dtype=torch.float64,
                                  device=self.runtime.device)
            dist.all_reduce(totals)
            sums = dict(zip(keys, totals[:-1].tolist(), strict=True))
            items = int(totals[-1].item())
        if items == 0:
            return {}
        return {f"val_{k}": sums[k] / items for k in keys}

    # Logs ----------------------------------------------------------------------------------

    def _log_train(self, metrics: Mapping[str, float], steps_per_s: float) -> None:
        if self.train_log is None:
            return
        row: dict[str, float | int | str] = {"step": self.state.step, "epoch": self.state.epoch,
                                             "lr": self.optimizer.param_groups[0]["lr"],
                                             "steps_per_s": round(steps_per_s, 4)}
        row.update(metrics)
        self.train_log.write(row, step=self.state.step)

    def log_validation(self, metrics: Mapping[str, float],
                       columns: Mapping[str, float | int | str] | None = None) -> None:
        """One row of the validation log (rank 0); ``columns`` are stage-specific fields put first."""
        if self.val_log is None or not metrics:
            return
        row: dict[str, float | int | str] = {"step": self.state.step, "epoch": self.state.epoch, **(columns or {})}
        row.update(metrics)
        self.val_log.write(row, step=self.state.step)
        log.info("%s step %d: %s", self.stage, self.state.step,
                 ", ".join(f"{k} {v:.4f}" for k, v in metrics.items()))

    def close(self) -> None:
        for metrics_log in (self.train_log, self.val_log):
            if metrics_log is not None:
                metrics_log.close()



def train_epochs(loop: TrainingLoop, train_set: Dataset, val_set: Dataset, collate: Callable[[list], Any],
                 epochs: int | None, description: str) -> dict[str, float]:
    """Epoch-based stages (autoencoder, length): train, validate at each epoch end, checkpoint.

    Stops after ``epochs`` (None: until ``max_steps``) or when ``max_steps`` cuts an epoch short;
    returns the last validation metrics (train metrics prefixed ``train_``).
    """
    metrics: dict[str, float] = {}
    while epochs is None or loop.state.epoch < epochs:
        epoch = loop.train_epoch(train_set, collate, validation=(val_set, collate),
                                 description=f"{description} epoch {loop.state.epoch + 1}")
        if epoch.completed or epoch.steps:  # each epoch end, and where max_steps cut one short
            metrics = {**{f"train_{k}": v for k, v in epoch.metrics.items()}, **loop.evaluate(val_set, collate)}
            loop.log_validation(metrics)
        if not epoch.completed:
            break
        loop.finish_epoch()
    loop.checkpoint()
    return metrics


@dataclasses.dataclass(frozen=True)
class EpochStage:
    """What an epoch-based stage (autoencoder, length, evaluator) hands :func:`run_epoch_stage`."""

    stage: str
    model: nn.Module
    optimizer: torch.optim.Optimizer
    train_step: TrainStep
    eval_step: EvalStep
    save_weights: Callable[[], None]
    train_set: Dataset
    val_set: Dataset
    collate: Callable[[list], Any]
    weights: Path  # the file (or folder) save_weights writes, for the result
    data_info: Mapping[str, Any]
    # Called with the number of optimiser steps done before each training step: a loss
    # schedule (the autoencoder's late root path term) that stays right across a resume.
    before_step: Callable[[int], None] | None = None


def run_epoch_stage(spec: EpochStage, config: StageTrainConfig, runtime: Runtime, run_dir: Path, *,
                    resume: bool, tensorboard: bool, command: Sequence[str] | None, started: float) -> StageResult:
    """Train an epoch-based stage to the end (resuming unless ``resume`` is False) and record it.

    ``started`` is when the stage began preparing its data: the time until the loop starts is
    recorded as ``setup_s``, apart from the resumable training time.
    """
    if not resume:
        reset_stage_files(run_dir, spec.stage, runtime)
    setup_s = time.perf_counter() - started
    loop = TrainingLoop(stage=spec.stage, model=spec.model, optimizer=spec.optimizer, config=config, runtime=runtime,
                        run_dir=run_dir, train_step=spec.train_step, eval_step=spec.eval_step,
                        save_weights=spec.save_weights, tensorboard=tensorboard, before_step=spec.before_step)
    if resume:
        loop.resume()
    write_stage_record(run_dir, config, spec.data_info, runtime, None, command)
    try:
        metrics = train_epochs(loop, spec.train_set, spec.val_set, spec.collate, config.epochs, spec.stage)
    finally:
        loop.close()
    result = StageResult(stage=spec.stage, steps=loop.state.step, epochs=loop.state.epoch,
                         wall_time_s=loop.elapsed_s, stop_reason="max_steps" if loop.reached_max_steps else "epochs",
                         metrics=metrics, weights=spec.weights, model=spec.model,
                         extra={"setup_s": round(setup_s, 2)})
    write_stage_record(run_dir, config, spec.data_info, runtime, result, command)
    return result


