"""Where a result comes from, stamped into the JSON of every bench script beside fwvr-bench (process_bench.py,
known_views_bench.py, view_bench.py, python/bench/bench_python.py, mpi_bench.sh): the revision of the checkout,
the date and the CPU, so that bench/summarize.py can tell the files of one bench/run_bench.sh run from others."""
import os
import platform
import subprocess
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            return next((l.split(":", 1)[1].strip() for l in f if l.startswith("model name")), platform.machine())
    except OSError:
        return platform.machine()


def revision(root=ROOT):
    done = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return done.stdout.strip() or "unknown"


def stamp(root=ROOT):
    """revision, date (UTC), cpu, cores and the load average now."""
    return {"revision": revision(root), "date": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
            "cpu": cpu_model(), "cores": os.cpu_count(), "load_average": list(os.getloadavg())}
