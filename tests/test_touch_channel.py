"""The record's touch channel (contact_force: the net contact force MuJoCo's solver puts on the
tool) against the F/T sensor: the sensor carries the tool, so it reads the tool's inertia too;
the touch event (parl.evaluation.phases.touch_index) must not take an acceleration for a touch."""
import numpy as np
import pytest

from parl.evaluation.phases import TOUCH_FORCE_N, touch_index
from parl.tasks.peg_in_hole.task import PegInHoleSim


def _episode(target_of, ticks):
    sim = PegInHoleSim()
    sim.reset(hole_offset=np.zeros(2), estimate_error=np.zeros(2))
    target = target_of(sim)
    sim.advance(ticks, lambda p, v: (target, np.zeros(3)), ticks)
    return sim, sim.episode_trajectory()


def test_a_jump_in_free_space_reads_on_the_ft_sensor_but_is_no_touch():
    # a 58 mm target jump 23 cm above the block, as an unbounded pose reference can ask
    sim, tr = _episode(lambda s: s.tip_pos + np.array([0.05, 0.0, -0.03]), 200)
    ft = np.linalg.norm(tr["force_true"], axis=1)
    assert ft[0] > 2.0 * TOUCH_FORCE_N        # the 0.2 kg peg accelerated: the sensor reads ~3 N
    assert sim.d.ncon == 0 and np.all(tr["contact_force"] == 0.0)
    assert touch_index(tr) is None


def test_a_press_reads_the_same_on_both_channels_and_touches_at_the_first_contact():
    # pressed 5 mm into the block's top, 30 mm beside the hole: the peg lands, then rests
    def beside_the_hole(s):
        target = s.tip_pos + np.array([0.03, 0.0, 0.0])
        target[2] = s.task.hole_top[2] - 0.005
        return target
    sim, tr = _episode(beside_the_hole, 3000)
    ft, cf = np.linalg.norm(tr["force_true"], axis=1), tr["contact_force"]
    assert sim.d.ncon > 0
    # at rest the sensor carries exactly the contact force (the peg does not accelerate)
    assert cf[-1] == pytest.approx(ft[-1], rel=1e-3) and cf[-1] > 1.0
    touch = touch_index(tr)
    assert touch is not None and np.all(cf[:touch] <= TOUCH_FORCE_N)
    # the first contact is where the tip meets the block's top surface (penetration < 1 mm)
    assert abs(tr["pos"][touch, 2] - sim.task.hole_top[2]) < 1e-3


def test_a_trajectory_without_the_channel_is_refused():
    tr = {"force_true": np.zeros((3, 3))}
    with pytest.raises(KeyError, match="contact_force"):
        touch_index(tr)
