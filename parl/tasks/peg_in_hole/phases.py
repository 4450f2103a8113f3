"""Peg-in-hole's phases of an episode (PegInHoleTask.phase_bounds; measured by
parl.evaluation.phases), from the 1 kHz trajectory:

* touch: the first contact of any kind (parl.evaluation.phases.touch_index: the contact force
  on the peg above 1 N);
* entry: the first tick whose tip is more than ``ENTRY_DEPTH_M`` below the block's top surface
  and within ``lateral_tol`` of the hole axis: in the hole (the depth margin keeps the contact's
  sub-millimetre penetration of the surface from counting);
* approach: [0, min(touch, entry)) -- free-space motion up to the first contact of any kind;
* contact: [touch, entry) -- resting, pressing or sliding on the block's surface before the peg
  enters the hole (empty when the peg enters without touching the surface first);
* insertion: [entry, end).

An episode that never touches and never enters is all approach.
"""
from __future__ import annotations

import numpy as np

from parl.evaluation.phases import TOUCH_FORCE_N, PhaseBounds, first_index, touch_index

ENTRY_DEPTH_M = 0.001          # m below the block's top surface that counts as in the hole
PHASES = {"approach": "free-space motion until the first contact of any kind",
          "contact": f"on the block's surface until the tip is {1000 * ENTRY_DEPTH_M:g} mm inside the hole",
          "insertion": "in the hole"}
EVENTS = ("touch", "entry")


def phase_bounds(traj: dict, hole_top: np.ndarray, lateral_tol: float, touch_force: float = TOUCH_FORCE_N) -> PhaseBounds:
    """The touch and entry ticks (None if they never happen) and each phase's [start, stop)
    slice. hole_top: (3,) the hole axis's point on the block's top surface, m; lateral_tol: m."""
    n = len(traj["t"])
    touch = touch_index(traj, touch_force)
    pos, top = np.asarray(traj["pos"], dtype=float), np.asarray(hole_top, dtype=float)
    lateral = np.linalg.norm(pos[:, :2] - top[:2], axis=1)
    entry = first_index((pos[:, 2] < top[2] - ENTRY_DEPTH_M) & (lateral < lateral_tol))
    end_approach = min(x for x in (touch, entry, n) if x is not None)
    contact_start = touch if touch is not None and (entry is None or touch < entry) else end_approach
    insertion_start = entry if entry is not None else n
    return PhaseBounds(events={"touch": touch, "entry": entry},
                       phases={"approach": slice(0, end_approach),
                               "contact": slice(contact_start, max(contact_start, insertion_start)),
                               "insertion": slice(insertion_start, n)})
