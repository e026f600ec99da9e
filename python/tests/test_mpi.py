"""fwvr.mpi under `mpirun -np K python` (K = 2, 3): the views split returns rank 0 the stack a
single process renders, bit for bit (estimate FFTW plans), and a share that fails on the last
rank raises that rank's error type, message prefixed "rank K-1: ", on every rank. Skipped
without mpi4py or mpirun."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

import fwvr

pytest.importorskip("mpi4py")
MPIRUN = shutil.which("mpirun")

JOB = r"""
import sys
import numpy as np
from mpi4py import MPI
import fwvr, fwvr.mpi
comm = MPI.COMM_WORLD
out = sys.argv[1]
r = fwvr.Renderer(fwvr.load("phantom:shepp-logan:32"), tol=1e-3)
views = [(25.0 * i % 180, 47.0 * i) for i in range(7)]
images = fwvr.mpi.render_views(comm, r, views)
if comm.Get_rank() == 0:
    np.save(out + "/stack.npy", images)
else:
    assert images is None
bad = list(views)
bad[-1] = (200.0, 0.0)  # in the last rank's share
try:
    fwvr.mpi.render_views(comm, r, bad)
    message = "no error"
except fwvr.UsageError as e:
    message = str(e)
open(out + f"/error_{comm.Get_rank()}.txt", "w").write(message)
"""


@pytest.mark.skipif(MPIRUN is None, reason="mpirun not installed")
@pytest.mark.parametrize("ranks", [2, 3])
def test_views_split_matches_one_process(tmp_path, ranks):
    (tmp_path / "job.py").write_text(JOB)
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               FWVR_FFTW_PLANNER="estimate")
    run = subprocess.run([MPIRUN, "--oversubscribe", "-np", str(ranks), sys.executable, str(tmp_path / "job.py"),
                          str(tmp_path)], env=env, capture_output=True, text=True, timeout=300,
                         stdin=subprocess.DEVNULL)
    assert run.returncode == 0, run.stderr[-2000:]
    r = fwvr.Renderer(fwvr.load("phantom:shepp-logan:32"), tol=1e-3)
    views = [(25.0 * i % 180, 47.0 * i) for i in range(7)]
    want = r.render_many(views)
    got = np.load(tmp_path / "stack.npy")
    assert got.shape == want.shape and np.array_equal(got, want)
    for rank in range(ranks):
        message = (tmp_path / f"error_{rank}.txt").read_text()
        assert message.startswith(f"rank {ranks - 1}: ") and "theta" in message, message
