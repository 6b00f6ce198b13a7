"""``python -m apf_mujoco.bench.reproduce``: see :func:`~apf_mujoco.bench.reproduce.main`."""

import sys

from apf_mujoco.bench.reproduce.command import main

if __name__ == "__main__":
    sys.exit(main())
