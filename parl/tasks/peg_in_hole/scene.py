"""The peg-in-hole world as MJCF, from its geometry (BlockGeometry): a 20 mm peg (the tool) and
a block with a blind hole; PAPER is the paper's 23.6 mm hole, which `python assets/make_scene.py`
writes to the committed assets/peg_in_hole.xml (tests check the two agree). Other geometries
(radial clearance, rim chamfer, hole depth: TaskConfig) are built at run time, the same way.

MuJoCo collides a mesh as its convex hull (a mesh hole would fill in), so the block
is built from convex pieces that tile it without overlapping (checked by `check_block_tiling`,
which the script runs before writing): 32 annular-sector prisms around the hole (inline convex
meshes; their inner faces are the sides of a regular 32-gon whose inscribed circle is the hole
circle), a 4-piece square frame around them, and a slab under everything. The earlier block of
32 overlapping boxes made phantom contacts with horizontal normals on the flat top (up to
6.4 mm apparent penetration, 0.8-1.1 kN per contact, peaks of 324 N; issue #13).

Seams: where two pieces meet on the top face, a flat peg bottom whose edge has just crossed the
seam overlaps the next piece by a sliver narrower than its penetration depth, and the minimal
penetration direction is then the seam face: a horizontal normal. Every shared top edge is
therefore bevelled (SEAM_BEVEL_DEPTH over SEAM_BEVEL_WIDTH): over the bevel the depth under a
flat peg grows at most by the slope times the overlap width, always less than the overlap width
itself, so the minimal direction is the bevel's near-vertical normal (|n_z| = 0.98). The bevels
are a 0.1 mm deep, 1 mm wide V-groove along each seam; the hole rim and the block's outer edges
stay sharp. 0.05 mm deep bevels still let a landing at the speed bound (0.2 mm transient
penetration) straddling a seam make seam-normal contacts (up to 1.4 N); 0.1 mm did not.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from parl.sim.robot_scene import robot_scene_xml

# The paper's scene as written by assets/make_scene.py (for tools that read an MJCF file);
# resolved from the package location, not the cwd: Hydra may chdir into the run dir.
ASSET_PATH = Path(__file__).resolve().parents[3] / "assets" / "peg_in_hole.xml"


@dataclass(frozen=True)
class BlockGeometry:
    """Peg and block dimensions, m. The opening is a regular ring_pieces-gon whose inscribed
    circle has radius hole_radius; the peg a peg_sides-prism of circumradius peg_radius (flats
    facing the opening's flats: the smallest wall gap is hole_radius - peg_radius cos(pi/peg_sides),
    0.048 mm more than hole_radius - peg_radius at 32 sides)."""

    hole_radius: float = 0.0118        # 23.6 mm diameter
    peg_radius: float = 0.010          # 20 mm diameter
    peg_half_length: float = 0.05      # 100 mm peg
    peg_sides: int = 32                # the peg collides as a 32-sided prism (circumradius peg_radius)
    ring_pieces: int = 32              # convex prisms (annular sectors) around the hole
    block_half: float = 0.10           # block is 200 x 200 mm
    hole_depth: float = 0.030          # blind hole
    block_height: float = 0.040
    seam_bevel_depth: float = 0.0001   # every top edge two pieces share is bevelled: 0.1 mm down ...
    seam_bevel_width: float = 0.0005   # ... over 0.5 mm (slope 0.2; see block_pieces and the module docstring)
    frame_inner: float = 0.028         # half-size of the square the ring pieces fill; the frame boxes surround it
    chamfer: float = 0.0               # 45-degree chamfer on the hole rim (width = depth), 0: sharp

    @property
    def radial_clearance(self) -> float:
        return self.hole_radius - self.peg_radius

    @property
    def min_wall_gap(self) -> float:
        """The smallest peg-to-wall gap of the centred peg (flat to flat)."""
        return self.hole_radius - self.peg_radius * math.cos(math.pi / self.peg_sides)


PAPER = BlockGeometry()


def _polygon_area(poly) -> float:
    return 0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(poly, poly[1:] + poly[:1]))


def _clip(subject, clip):
    """Sutherland-Hodgman: the intersection of two convex CCW polygons (lists of (x, y))."""
    out = list(subject)
    for (ax, ay), (bx, by) in zip(clip, clip[1:] + clip[:1]):
        inp, out = out, []
        if not inp:
            break

        def side(p):
            return (bx - ax) * (p[1] - ay) - (by - ay) * (p[0] - ax)
        for p, q in zip(inp, inp[1:] + inp[:1]):
            sp, sq = side(p), side(q)
            if sp >= 0:
                out.append(p)
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def _is_convex_ccw(poly) -> bool:
    n = len(poly)
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n], poly[(i + 2) % n]
        if (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1) < -1e-15:
            return False
    return True


def hole_vertex_radius(g: BlockGeometry = PAPER) -> float:
    """Radius of the opening polygon's vertices: its inscribed circle is the hole circle."""
    return g.hole_radius / math.cos(math.pi / g.ring_pieces)


