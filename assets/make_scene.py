"""Writes assets/peg_in_hole.xml: Franka Panda + F/T sensor + 20 mm peg + 23.6 mm hole.

Run `python assets/make_scene.py` after editing; the XML is committed so nothing is generated
at run time. The hole is a ring of boxes because MuJoCo collides meshes as their convex hull
(a mesh hole would fill in). Every ring box's inner face is tangent to a circle of the hole
radius, so the opening is a regular polygon whose inscribed circle is the 23.6 mm hole.
"""
from __future__ import annotations

import math
from pathlib import Path

HOLE_RADIUS = 0.0118        # 23.6 mm diameter
PEG_RADIUS = 0.010          # 20 mm diameter
PEG_HALF_LENGTH = 0.05      # 100 mm peg
RING_BOXES = 32
RING_OUTER = 0.040          # apothem of the ring's outer face
BLOCK_HALF = 0.10           # block is 200 x 200 mm
HOLE_DEPTH = 0.030          # blind hole
BLOCK_HEIGHT = 0.040
FRAME_INNER = 0.028         # inner half-size of the square frame around the ring (< ring outer corner)

# Panda kinematics/inertials: MuJoCo Menagerie panda.xml values (franka_ros, Gaz et al. 2019).
LINKS = [
    # name, pos, quat, range, mass, com, fullinertia
    ("link1", "0 0 0.333", "1 0 0 0", "-2.8973 2.8973", 4.970684, "0.003875 0.002081 -0.04762",
     "0.70337 0.70661 0.009117 -0.000139 0.006772 0.019169"),
    ("link2", "0 0 0", "1 -1 0 0", "-1.7628 1.7628", 0.646926, "-0.003141 -0.02872 0.003495",
     "0.007962 0.02811 0.025995 -0.003925 0.010254 0.000704"),
    ("link3", "0 -0.316 0", "1 1 0 0", "-2.8973 2.8973", 3.228604, "0.027518 0.039252 -0.066502",
     "0.037242 0.036155 0.01083 -0.004761 -0.011396 -0.012805"),
    ("link4", "0.0825 0 0", "1 1 0 0", "-3.0718 -0.0698", 3.587895, "-0.05317 0.104419 0.027454",
     "0.025853 0.019552 0.028323 0.007796 -0.001332 0.008641"),
    ("link5", "-0.0825 0.384 0", "1 -1 0 0", "-2.8973 2.8973", 1.225946, "-0.011953 0.041065 -0.038437",
     "0.035549 0.029474 0.008627 -0.002117 -0.004037 0.000229"),
    ("link6", "0 0 0", "1 1 0 0", "-0.0175 3.7525", 1.666555, "0.060149 -0.014117 -0.010517",
     "0.001964 0.004354 0.005433 0.000109 -0.001158 0.000341"),
    ("link7", "0.088 0 0", "1 1 0 0", "-2.8973 2.8973", 0.735522, "0.010517 -0.004252 0.061597",
     "0.012516 0.010027 0.004815 -0.000428 -0.001196 -0.000741"),
]
TORQUE_LIMITS = [87, 87, 87, 87, 12, 12, 12]
# Simple visual capsules along each link (visual only: the arm never collides).
LINK_VISUAL = {
    "link0": "0 0 0.02 0 0 0.12", "link1": "0 0 -0.19 0 0 0.0", "link2": "0 0 0 0 -0.19 0",
    "link3": "0 0 -0.12 0 0 0", "link4": "0 0 0 -0.08 0.12 0", "link5": "0 0 -0.25 0 0.04 0",
    "link6": "0 0 0 0.088 0 0", "link7": "0 0 0 0 0 0.08",
}


