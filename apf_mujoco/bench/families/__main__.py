"""``python -m apf_mujoco.bench.families``: write one family world (see :mod:`.command`)."""

import sys

from apf_mujoco.bench.families.command import main

if __name__ == "__main__":
    sys.exit(main())