def wedge_polygons(g: BlockGeometry = PAPER) -> list[list[tuple[float, float]]]:
    """The ring around the hole as g.ring_pieces convex annular-sector prisms (2D outlines, CCW).

    Piece i spans the angles a_i -+ pi/N (a_i = 2 pi i / N): inner edge = side i of the regular
    N-gon whose inscribed circle is the hole circle (so, as before, the opening's flats face the
    angles a_i), outer edge on the square |x|, |y| = g.frame_inner, rays from the hole axis between.
    Each piece is the intersection of the square, a wedge narrower than pi and the half-plane
    beyond its polygon side: convex, as MuJoCo's mesh collision requires. Neighbours share a
    radial face exactly (the same two vertices), so the pieces tile the ring without overlap.
    """
    rv = hole_vertex_radius(g)
    pieces = []
    for i in range(g.ring_pieces):
        a0 = 2 * math.pi * (i - 0.5) / g.ring_pieces
        a1 = 2 * math.pi * (i + 0.5) / g.ring_pieces

        def on_square(a):
            c, s = math.cos(a), math.sin(a)
            t = g.frame_inner / max(abs(c), abs(s))
            return (t * c, t * s)
        outer = [on_square(a0)]
        for k in range(4):                  # square corners strictly inside (a0, a1)
            ca = math.pi / 4 + k * math.pi / 2
            while ca < a0:
                ca += 2 * math.pi
            if a0 + 1e-12 < ca < a1 - 1e-12:
                outer.append((g.frame_inner * math.copysign(1, math.cos(ca)),
                              g.frame_inner * math.copysign(1, math.sin(ca))))
        outer.append(on_square(a1))
        poly = [(rv * math.cos(a0), rv * math.sin(a0))] + outer + [(rv * math.cos(a1), rv * math.sin(a1))]
        pieces.append([(round(x, 9), round(y, 9)) for x, y in poly])
    return pieces


def frame_boxes(g: BlockGeometry = PAPER) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """The square frame around the ring: ((cx, cy), (hx, hy)) of 4 boxes meeting face to face."""
    w = (g.block_half - g.frame_inner) / 2
    c = g.frame_inner + w
    return [((c, 0.0), (w, g.block_half)), ((-c, 0.0), (w, g.block_half)),
            ((0.0, c), (g.frame_inner, w)), ((0.0, -c), (g.frame_inner, w))]


def check_block_tiling(tol: float = 1e-12, g: BlockGeometry = PAPER) -> dict:
    """Asserts that the top layer of the block (ring pieces + frame, all spanning z in
    [-g.hole_depth, 0]) tiles the square minus the opening polygon exactly: every piece convex,
    no two pieces overlap (intersection area 0), and the areas add up. The bottom slab lies
    below z = -g.hole_depth (touching, not overlapping). Returns the figures; raises on failure."""
    polys = wedge_polygons(g)
    for (cx, cy), (hx, hy) in frame_boxes(g):
        polys.append([(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)])
    for i, p in enumerate(polys):
        if not _is_convex_ccw(p):
            raise AssertionError(f"block piece {i} is not convex (CCW): {p}")
    worst = 0.0
    for i in range(len(polys)):
        for j in range(i + 1, len(polys)):
            inter = _clip(polys[i], polys[j])
            area = abs(_polygon_area(inter)) if len(inter) >= 3 else 0.0
            worst = max(worst, area)
            if area > tol:
                raise AssertionError(f"block pieces {i} and {j} overlap by {area:.3e} m^2")
    for name, poly, top in block_pieces(g):
        if not _is_convex_ccw(top):
            raise AssertionError(f"{name}: bevelled top face is not convex: {top}")
        inside = _clip(top, poly)
        if abs(abs(_polygon_area(inside)) - abs(_polygon_area(top))) > tol:
            raise AssertionError(f"{name}: bevelled top face leaves its footprint")
    rv = hole_vertex_radius(g)
    hole = g.ring_pieces * 0.5 * rv * rv * math.sin(2 * math.pi / g.ring_pieces)
    total = sum(_polygon_area(p) for p in polys)
    expect = (2 * g.block_half) ** 2 - hole
    if abs(total - expect) > 1e-9:
        raise AssertionError(f"block pieces cover {total:.9e} m^2, expected {expect:.9e} (gap or overlap)")
    return {"pieces": len(polys), "max_pair_overlap_m2": worst, "area_error_m2": total - expect}


