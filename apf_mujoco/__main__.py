"""``python -m apf_mujoco``: the ``apf-mujoco`` command (:func:`apf_mujoco.cli.main`;
importing :mod:`apf_mujoco.cli` is light, so the signals are handled before the
slow imports start)."""

import sys

from apf_mujoco.cli import main

sys.exit(main())
