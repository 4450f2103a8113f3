"""The surface-following world as MJCF: a flat plate (a mocap body, posed per episode) and a probe
with a spherical tip on the F/T sensor (parl.sim.robot_scene adds the robot)."""
from __future__ import annotations

import numpy as np

from parl.sim.robot_scene import robot_scene_xml

PLATE_TOP = np.array([0.5, 0.0, 0.20])   # nominal centre of the plate's top face (the path's centre), m
PLATE_THICKNESS = 0.02
# the plate reaches this far beyond the farthest path (x) and offset (y): the tip starts and
# descends over the plate wherever the episode puts it, never past an edge
PLATE_MARGIN = (0.04, 0.05)
TIP_RADIUS = 0.005                       # the probe's spherical tip, m
PROBE_LENGTH = 0.08                      # sensor face to the tip, m

# Contact parameters: peg-in-hole's (parl.tasks.peg_in_hole.scene.contact_classes has why: a 20 ms
# contact time constant, first-touch impedance 0.5 so a sliding tool stays in contact). Only the
# probe (contype 2) collides with the plate (conaffinity 2).
_CONTACT = 'friction="0.3 0.005 0.0001" solref="0.02 1" solimp="0.5 0.99 0.00005 0.5 2" condim="4"'


def contact_classes() -> str:
    return (f'    <default class="probe"><geom contype="2" conaffinity="0" {_CONTACT} density="0" '
            'rgba="0.8 0.6 0.2 1"/></default>\n'
            f'    <default class="plate"><geom contype="0" conaffinity="2" {_CONTACT} rgba="0.4 0.5 0.7 1"/></default>')


def plate_half_size(path_length: float, offset_range: float) -> tuple[float, float, float]:
    return (path_length / 2 + offset_range + PLATE_MARGIN[0], offset_range + PLATE_MARGIN[1], PLATE_THICKNESS / 2)


def world_xml(path_length: float, offset_range: float) -> str:
    x, y, z = PLATE_TOP
    hx, hy, hz = plate_half_size(path_length, offset_range)
    return (f'    <!-- The plate: a mocap body whose origin is the centre of its top face. -->\n'
            f'    <body name="plate" mocap="true" pos="{x} {y} {z}">\n'
            f'      <geom name="plate" class="plate" type="box" pos="0 0 {-hz}" size="{hx} {hy} {hz}"/>\n'
            '    </body>')


def tool_lines() -> list[str]:
    """The probe body's children after the sensor site: a visual shaft, the colliding sphere, the tip site."""
    L, r = PROBE_LENGTH, TIP_RADIUS
    return [f'<inertial pos="0 0 {L / 2}" mass="0.10" diaginertia="0.00006 0.00006 0.000005"/>',
            f'<geom name="probe_shaft" class="visual" type="cylinder" pos="0 0 {(L - r) / 2}" size="0.004 {(L - r) / 2}"/>',
            f'<geom name="probe" class="probe" type="sphere" pos="0 0 {L - r}" size="{r}"/>',
            f'<site name="probe_tip" pos="0 0 {L}"/>']


def scene_xml(path_length: float, offset_range: float) -> str:
    """The whole MJCF: the robot (parl.sim.robot_scene) with the probe and a plate sized for the path."""
    return robot_scene_xml("panda_surface_following", "parl.tasks.surface_following.scene", "", contact_classes(),
                           world_xml(path_length, offset_range), "probe", tool_lines())
