"""A metric from outside parl: the peg tip's top speed in an evaluation episode. It stands for a
user's own metric module: importable through PYTHONPATH and named by its dotted path in the run
config (`eval.metrics=[tip_speed.MAX_TIP_SPEED]`); no parl file names it and nothing imports it by
hand."""
from __future__ import annotations

import numpy as np

from parl.evaluation.registry import Metric

MAX_TIP_SPEED = Metric("max_tip_speed", "Max tip speed", "m/s", "lower", "max_t ||v_t|| of the peg tip at 1 kHz",
                       ("vel",), lambda c, dt: float(np.linalg.norm(np.asarray(c["vel"]), axis=1).max()))
NOT_A_METRIC = 3.0
