"""python -m fwvr ARGS...: the `fwvr` command itself (devices, info, render, precompute, progressive,
orbit, serve, view, ...), the binary packaged with this module (built without MPI), so every command,
option, message and exit code (docs/contract.md: 2 usage, 3 data, 4 device, 1 other) is the CLI's, not a
Python re-implementation."""
import os
import sys

from . import cli_path


def main() -> None:
    path = cli_path()
    if not os.access(path, os.X_OK):
        sys.stderr.write(f"fwvr: the packaged command {path} is missing; reinstall the package\n")
        sys.exit(1)
    os.execv(path, [path] + sys.argv[1:])


if __name__ == "__main__":
    main()
