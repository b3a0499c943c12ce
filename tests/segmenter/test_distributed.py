import os
import socket

import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from prunebot.segmenter.distributed import DistContext
from prunebot.segmenter.train import TrainRequest, train

from .conftest import tiny_settings


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rank_worker(rank, world, port, dataset, out_dir):
    """Train 3 iterations together, then save this rank's parameters and batches."""
    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    torch.manual_seed(100 + rank)  # different on purpose: DDP must bring the ranks in step
    context = DistContext(rank=rank, world_size=world, local_rank=rank)
    request = TrainRequest(
        data_dir=dataset, out=out_dir / f"m{rank}.pt", backbone="mbv3", iters=3, batch=2
    )
    result = train(request, tiny_settings(checkpoint_every=100), context=context)
    # Parameters, not BatchNorm statistics: DDP broadcasts rank 0's buffers before each forward
    # pass, so after the last one each rank holds its own.
    params = {k: v.detach().clone() for k, v in result.model.named_parameters()}
    logged = [log.iteration for log in result.history]
    torch.save(
        {"params": params, "logged": logged, "done": result.iterations}, out_dir / f"r{rank}.pt"
    )
    dist.destroy_process_group()


def test_two_gloo_processes_stay_in_step(dataset, tmp_path):
    mp.spawn(rank_worker, args=(2, free_port(), dataset, tmp_path), nprocs=2, join=True)
    r0, r1 = (torch.load(tmp_path / f"r{r}.pt") for r in (0, 1))
    assert r0["done"] == r1["done"] == 3
    assert r0["logged"] == [1, 2, 3] and r1["logged"] == []  # progress on rank 0 only
    assert (tmp_path / "m0.pt").is_file() and not (tmp_path / "m1.pt").exists()
    assert set(r0["params"]) == set(r1["params"])
    assert all(torch.equal(r0["params"][k], r1["params"][k]) for k in r0["params"])
