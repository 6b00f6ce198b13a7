"""``python -m apf_mujoco.bench.family_benchmark``: see :func:`~.command.main`."""

import sys

from apf_mujoco.bench.family_benchmark.command import main

if __name__ == "__main__":
    sys.exit(main())