def _inset(poly, flags, w, rim: float = 0.0):
    """poly (CCW) with edge i (poly[i] -> poly[i+1]) moved inward by w where flags[i], and the
    last edge (a ring piece's rim) by `rim` where it is not flagged (the chamfer)."""
    n = len(poly)
    lines = []
    for i in range(n):
        (x0, y0), (x1, y1) = poly[i], poly[(i + 1) % n]
        dx, dy = x1 - x0, y1 - y0
        ln = math.hypot(dx, dy)
        nx, ny = -dy / ln, dx / ln                  # inward (left) normal of a CCW polygon
        off = w if flags[i] else (rim if i == n - 1 else 0.0)
        lines.append(((x0 + nx * off, y0 + ny * off), (dx, dy)))
    out = []
    for i in range(n):
        (px, py), (dx, dy) = lines[i - 1]
        (qx, qy), (ex, ey) = lines[i]
        den = dx * ey - dy * ex
        t = ((qx - px) * ey - (qy - py) * ex) / den
        out.append((px + t * dx, py + t * dy))
    return out


def block_pieces(g: BlockGeometry = PAPER) -> list[tuple[str, list, list]]:
    """(name, footprint polygon, top polygon) of the ring pieces and the frame, each a convex
    prism over its footprint from z = -g.hole_depth to -g.seam_bevel_depth, topped by a frustum up to
    the top polygon at z = 0: the footprint with every edge shared with a neighbour moved in by
    g.seam_bevel_width. Edges on the hole rim and on the block's outside stay sharp."""
    out = []
    for i, poly in enumerate(wedge_polygons(g)):
        # edges: radial a0, square edge(s), radial a1, rim (last: inner a1 -> inner a0)
        flags = [True] * (len(poly) - 1) + [False]
        out.append((f"ring{i:02d}", poly, _inset(poly, flags, g.seam_bevel_width, g.chamfer)))
    for i, ((cx, cy), (hx, hy)) in enumerate(frame_boxes(g)):
        poly = [(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)]
        n = len(poly)
        flags = []
        for k in range(n):
            (x0, y0), (x1, y1) = poly[k], poly[(k + 1) % n]
            outside = (abs(x0) == abs(x1) == g.block_half and abs(x0 - x1) < 1e-15) or \
                      (abs(y0) == abs(y1) == g.block_half and abs(y0 - y1) < 1e-15)
            flags.append(not outside)
        out.append((f"frame{i}", poly, _inset(poly, flags, g.seam_bevel_width)))
    return out


def _peg_mesh(g: BlockGeometry = PAPER) -> str:
    """The peg as a convex polytope: MuJoCo's convex collision (GJK/EPA) of a cylinder primitive
    against the block's prisms sometimes returned a non-minimal penetration (a 5 mm-deep contact
    with a horizontal normal on the rim piece while the peg bottom was 7 um into the top: 80 N
    for one tick); between two polytopes EPA is exact. Vertices at angles (k + 1/2) 2 pi / N."""
    pts = []
    for z in (0.0, 2 * g.peg_half_length):
        for k in range(g.peg_sides):
            a = 2 * math.pi * (k + 0.5) / g.peg_sides
            pts.append(f"{g.peg_radius * math.cos(a):.9f} {g.peg_radius * math.sin(a):.9f} {z}")
    return f'    <mesh name="peg" vertex="{" ".join(pts)}"/>'


def _chamfered_mid_layer(poly, g: BlockGeometry) -> list[tuple[float, float, float]]:
    """The ring piece's vertices where its sides meet its bevelled top, with a rim chamfer: the
    two rim vertices (first and last) meet the wall at the chamfer's depth (45 degrees: depth =
    width), and each radial side gets one more vertex at the seam bevel's depth, chamfer +
    seam_bevel_width out from the rim, so the seam groove dives to the chamfer only there (the
    convex hull would otherwise tilt the groove along the whole radial side)."""
    reach = g.chamfer + g.seam_bevel_width
    out = []
    for k, (x, y) in enumerate(poly):
        if k == 0 or k == len(poly) - 1:
            nx, ny = poly[1] if k == 0 else poly[-2]
            ln = math.hypot(nx - x, ny - y)
            side = (x + (nx - x) * reach / ln, y + (ny - y) * reach / ln, -g.seam_bevel_depth)
            rim = (x, y, -g.chamfer)
            out.extend([rim, side] if k == 0 else [side, rim])
        else:
            out.append((x, y, -g.seam_bevel_depth))
    return out


