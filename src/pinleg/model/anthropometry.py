"""Segment data of the sagittal leg from Winter's anthropometric table, and the URDF built from it.

Source: D. A. Winter, *Biomechanics and Motor Control of Human Movement*, 4th ed., Wiley, 2009,
Table 4.1 (segment mass / total body mass, centre of mass / segment length from the proximal end,
radius of gyration about the centre of mass / segment length) and Fig. 4.1 (segment lengths as fractions
of the stature H). ``docs/model.md`` lists every number taken and every choice made.

The model follows the paper's modified Denavit-Hartenberg table (Table 1): frame R0 has x down, y forward,
z lateral; the hip joint sits at (0, 0, b); every joint turns about z, the knee about -z so that its angle
is knee flexion theta2; the tip frame ``toe`` is the big toe E. A frame ``heel`` sits on the foot axis (the
ankle-toe line) behind the ankle, for markers, or where a measured subject's heel marker is (``heel=``); each
joint carries its comfort zone (``<pinleg:comfort>``). A measured subject's segment lengths (``lengths=``,
:func:`pinleg.scale_leg`) replace Fig. 4.1's.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from .urdf import with_comfort_elements

#: Reference subject: stature (m) and body mass (kg). A 1.75 m, 75 kg adult is the subject of models/leg.urdf.
REFERENCE_HEIGHT_M = 1.75
REFERENCE_MASS_KG = 75.0

#: Joint limits of Table 2 (degrees): hip flexion theta1, knee flexion theta2, ankle theta3 (90 = neutral).
JOINT_LIMITS_DEG = {"hip": (-20.0, 120.0), "knee": (0.0, 118.0), "ankle": (50.0, 126.0)}
#: Comfort zones of Table 2 (degrees), as printed. The hip zone is 17 % of its range, not the text's 35 %
#: (docs/paper-errata.md).
COMFORT_ZONES_DEG = {"hip": (15.75, 39.55), "knee": (0.0, 39.55), "ankle": (77.75, 103.3)}


@dataclass(frozen=True)
class SegmentRow:
    """One row of Winter (2009) Table 4.1 with its length from Fig. 4.1 (all as fractions)."""

    name: str
    length_per_height: float  # segment length / stature H (Fig. 4.1)
    mass_fraction: float  # segment mass / body mass
    com_fraction: float  # centre of mass from the proximal joint / segment length
    gyration_fraction: float  # radius of gyration about the centre of mass / segment length


#: Winter (2009) Table 4.1 and Fig. 4.1. Thigh: greater trochanter to femoral condyles; leg: femoral condyles to
#: medial malleolus; foot: Fig. 4.1's foot length 0.152 H stands for the ankle-to-toe link E (the three-link foot
#: starts at the ankle; the heel frame behind it is a marker point), with Table 4.1's foot mass, centre of mass
#: (0.50) and radius of gyration (0.475).
WINTER_2009 = (
    SegmentRow("thigh", 0.245, 0.100, 0.433, 0.323),
    SegmentRow("shank", 0.246, 0.0465, 0.433, 0.302),
    SegmentRow("foot", 0.152, 0.0145, 0.500, 0.475),
)
#: Fig. 4.1's hip width 0.191 H; the hip joint's lateral offset b (Table 1's d1) is half of it.
HIP_WIDTH_PER_HEIGHT = 0.191
#: The heel frame's distance behind the ankle on the foot axis, as a share of the ankle-to-toe link L3 (0.152 H):
#: 0.2 L3 = 0.0304 H, 53.2 mm for the reference subject. Winter gives the foot's length, not where the ankle sits
#: along it; docs/model.md gives the reasons for this choice.
HEEL_PER_FOOT = 0.2


@dataclass(frozen=True)
class Segment:
    """A segment of one subject, in SI units: length (m), mass (kg), centre of mass from the proximal joint
    along the segment (m), and principal inertia about the centre of mass (kg m^2): longitudinal, then the
    two transverse axes."""

    name: str
    length: float
    mass: float
    com: float
    inertia: tuple[float, float, float]


def segments(height_m: float = REFERENCE_HEIGHT_M, mass_kg: float = REFERENCE_MASS_KG,
             lengths: Mapping[str, float] | None = None) -> tuple[Segment, ...]:
    """Thigh, shank and foot of a subject of stature ``height_m`` (m) and mass ``mass_kg`` (kg).

    ``lengths`` (segment name -> m) replaces Fig. 4.1's length of the segments it names (a subject measured, e.g.
    by :func:`pinleg.scale_leg`); the centre of mass and the radius of gyration stay Winter's fractions of the
    length used, the mass his fraction of ``mass_kg``.

    Transverse inertia is m (rho L)^2 with Winter's radius of gyration rho. Winter gives no longitudinal radius: we
    take that of the uniform cylinder with the same length and transverse inertia,
    I_long = m R^2 / 2 with R^2 = (12 rho^2 - 1) L^2 / 3 (from I_trans = m (3 R^2 + L^2) / 12).
    """
    _check_subject(height_m, mass_kg)
    given = _check_lengths(lengths)
    out = []
    for row in WINTER_2009:
        length = given.get(row.name, row.length_per_height * height_m)
        mass = row.mass_fraction * mass_kg
        i_trans = mass * (row.gyration_fraction * length) ** 2
        radius_sq = (12 * row.gyration_fraction**2 - 1) * length**2 / 3
        i_long = mass * radius_sq / 2
        out.append(Segment(row.name, length, mass, row.com_fraction * length, (i_long, i_trans, i_trans)))
    return tuple(out)


def hip_offset(height_m: float = REFERENCE_HEIGHT_M) -> float:
    """Lateral offset b of the hip joint (m): half of Winter's hip width 0.191 H."""
    return HIP_WIDTH_PER_HEIGHT * height_m / 2


