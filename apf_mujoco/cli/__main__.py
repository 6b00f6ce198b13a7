"""``python -m apf_mujoco.cli``: the ``apf-mujoco`` command."""

import sys

from apf_mujoco.cli import main

sys.exit(main())