def mesh_assets(g: BlockGeometry = PAPER) -> str:
    out = [_peg_mesh(g)]
    for name, poly, top in block_pieces(g):
        mid = [(x, y, -g.seam_bevel_depth) for x, y in poly]
        if g.chamfer > 0 and name.startswith("ring"):
            mid = _chamfered_mid_layer(poly, g)
        pts = [(x, y, -g.hole_depth) for x, y in poly] + mid + [(x, y, 0.0) for x, y in top]
        verts = " ".join(f"{x:.9f} {y:.9f} {z:.6f}" for x, y, z in pts)
        out.append(f'    <mesh name="{name}" vertex="{verts}"/>')
    return "\n".join(out)


def block_geoms_xml(g: BlockGeometry = PAPER) -> str:
    out = [f'      <geom name="{name}" class="env" type="mesh" mesh="{name}"/>' for name, _, _ in block_pieces(g)]
    bh = (g.block_height - g.hole_depth) / 2
    out.append(f'      <geom name="hole_bottom" class="env" type="box" pos="0 0 {-g.hole_depth - bh}" '
               f'size="{g.block_half} {g.block_half} {bh}"/>')
    return "\n".join(out)




def contact_classes() -> str:
    """The peg's and the block's contact parameters (MJCF default classes)."""
    return """    <!-- Only the peg (contype 2) collides with the environment (conaffinity 2). Contact time
         constant 20 ms: the contact is the rigid-link model's only compliance between motor and
         peg (k = m_c / tc^2 = 1.2-1.9e4 N/m for the 4.6-7.6 kg contact mass). Chosen as the softest
         contact whose transient penetration when landing at the 3 cm/s speed bound stays under
         15 % of the 1.8 mm radial clearance: 0.20 mm (30 ms: 0.31 mm), landing peak 21 N (5 ms:
         89 N). solimp: impedance 0.5 at first touch rising to 0.99 within 0.05 mm. With 0.95 at
         first touch, MuJoCo's convex friction lifted the sliding peg off the surface every ~12 ms
         (an 80 Hz bounce, one-tick 10 N force drops, A_RMS 0.4-0.7 m/s^2 at 4 mm/s); with 0.5 it
         slides in contact (0.01-0.06 m/s^2), and a 10 N press (0.039 mm) or a landing (0.204 mm)
         still sees the stiff end (parl.replay.validation; docs/design.md, "First-touch impedance"). -->
    <default class="peg"><geom contype="2" conaffinity="0" friction="0.3 0.005 0.0001" rgba="0.8 0.6 0.2 1"
      solref="0.02 1" solimp="0.5 0.99 0.00005 0.5 2" condim="4" density="0"/></default>
    <default class="env"><geom contype="0" conaffinity="2" friction="0.3 0.005 0.0001" rgba="0.4 0.5 0.7 1"
      solref="0.02 1" solimp="0.5 0.99 0.00005 0.5 2" condim="4"/></default>"""


def world_xml(g: BlockGeometry = PAPER) -> str:
    return f"""    <!-- The hole block is a mocap body: its pose is set per episode without recompiling. Its
         origin is the centre of the hole opening on the block's top surface. -->
    <body name="hole" mocap="true" pos="0.5 0 {0.16 + g.block_height:.3f}">
{block_geoms_xml(g)}
      <site name="hole_top" pos="0 0 0"/>
    </body>"""


def tool_lines(g: BlockGeometry = PAPER) -> list[str]:
    """The peg body's children after the sensor site (parl.sim.robot_scene)."""
    return [f'<inertial pos="0 0 {g.peg_half_length}" mass="0.20" diaginertia="0.00017 0.00017 0.00001"/>',
            '<geom name="peg" class="peg" type="mesh" mesh="peg"/>',
            f'<site name="peg_tip" pos="0 0 {2 * g.peg_half_length}"/>']


def scene_xml(g: BlockGeometry = PAPER) -> str:
    """The whole MJCF: the robot (parl.sim.robot_scene) with this peg and block."""
    return robot_scene_xml("panda_peg_in_hole", "assets/make_scene.py" if g == PAPER else "parl.tasks.peg_in_hole.scene",
                           mesh_assets(g), contact_classes(), world_xml(g), "peg", tool_lines(g))