def heel_distance(height_m: float = REFERENCE_HEIGHT_M) -> float:
    """Distance (m) of the heel frame behind the ankle along the foot axis: ``HEEL_PER_FOOT`` L3."""
    _check_subject(height_m, REFERENCE_MASS_KG)
    return HEEL_PER_FOOT * WINTER_2009[2].length_per_height * height_m


#: The segment lengths ``lengths=`` accepts (m): wider than any human segment, narrow enough to catch a unit slip.
LENGTH_RANGE_M = (0.02, 1.0)
#: How far the heel frame may sit from the ankle (m).
MAX_HEEL_M = 0.3


def _check_lengths(lengths) -> dict[str, float]:
    """``lengths`` as {segment: m}, or a :class:`ModelError` naming what is wrong."""
    if lengths is None:
        return {}
    names = [row.name for row in WINTER_2009]
    if not isinstance(lengths, Mapping):
        raise ModelError(f"lengths must map segment names ({', '.join(names)}) to metres, got {lengths!r}")
    unknown = sorted(str(k) for k in set(lengths) - set(names))
    if unknown:
        raise ModelError(f"lengths name segments not in the leg: {unknown}; segments are {', '.join(names)}")
    lo, hi = LENGTH_RANGE_M
    out = {}
    for name, value in lengths.items():
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
                or not lo <= float(value) <= hi:
            raise ModelError(f"length of the {name} must be a number of metres between {lo} and {hi}, got {value!r}")
        out[name] = float(value)
    return out