def _ring() -> str:
    half_t = (RING_OUTER - HOLE_RADIUS) / 2
    r_mid = HOLE_RADIUS + half_t
    # Tangential half-width large enough that neighbouring boxes overlap out to the outer face;
    # overlap never intrudes into the opening (each box lies outside its own tangent plane).
    half_w = RING_OUTER * math.tan(math.pi / RING_BOXES) * 1.15
    half_h = HOLE_DEPTH / 2
    lines = []
    for i in range(RING_BOXES):
        a = 2 * math.pi * i / RING_BOXES
        x, y = r_mid * math.cos(a), r_mid * math.sin(a)
        qw, qz = math.cos(a / 2), math.sin(a / 2)
        lines.append(
            f'      <geom name="ring{i:02d}" class="env" type="box" size="{half_t:.6f} {half_w:.6f} {half_h:.6f}" '
            f'pos="{x:.6f} {y:.6f} {-half_h:.6f}" quat="{qw:.6f} 0 0 {qz:.6f}"/>'
        )
    return "\n".join(lines)


def _frame() -> str:
    w = (BLOCK_HALF - FRAME_INNER) / 2
    c = FRAME_INNER + w
    hh = HOLE_DEPTH / 2
    boxes = [
        (f"{c} 0 {-hh}", f"{w} {BLOCK_HALF} {hh}"), (f"{-c} 0 {-hh}", f"{w} {BLOCK_HALF} {hh}"),
        (f"0 {c} {-hh}", f"{FRAME_INNER} {w} {hh}"), (f"0 {-c} {-hh}", f"{FRAME_INNER} {w} {hh}"),
    ]
    out = [f'      <geom name="frame{i}" class="env" type="box" pos="{p}" size="{s}"/>' for i, (p, s) in enumerate(boxes)]
    bh = (BLOCK_HEIGHT - HOLE_DEPTH) / 2
    out.append(f'      <geom name="hole_bottom" class="env" type="box" pos="0 0 {-HOLE_DEPTH - bh}" '
               f'size="{BLOCK_HALF} {BLOCK_HALF} {bh}"/>')
    return "\n".join(out)


def _arm() -> str:
    out, indent = [], "    "
    for (name, pos, quat, rng, mass, com, inertia), lim in zip(LINKS, TORQUE_LIMITS):
        out.append(f'{indent}<body name="{name}" pos="{pos}" quat="{quat}">')
        out.append(f'{indent}  <inertial pos="{com}" mass="{mass}" fullinertia="{inertia}"/>')
        out.append(f'{indent}  <joint name="joint{name[-1]}" range="{rng}"/>')
        out.append(f'{indent}  <geom class="visual" type="capsule" fromto="{LINK_VISUAL[name]}" size="0.05"/>'
                   if LINK_VISUAL[name].split()[:3] != LINK_VISUAL[name].split()[3:] else
                   f'{indent}  <geom class="visual" type="sphere" size="0.06"/>')
        indent += "  "
    # Flange (0.107 m along link7 z), then the F/T sensor body welded to it, then the peg.
    out.append(f'{indent}<body name="ft_sensor" pos="0 0 0.107" quat="0.3826834 0 0 0.9238795">')
    out.append(f'{indent}  <inertial pos="0 0 0.0175" mass="0.30" diaginertia="0.0001 0.0001 0.00015"/>')
    out.append(f'{indent}  <geom class="visual" type="cylinder" pos="0 0 0.0175" size="0.035 0.0175" rgba="0.2 0.2 0.2 1"/>')
    out.append(f'{indent}  <body name="peg" pos="0 0 0.035">')
    # The sensor site sits on the peg body (at the sensor's tool face) so that MuJoCo's
    # force/torque sensors report what the sensor carries: the peg subtree only.
    out.append(f'{indent}    <site name="ft_site" pos="0 0 0"/>')
    out.append(f'{indent}    <inertial pos="0 0 {PEG_HALF_LENGTH}" mass="0.20" diaginertia="0.00017 0.00017 0.00001"/>')
    out.append(f'{indent}    <geom name="peg" class="peg" type="cylinder" pos="0 0 {PEG_HALF_LENGTH}" '
               f'size="{PEG_RADIUS} {PEG_HALF_LENGTH}"/>')
    out.append(f'{indent}    <site name="peg_tip" pos="0 0 {2 * PEG_HALF_LENGTH}"/>')
    out.append(f'{indent}  </body>')
    out.append(f'{indent}</body>')
    for _ in LINKS:
        indent = indent[:-2]
        out.append(f"{indent}</body>")
    return "\n".join(out)


