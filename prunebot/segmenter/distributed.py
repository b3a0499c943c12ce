"""Training over several processes with torch.distributed (one process per GPU, or CPU/gloo).

Launch with torchrun, which sets RANK, WORLD_SIZE, LOCAL_RANK, MASTER_ADDR and MASTER_PORT:

    torchrun --nproc_per_node 4 -m prunebot.cli train --data DIR --backbone r50 --out m.pt

The model is wrapped in DistributedDataParallel (gradients averaged, BatchNorm buffers
broadcast from rank 0 on every forward pass), each process reads its share of every batch
through a DistributedSampler, and only rank 0 writes checkpoints, weights and progress.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch import nn

from prunebot.errors import DeviceError, InvalidInputError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class DistContext:
    """Where this process stands among the training processes.

    Attributes:
        rank: this process's index in [0, world_size).
        world_size: number of processes (1: no torch.distributed).
        local_rank: index on this machine (the GPU it uses).

    """

    rank: int = 0
    world_size: int = 1
    local_rank: int = 0

    @property
    def is_main(self) -> bool:
        """True on the process that writes files and shows progress."""
        return self.rank == 0

    @property
    def distributed(self) -> bool:
        """True when several processes train together."""
        return self.world_size > 1


def context_from_environment() -> DistContext:
    """Read RANK, WORLD_SIZE and LOCAL_RANK (set by torchrun); one process when unset."""
    try:
        world = int(os.environ.get("WORLD_SIZE", "1"))
        rank = int(os.environ.get("RANK", "0"))
        local = int(os.environ.get("LOCAL_RANK", str(rank)))
    except ValueError as exc:
        raise InvalidInputError(f"RANK, WORLD_SIZE and LOCAL_RANK must be integers: {exc}") from exc
    if world < 1 or not 0 <= rank < world:
        raise InvalidInputError(f"need 0 <= RANK < WORLD_SIZE, got RANK={rank}, WORLD_SIZE={world}")
    return DistContext(rank=rank, world_size=world, local_rank=local)


def resolve_device(name: str, context: DistContext) -> torch.device:
    """The torch device of this process: `cpu`, `cuda` (this process's GPU) or `cuda:N`."""
    try:
        device = torch.device(name)
    except RuntimeError as exc:
        raise DeviceError(f"unknown device {name!r} (use cpu, cuda or cuda:N)") from exc
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise DeviceError(f"device {name!r} asked for but CUDA is not available here; use cpu")
        if device.index is None:
            device = torch.device("cuda", context.local_rank % torch.cuda.device_count())
        torch.cuda.set_device(device)
    elif device.type != "cpu":
        raise DeviceError(f"device {name!r} is not supported (use cpu, cuda or cuda:N)")
    return device


def init_process_group(context: DistContext, device: torch.device) -> None:
    """Join the process group (NCCL on GPUs, gloo on CPUs) when training on several processes."""
    if not context.distributed or dist.is_initialized():
        return
    backend = "nccl" if device.type == "cuda" else "gloo"
    dist.init_process_group(backend=backend, rank=context.rank, world_size=context.world_size)
    logger.info("process %d of %d joined (%s)", context.rank, context.world_size, backend)


def wrap_model(model: nn.Module, context: DistContext, device: torch.device) -> nn.Module:
    """Wrap `model` in DistributedDataParallel when several processes train together."""
    if not context.distributed:
        return model
    from torch.nn.parallel import DistributedDataParallel

    ids = [device.index] if device.type == "cuda" else None
    wrapped: nn.Module = DistributedDataParallel(model, device_ids=ids)
    return wrapped


def unwrap(model: nn.Module) -> nn.Module:
    """The model inside a DistributedDataParallel wrapper (or `model` itself)."""
    inner = getattr(model, "module", model)
    return inner if isinstance(inner, nn.Module) else model


def mean_over_processes(values: dict[str, float], context: DistContext) -> dict[str, float]:
    """Average named numbers over the processes (unchanged with one process)."""
    if not context.distributed:
        return values
    names = sorted(values)
    tensor = torch.tensor([values[n] for n in names], dtype=torch.float64)
    if dist.get_backend() == "nccl":
        tensor = tensor.cuda()
    dist.all_reduce(tensor)
    return {n: float(v) / context.world_size for n, v in zip(names, tensor.tolist(), strict=True)}


def barrier(context: DistContext) -> None:
    """Wait for every process (no-op with one)."""
    if context.distributed and dist.is_initialized():
        dist.barrier()


def broadcast_object(value: Any, context: DistContext) -> Any:
    """Rank 0's `value` on every process (e.g. an error message found only on rank 0)."""
    if not context.distributed:
        return value
    box = [value]
    dist.broadcast_object_list(box, src=0)
    return box[0]


def shutdown(context: DistContext) -> None:
    """Leave the process group, if this process joined one."""
    if context.distributed and dist.is_initialized():
        dist.destroy_process_group()
