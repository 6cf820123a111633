"""Device choice and data-parallel setup, for one process or many under ``torchrun``.

``torchrun --nproc_per_node N seqmotion train ...`` sets RANK / WORLD_SIZE / LOCAL_RANK; we
then join the process group (NCCL on GPUs, gloo on CPU) and wrap the model in
DistributedDataParallel. Only rank 0 writes checkpoints and logs.
"""

from __future__ import annotations

import dataclasses
import os

import torch
import torch.distributed as dist

from seqmotion.devices import resolve_device


@dataclasses.dataclass(frozen=True)
class Runtime:
    device: torch.device
    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        return self.world_size > 1

    @property
    def use_amp(self) -> bool:
        # Mixed precision only where it pays: CUDA. CPU autocast is slower for GRUs.
        return self.device.type == "cuda"


def setup_runtime(requested_device: str = "auto") -> Runtime:
    """Join the torchrun process group if there is one; pick the device."""
    world_size = int(os.environ.get("WORLD_SIZE", "1"))
    if world_size <= 1:
        return Runtime(device=resolve_device(requested_device))
    rank = int(os.environ["RANK"])
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    device = resolve_device(requested_device)
    if device.type == "cuda":
        torch.cuda.set_device(local_rank)
        device = torch.device("cuda", local_rank)
    if not dist.is_initialized():
        dist.init_process_group(backend="nccl" if device.type == "cuda" else "gloo")
    return Runtime(device=device, rank=rank, world_size=world_size, local_rank=local_rank)


def teardown_runtime(runtime: Runtime) -> None:
    if runtime.distributed and dist.is_initialized():
        dist.destroy_process_group()


def all_reduce_mean(value: float, runtime: Runtime) -> float:
    """Average a Python number over all processes (identity when not distributed)."""
    if not runtime.distributed:
        return value
    tensor = torch.tensor([value], dtype=torch.float64, device=runtime.device)
    dist.all_reduce(tensor)
    return float(tensor.item() / runtime.world_size)


def single_process_runtime(device: str) -> Runtime:
    """The runtime of a plain (not torchrun) process."""
    return Runtime(device=resolve_device(device))


def barrier(runtime: Runtime) -> None:
    """Wait for every rank (no-op in a single process)."""
    if runtime.distributed and dist.is_initialized():
        dist.barrier()
