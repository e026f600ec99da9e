"""DRR batches over MPI from Python (mpi4py), as `mpirun -np K fwvr render --views` does.

    from mpi4py import MPI
    import fwvr, fwvr.mpi
    r = fwvr.Renderer(fwvr.load("head.nhdr"), tol=1e-3)     # every rank preprocesses once
    images = fwvr.mpi.render_views(MPI.COMM_WORLD, r, views)  # rank 0: (N, H, W); others: None

Each rank renders a contiguous static share of the views with Renderer.render_many (every
view costs the same), so the images equal one process's bit for bit given the same FFTW plans
(FWVR_FFTW_PLANNER=estimate, or a warm wisdom cache). Failures are errors, not hangs: when a
rank's share raises, every rank raises the lowest failing rank's fwvr error type with its
message prefixed "rank R: " after the agreement. Needs mpi4py (python3-mpi4py, or pip); the
spectrum split is the C++ API's and the CLI's (`--split spectrum`).
"""
from __future__ import annotations

from . import DataError, DeviceError, Error, UsageError

__all__ = ["share", "render_views"]

_KINDS = {"UsageError": UsageError, "DataError": DataError, "DeviceError": DeviceError}


def share(n: int, rank: int, size: int) -> range:
    """Views [n·rank/size, n·(rank+1)/size): contiguous, in order, sizes differing by at most one."""
    return range(n * rank // size, n * (rank + 1) // size)


def _agree(comm, failure):
    """Raises on every rank when any rank's step failed (the lowest rank's error)."""
    reports = comm.allgather(None if failure is None else (type(failure).__name__, str(failure)))
    for rank, report in enumerate(reports):
        if report is not None:
            kind, message = report
            prefix = f"rank {rank}: " if comm.Get_size() > 1 else ""
            raise _KINDS.get(kind, Error)(prefix + message)


def render_views(comm, renderer, views, size=None, pixel=None, isocenter=None, root: int = 0):
    """Renders `views` ((theta, phi) pairs in degrees) split over `comm`'s ranks.

    Returns the (N, H, W) float32 stack in view order on `root`, None on the other ranks.
    Collective: every rank calls it with the same arguments.
    """
    views = list(views)
    if not views:
        raise UsageError("fwvr.mpi.render_views: no views")
    mine = share(len(views), comm.Get_rank(), comm.Get_size())
    images, failure = None, None
    try:
        if len(mine):
            images = renderer.render_many(views[mine.start:mine.stop], size=size, pixel=pixel, isocenter=isocenter)
    except Error as e:
        failure = e
    _agree(comm, failure)
    parts = comm.gather(images, root=root)
    if comm.Get_rank() != root:
        return None
    import numpy as np

    return np.concatenate([p for p in parts if p is not None], axis=0)
