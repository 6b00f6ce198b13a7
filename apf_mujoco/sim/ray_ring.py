"""The rangefinder ring cast in one call: MuJoCo's ``mj_multiRay`` for the ring's sensors.

The robot's ring of rangefinders (:mod:`apf_mujoco.sim.scene_spec`) is read
once per control step. MuJoCo's sensor stage casts each of its rays against
every geom of the model: 1.5 ms a reading in a 100 m grid world of 5660 boxes,
more than all the physics steps of a control period. The rays all leave the
robot's centre, so :class:`RayRing` casts them together with ``mj_multiRay``
(the same ray-geom intersections, with the geoms beyond the sensors' cutoff
left out first: 35 us there) and writes the readings where the sensors' own
go (``data.sensordata``), in their convention: the distance to the first geom
hit outside the robot's body, the cutoff for a hit beyond it, or -1 when
nothing is hit (``mj_multiRay`` reads -1 for geoms wholly beyond the cutoff,
which the sensor stage reads as the cutoff: both mean "nothing in range").
Every in-range reading is the sensor stage's to the bit
(``tests/test_sim_rangefinder.py``). A model whose sensors are not
exactly such a ring (a user's robot with more sensors) keeps the sensor stage.
"""

from __future__ import annotations

import mujoco
import numpy as np


class RayRing:
    """The ring's sites, cutoff and buffers; :meth:`cast` fills its sensor readings."""

    def __init__(self, adr: slice, sites: np.ndarray, body: int, cutoff: float) -> None:
        self.adr, self.sites, self.body, self.cutoff = adr, sites, int(body), float(cutoff)
        n = len(sites)
        self._geom = np.zeros(n, dtype=np.int32)
        self._dist = np.zeros(n)

    @classmethod
    def of(cls, model: mujoco.MjModel, adr: slice, sites: np.ndarray) -> RayRing | None:
        """The ring of the rangefinders at ``adr`` on ``sites``; ``None`` when the
        model has other sensors, or the rays do not share one origin, body and cutoff."""
        n = len(sites)
        if n == 0 or model.nsensor != n or adr.stop - adr.start != n:
            return None
        ids = np.arange(adr.start, adr.stop)
        if not (model.sensor_type == mujoco.mjtSensor.mjSENS_RANGEFINDER).all():
            return None
        if len(np.unique(model.site_bodyid[sites])) != 1:
            return None
        if not np.allclose(model.site_pos[sites], model.site_pos[sites[0]], rtol=0, atol=0):
            return None
        cutoff = model.sensor_cutoff[ids]
        if not (cutoff == cutoff[0]).all() or not cutoff[0] > 0.0:
            return None
        if (model.sensor_noise[ids] != 0.0).any():
            return None
        return cls(adr, np.asarray(sites), int(model.site_bodyid[sites[0]]), float(cutoff[0]))

    def cast(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Cast the ring from the sites' current poses into ``data.sensordata``."""
        pnt = data.site_xpos[self.sites[0]].copy()
        vec = data.site_xmat[self.sites].reshape(-1, 3, 3)[:, :, 2].ravel()
        mujoco.mj_multiRay(
            model, data, pnt, vec, None, 1, self.body, self._geom, self._dist, None,
            len(self.sites), self.cutoff,
        )  # fmt: skip
        d = self._dist
        data.sensordata[self.adr] = np.where(d < 0.0, -1.0, np.minimum(d, self.cutoff))