def scene_xml() -> str:
    actuators = "\n".join(
        f'    <motor name="act{i + 1}" joint="joint{i + 1}" ctrlrange="{-lim} {lim}" forcerange="{-lim} {lim}"/>'
        for i, lim in enumerate(TORQUE_LIMITS)
    )
    return f"""<!-- Generated by assets/make_scene.py: edit that file, not this one. -->
<mujoco model="panda_peg_in_hole">
  <compiler angle="radian" autolimits="true"/>
  <!-- 1 kHz physics. Elliptic cones + impratio make friction stiff enough that the peg sticks
       instead of creeping. multiccd stays off: on the ring's box edges it generated spurious
       contacts (sideways normals, 0.7 mm phantom penetration, ~1 kN opposing forces). -->
  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="5"/>
  <default>
    <joint axis="0 0 1" damping="1" armature="0.1"/>
    <geom contype="0" conaffinity="0"/>
    <default class="visual"><geom group="1" rgba="0.95 0.95 0.95 1" density="0"/></default>
    <!-- Only the peg (contype 2) collides with the environment (conaffinity 2). Contact time
         constant 20 ms: it stands in for the compliance a rigid-link model lacks (joint
         elasticity, sensor and peg mount). With 5 ms the peg touching the block at the 3 cm/s
         reference-speed bound gave ~95 N impact spikes, far above the ~9-15 N the paper reports;
         20 ms gives ~23 N with at most ~0.2 mm transient penetration (limit: 0.5 mm). solimp
         width 0.2 mm stays well under the 1.8 mm radial clearance. -->
    <default class="peg"><geom contype="2" conaffinity="0" friction="0.3 0.005 0.0001" rgba="0.8 0.6 0.2 1"
      solref="0.02 1" solimp="0.95 0.99 0.0002 0.5 2" condim="4" density="0"/></default>
    <default class="env"><geom contype="0" conaffinity="2" friction="0.3 0.005 0.0001" rgba="0.4 0.5 0.7 1"
      solref="0.02 1" solimp="0.95 0.99 0.0002 0.5 2" condim="4"/></default>
  </default>
  <worldbody>
    <light pos="0.5 -0.5 1.5" dir="0 0.3 -1"/>
    <geom name="floor" type="plane" size="2 2 0.01" rgba="0.3 0.3 0.3 1" group="1"/>
    <geom name="table" class="visual" type="box" pos="0.5 0 0.08" size="0.3 0.4 0.08" rgba="0.6 0.5 0.4 1"/>
    <!-- The hole block is a mocap body: its pose is set per episode without recompiling. Its
         origin is the centre of the hole opening on the block's top surface. -->
    <body name="hole" mocap="true" pos="0.5 0 {0.16 + BLOCK_HEIGHT:.3f}">
{_ring()}
{_frame()}
      <site name="hole_top" pos="0 0 0"/>
    </body>
    <body name="link0">
      <inertial pos="-0.041018 -0.00014 0.049974" mass="0.629769"
        fullinertia="0.00315 0.00388 0.004285 8.2904e-7 0.00015 8.2299e-6"/>
      <geom class="visual" type="capsule" fromto="{LINK_VISUAL['link0']}" size="0.06"/>
{_arm()}
    </body>
  </worldbody>
  <actuator>
{actuators}
  </actuator>
  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>
</mujoco>
"""


if __name__ == "__main__":
    out = Path(__file__).with_name("peg_in_hole.xml")
    out.write_text(scene_xml())
    print(f"wrote {out}")