def _check_heel(heel) -> tuple[float, float] | None:
    """``heel`` as (x, y) m in the foot frame, or a :class:`ModelError`."""
    if heel is None:
        return None
    try:
        x, y = (float(v) for v in heel)
    except (TypeError, ValueError):
        raise ModelError(f"heel must be (x, y) in m in the foot frame, got {heel!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)) or math.hypot(x, y) > MAX_HEEL_M:
        raise ModelError(f"heel (x, y) = {heel!r} m must be finite and within {MAX_HEEL_M} m of the ankle")
    return x, y


def _check_subject(height_m, mass_kg):
    for name, value, lo, hi in (("height_m", height_m, 0.5, 2.5), ("mass_kg", mass_kg, 10.0, 300.0)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
                or not lo <= value <= hi:
            raise ModelError(f"{name} must be a number between {lo} and {hi}, got {value!r}")


def build_leg_urdf(height_m: float = REFERENCE_HEIGHT_M, mass_kg: float = REFERENCE_MASS_KG,
                   side: str = "right", comfort: Mapping[str, tuple[float, float]] | None = None,
                   lengths: Mapping[str, float] | None = None, heel: tuple[float, float] | None = None) -> str:
    """The sagittal leg of a subject as URDF text (pretty-printed XML), built with yourdfpy.

    Joints ``hip``, ``knee``, ``ankle`` (revolute about z, the knee about -z), limits of Table 2, a fixed
    frame ``toe`` at the big toe and a fixed frame ``heel`` on the foot axis ``heel_distance(height_m)`` behind the
    ankle. ``side="left"`` mirrors the lateral offset b. Visuals are primitives. Each joint carries its comfort
    zone as ``<pinleg:comfort lower upper/>`` (rad): Table 2's, or ``comfort`` (joint name -> (lower, upper) in
    rad) for the joints it names, so the text or a file written from it loads with them (``Leg.from_urdf``).

    A measured subject: ``lengths`` (``thigh``, ``shank``, ``foot`` -> m: hip to knee, knee to ankle, ankle to toe)
    replaces Winter's lengths of the segments it names (masses and inertias follow, :func:`segments`), and
    ``heel`` = (x, y) m puts the heel frame at that point of the foot frame (x along the ankle-toe line, negative
    behind the ankle; y across it, negative below the line) instead of on the line.
    """
    from yourdfpy import URDF

    if side not in ("right", "left"):
        raise ModelError(f"side must be 'right' or 'left', got {side!r}")
    zones = _comfort_zones(comfort)
    robot = _robot(height_m, mass_kg, side, _check_lengths(lengths), _check_heel(heel))
    text = URDF(robot=robot, build_scene_graph=False, load_meshes=False).write_xml_string()
    return with_comfort_elements(text if isinstance(text, str) else text.decode(), zones)


def _comfort_zones(comfort) -> dict[str, tuple[float, float]]:
    """Table 2's comfort zones (rad) with the caller's in place of those it names, each checked inside its limits."""
    zones = {k: (lo, hi) for k, (lo, hi) in comfort_zones_rad().items()}
    if comfort is None:
        return zones
    if not isinstance(comfort, Mapping):
        raise ModelError(f"comfort must map joint names to (lower, upper) in rad, got {comfort!r}")
    unknown = sorted(set(comfort) - set(zones))
    if unknown:
        raise ModelError(f"comfort zones name joints not in the leg: {unknown}; joints are hip, knee, ankle")
    for name, zone in comfort.items():
        try:
            a, b = (float(v) for v in zone)
        except (TypeError, ValueError):
            raise ModelError(f"comfort zone of {name!r} must be (lower, upper) in rad, got {zone!r}") from None
        lo, hi = (math.radians(v) for v in JOINT_LIMITS_DEG[name])
        if not lo <= a < b <= hi:
            raise ModelError(f"comfort zone of {name!r} [{a}, {b}] rad is not inside its limits [{lo:.4f}, {hi:.4f}]")
        zones[name] = (a, b)
    return zones


def _origin(xyz=(0.0, 0.0, 0.0), pitch: float = 0.0) -> np.ndarray:
    """Homogeneous transform: translation xyz, rotation pitch about y (turns a z cylinder onto x)."""
    t = np.eye(4)
    c, s = math.cos(pitch), math.sin(pitch)
    t[:3, :3] = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    t[:3, 3] = xyz
    return t


def _segment_link(seg: Segment, width: float, heel_x: float = 0.0):
    """A yourdfpy Link for a segment: its inertia, a cylinder (a box from the heel's x, ``heel_x`` <= 0, to the toe
    for the foot) and a sphere at its joint."""
    from yourdfpy.urdf import Box, Cylinder, Geometry, Inertial, Link, Sphere, Visual

    if seg.name == "foot":
        shape = Geometry(box=Box(size=np.array([seg.length - heel_x, 0.3 * width, width])))
        visual = Visual(name=f"{seg.name}_visual", origin=_origin(((seg.length + heel_x) / 2, 0, 0)), geometry=shape,
                        material=_skin())
    else:
        shape = Geometry(cylinder=Cylinder(radius=width / 2, length=seg.length))
        visual = Visual(name=f"{seg.name}_visual", origin=_origin((seg.length / 2, 0, 0), math.pi / 2),
                        geometry=shape, material=_skin())
    knob = Visual(name=f"{seg.name}_joint", origin=_origin(), geometry=Geometry(sphere=Sphere(radius=width * 0.6)),
                  material=_bone())
    return Link(name=seg.name, inertial=Inertial(origin=_origin((seg.com, 0, 0)), mass=seg.mass,
                                                 inertia=np.diag(seg.inertia)), visuals=[visual, knob])


def _skin():
    from yourdfpy.urdf import Color, Material

    return Material(name="skin", color=Color(rgba=np.array([0.87, 0.72, 0.6, 1.0])))


def _bone():
    from yourdfpy.urdf import Color, Material

    return Material(name="joint", color=Color(rgba=np.array([0.3, 0.3, 0.35, 1.0])))


def _revolute(name: str, parent: str, child: str, xyz, axis, effort: float):
    from yourdfpy.urdf import Joint, Limit

    lo, hi = (math.radians(v) for v in JOINT_LIMITS_DEG[name])
    return Joint(name=name, type="revolute", parent=parent, child=child, origin=_origin(xyz),
                 axis=np.array(axis, dtype=float), limit=Limit(effort=effort, velocity=10.0, lower=lo, upper=hi))


def _point(name: str, parent: str, x: float, y: float = 0.0):
    """A massless link with a small sphere, fixed at (x, y, 0) of ``parent``: a frame for the tip or a marker."""
    from yourdfpy.urdf import Geometry, Joint, Link, Sphere, Visual

    link = Link(name=name, visuals=[Visual(name=f"{name}_visual", origin=_origin(),
                                           geometry=Geometry(sphere=Sphere(radius=0.012)), material=_bone())])
    return link, Joint(name=f"{name}_joint", type="fixed", parent=parent, child=name, origin=_origin((x, y, 0)))


def _robot(height_m: float, mass_kg: float, side: str, lengths: dict[str, float],
           heel: tuple[float, float] | None):
    """The yourdfpy Robot of the leg: pelvis, thigh, shank, foot, toe and heel; hip, knee and ankle joints."""
    from yourdfpy.urdf import Box, Geometry, Link, Robot, Visual

    thigh, shank, foot = segments(height_m, mass_kg, lengths)
    b = hip_offset(height_m) * (1 if side == "right" else -1)
    heel_x, heel_y = (-heel_distance(height_m), 0.0) if heel is None else heel
    width = 0.12 * thigh.length / 0.43  # drawing only: about 12 cm for the reference thigh
    pelvis = Link(name="pelvis", visuals=[Visual(name="pelvis_visual", origin=_origin((-0.05, 0, b / 2)),
                                                 geometry=Geometry(box=Box(size=np.array([0.1, 0.12, abs(b) + 0.1]))),
                                                 material=_bone())])
    toe_link, toe_joint = _point("toe", "foot", foot.length)
    heel_link, heel_joint = _point("heel", "foot", heel_x, heel_y)
    return Robot(
        name=f"pinleg_{side}_leg",
        links=[pelvis, _segment_link(thigh, width), _segment_link(shank, 0.8 * width),
               _segment_link(foot, 0.7 * width, min(heel_x, 0.0)), toe_link, heel_link],
        joints=[
            # effort and velocity limits are required by URDF; pinleg does not use them
            _revolute("hip", "pelvis", "thigh", (0, 0, b), (0, 0, 1), 250.0),
            _revolute("knee", "thigh", "shank", (thigh.length, 0, 0), (0, 0, -1), 250.0),
            _revolute("ankle", "shank", "foot", (shank.length, 0, 0), (0, 0, 1), 150.0),
            toe_joint, heel_joint,
        ],
        materials=[_skin(), _bone()],
    )


def comfort_zones_rad() -> dict[str, list[float]]:
    """Table 2's comfort zones in radians, keyed by joint name."""
    return {k: [math.radians(lo), math.radians(hi)] for k, (lo, hi) in COMFORT_ZONES_DEG.items()}
