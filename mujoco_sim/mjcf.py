"""MJCF of a case: the arm rebuilt with MuJoCo 1D flex rods on a two-slide base.

One source of truth: everything is generated from the validated case (:class:`dlcc.case.Case`).

Rod layout (per link of length L cut into n segments of length h = L / n)
-------------------------------------------------------------------------
MuJoCo's discrete elastic rod stores bending energy only at *interior* vertices; a rod whose
first edge is clamped is therefore rigid over that whole edge. Putting the vertices at the
joint and at x = h, ..., as a naive layout would, loses the compliance of [0, h/2] where the
bending moment is largest and makes a cantilever ~1.5/n too stiff (0.855 at n = 10, measured).
Here the vertices sit at the *segment midpoints* x_k = (k − ½) h, k = 0..n + 1, so the n
bending vertices k = 1..n each represent the compliance of one segment [(k − 1) h, k h]:

* vertices 0 and 1 (x = ∓h/2) are fixed to the link body: the first edge is clamped to the
  joint and carries the joint's tangent (the analytic model's clamped root);
* vertices 2..n − 1 are point-mass bodies with two slide joints in the link frame (planar);
* vertices n and n + 1 (x = L ∓ h/2) are fixed to the *tip body*, a child of the link body with
  slide x, slide y and a hinge about z, whose origin is the material point x = L. The last
  edge's direction is the tip slope to O(h²), and the next link's joint (or the payload) sits
  on this body, so joint i + 1 follows the tip's position *and slope* as in the analytic model.

A tip force then gives the Euler–Bernoulli tip slope exactly and the deflection to
1 − 1/(4 n²) (midpoint rule), tested. Mass is lumped: ρA h at each of the vertices 1..n,
nothing at the two overhanging end vertices 0 and n + 1 (the rod's render extends h/2 past
each end, a cosmetic consequence). Edges are inextensible through the flex edge equality
constraint, so, unlike the analytic model, the rod keeps its full geometric nonlinearity.

The bending stiffness is set through a circular section with the case's second moment of
area: MuJoCo uses I = π r⁴ / 4, so r = (4 I / π)^¼ (about 16 mm for I = 5.5e-8 m⁴).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from dlcc.case import Case, LinkSpecModel
from dlcc.errors import DlccError
from fem_model.modes import euler_bernoulli_frequencies_hz

#: Inertia of the point-mass vertex bodies [kg·m²]: they have no rotational dofs, any small value works.
_POINT_INERTIA = 1e-10


@dataclass(frozen=True)
class MujocoSettings:
    """Resolution and integration settings of the MuJoCo model.

    Attributes
    ----------
    link_model : str
        ``"flex"`` (1D flex rod, the layout above) or ``"hinge_chain"`` (rigid segments joined by
        hinge springs, :func:`_chain`).
    segments_per_link : int
        Rod segments n per link.
    timestep_s : float
        MuJoCo time step h [s].
    control_period_s : float
        Period of the zero-order-hold controller [s]; a multiple of ``timestep_s``.
    constraint_timeconst_s : float
        ``solref`` time constant of the inextensibility (edge equality) constraints [s].
    base_armature_kg : float
        Armature of the base slides [kg], see :mod:`mujoco_sim.simulate`.
    integrator : str
        MuJoCo integrator: ``"discrete"`` (implicit in position and velocity: unconditionally stable,
        damps a mode of frequency ω by about ωh/2) or ``"implicitfast"`` (explicit in position,
        implicit in velocity: no such damping, stable only while the model's fastest mode has
        ω h < 2; the hinge chain only, see :func:`mujoco_sim.model.implicitfast_step_limit_s`).
    """

    segments_per_link: int = 10
    timestep_s: float = 2e-5
    control_period_s: float = 5e-4
    constraint_timeconst_s: float = 1e-5
    base_armature_kg: float = 1e4
    link_model: str = "flex"
    integrator: str = "discrete"


#: Natural frequency of the base drive's tracking loop [rad/s] (see :func:`base_drive_mass_kg`).
BASE_DRIVE_OMEGA = 2 * np.pi * 50.0

#: MuJoCo link models (``[mujoco] link_model``).
LINK_MODELS = ("flex", "hinge_chain")

#: MuJoCo integrators (``[mujoco] integrator``).
INTEGRATORS = ("discrete", "implicitfast")


def rod_radius_m(area_moment_m4: float) -> float:
    """Radius of the circular section whose I = π r⁴ / 4 equals ``area_moment_m4`` [m]."""
    return (4.0 * area_moment_m4 / math.pi) ** 0.25


def _fmt(x: float) -> str:
    return repr(float(x)) if x != 0.0 else "0"


def _vec(*xs: float) -> str:
    return " ".join(_fmt(x) for x in xs)


def _inertial(body: ET.Element, points: list[tuple[float, float, float]], rotary_kg_m2: float = 0.0,
              rods: list[tuple[float, float, float]] = ()) -> None:
    """Inertial of point masses ``(mass, x, y)`` and uniform rods ``(mass, centre x, length)`` along x in the body
    frame, plus a rotary inertia about z."""
    points = [*points, *((m, x, 0.0) for m, x, _ in rods)]
    mass = sum(m for m, _, _ in points)
    cx = sum(m * x for m, x, _ in points) / mass
    cy = sum(m * y for m, _, y in points) / mass
    izz = rotary_kg_m2 + sum(m * ((x - cx) ** 2 + (y - cy) ** 2) for m, x, y in points) \
        + sum(m * length**2 / 12.0 for m, _, length in rods)
    izz = max(izz, 2 * _POINT_INERTIA)
    # planar motion: only Izz matters; Ixx = Iyy = Izz/2 keeps the triangle inequality
    ET.SubElement(body, "inertial", pos=_vec(cx, cy, 0.0), mass=_fmt(mass),
                  diaginertia=_vec(izz / 2, izz / 2, izz))


def _joint(body: ET.Element, name: str, kind: str, axis: str) -> None:
    ET.SubElement(body, "joint", name=name, type=kind, axis=axis, pos="0 0 0")


#: Segments per link a MuJoCo link may have (the case schema's bounds, ``MujocoSpec.segments_per_link``).
MIN_SEGMENTS, MAX_SEGMENTS = 3, 200


def check_settings(settings: MujocoSettings) -> None:
    """Raise a :class:`DlccError` naming the value if the settings cannot make a model."""
    if settings.link_model not in LINK_MODELS:
        raise DlccError(f"mujoco.link_model must be one of {', '.join(LINK_MODELS)}, got {settings.link_model!r}")
    if settings.integrator not in INTEGRATORS:
        raise DlccError(f"mujoco.integrator must be one of {', '.join(INTEGRATORS)}, got {settings.integrator!r}")
    if settings.integrator != "discrete" and settings.link_model == "flex":
        raise DlccError(f"mujoco.integrator = {settings.integrator!r} needs mujoco.link_model = 'hinge_chain': "
                        "MuJoCo integrates flex elasticity implicitly only under 'discrete'")
    if not MIN_SEGMENTS <= settings.segments_per_link <= MAX_SEGMENTS:
        raise DlccError(f"mujoco.segments_per_link must be between {MIN_SEGMENTS} and {MAX_SEGMENTS}, got "
                        f"{settings.segments_per_link}")
    for name in ("timestep_s", "control_period_s", "constraint_timeconst_s", "base_armature_kg"):
        if not getattr(settings, name) > 0.0:
            raise DlccError(f"mujoco.{name} must be positive, got {getattr(settings, name)}")
    ratio = settings.control_period_s / settings.timestep_s
    if abs(ratio - round(ratio)) > 1e-6 * ratio or round(ratio) < 1:
        raise DlccError(f"mujoco.control_period_s = {settings.control_period_s} s must be a whole multiple of "
                        f"mujoco.timestep_s = {settings.timestep_s} s")


def _document(name: str, settings: MujocoSettings) -> tuple[ET.Element, ET.Element, ET.Element, ET.Element,
                                                            ET.Element]:
    """Root, worldbody, deformable, equality and actuator elements of an empty model."""
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    opt = ET.SubElement(root, "option", timestep=_fmt(settings.timestep_s), integrator=settings.integrator,
                        solver="Newton", gravity="0 0 0", tolerance="1e-10", iterations="50")
    ET.SubElement(opt, "flag", contact="disable", gravity="disable")
    return (root, ET.SubElement(root, "worldbody"), ET.SubElement(root, "deformable"),
            ET.SubElement(root, "equality"), ET.SubElement(root, "actuator"))


def _rod(body: ET.Element, deformable: ET.Element, equality: ET.Element, i: int, link: LinkSpecModel,
         settings: MujocoSettings, tip_mass_kg: float = 0.0, tip_inertia_kg_m2: float = 0.0) -> ET.Element:
    """Add link i's rod to the link body ``body`` (already holding its joint, if any); return the tip body.

    The link body gets its hub and the first vertex lump; the tip body (slide x, slide y, hinge z
    in the link frame) the last lump plus ``tip_mass_kg`` and ``tip_inertia_kg_m2`` at its origin.
    """
    n = settings.segments_per_link
    length = link.length_m
    h = length / n
    lump = link.mass_per_length_kg_m * h
    _inertial(body, [(link.hub_mass_kg, 0.0, 0.0), (lump, h / 2, 0.0)], link.hub_inertia_kg_m2)
    flex_bodies = [f"link{i}", f"link{i}"]
    vertices = [(-h / 2, 0.0), (h / 2, 0.0)]
    for k in range(2, n):
        name = f"link{i}_v{k}"
        vb = ET.SubElement(body, "body", name=name, pos=_vec((k - 0.5) * h, 0, 0))
        ET.SubElement(vb, "inertial", pos="0 0 0", mass=_fmt(lump), diaginertia=_vec(*[_POINT_INERTIA] * 3))
        _joint(vb, f"{name}_x", "slide", "1 0 0")
        _joint(vb, f"{name}_y", "slide", "0 1 0")
        flex_bodies.append(name)
        vertices.append((0.0, 0.0))
    tip = ET.SubElement(body, "body", name=f"tip{i}", pos=_vec(length, 0, 0))
    points = [(lump, -h / 2, 0.0)]
    if tip_mass_kg > 0.0:
        points.append((tip_mass_kg, 0.0, 0.0))
    _inertial(tip, points, tip_inertia_kg_m2)
    for suffix, kind, axis in (("x", "slide", "1 0 0"), ("y", "slide", "0 1 0"), ("r", "hinge", "0 0 1")):
        _joint(tip, f"tip{i}_{suffix}", kind, axis)
    flex_bodies += [f"tip{i}", f"tip{i}"]
    vertices += [(-h / 2, 0.0), (h / 2, 0.0)]
    flex = ET.SubElement(
        deformable, "flex", name=f"rod{i}", dim="1", radius=_fmt(rod_radius_m(link.area_moment_m4)),
        body=" ".join(flex_bodies), vertex=" ".join(_vec(x, y, 0.0) for x, y in vertices),
        element=" ".join(f"{e} {e + 1}" for e in range(n + 1)))
    ET.SubElement(flex, "contact", contype="0", conaffinity="0")
    # poisson 0: torsion is never excited in the plane; damping: Rayleigh β of C = β K, as in the analytic model
    beta = _rayleigh_beta(link)
    ET.SubElement(flex, "elasticity", young=_fmt(link.youngs_modulus_pa), poisson="0", damping=_fmt(beta))
    ET.SubElement(equality, "flex", flex=f"rod{i}", solref=_vec(settings.constraint_timeconst_s, 1.0))
    return tip


def _finish(root: ET.Element, header: str) -> str:
    ET.indent(root)
    return f"<!-- {header} -->\n" + ET.tostring(root, encoding="unicode") + "\n"


def _link(body: ET.Element, deformable: ET.Element, equality: ET.Element, i: int, link: LinkSpecModel,
          settings: MujocoSettings, tip_mass_kg: float = 0.0, tip_inertia_kg_m2: float = 0.0) -> ET.Element:
    """Link i in the settings' link model (flex rod or hinge chain); returns its tip body."""
    if settings.link_model == "hinge_chain":
        return _chain(body, i, link, settings, tip_mass_kg, tip_inertia_kg_m2)
    return _rod(body, deformable, equality, i, link, settings, tip_mass_kg, tip_inertia_kg_m2)


def _chain(body: ET.Element, i: int, link: LinkSpecModel, settings: MujocoSettings, tip_mass_kg: float = 0.0,
           tip_inertia_kg_m2: float = 0.0) -> ET.Element:
    """Add link i as a chain of rigid segments joined by hinge springs to ``body``; return the tip body.

    The discrete elastic rod that MuJoCo's removed cable plugin computed, laid out like the flex rod
    above: n hinges ``link{i}_h{k}`` at the segment midpoints x_k = (k − ½) h, each with stiffness
    EI / h (the compliance of one segment) and damping β EI / h (the rod's Rayleigh β); the link body
    itself is the rigid piece [0, h/2] (clamped to the joint), then n − 1 bodies of length h and a
    last half-length body [L − h/2, L]. Each piece carries its own mass ρ A ℓ and inertia ρ A ℓ³ / 12.
    A tip force gives the Euler–Bernoulli tip slope exactly and the deflection to 1 − 1/(4 n²) (the
    midpoint rule again, tested). The tip body ``tip{i}`` is welded to the last piece at x = L and
    carries ``tip_mass_kg`` and the next joint. Unlike the flex rod, no constraint is needed: the
    chain is inextensible by construction.
    """
    n = settings.segments_per_link
    h = link.length_m / n
    rho = link.mass_per_length_kg_m
    ei = link.youngs_modulus_pa * link.area_moment_m4
    beta = _rayleigh_beta(link)
    _inertial(body, [(link.hub_mass_kg, 0.0, 0.0)], link.hub_inertia_kg_m2, rods=[(rho * h / 2, h / 4, h / 2)])
    parent, offset = body, h / 2
    for k in range(1, n + 1):
        length = h if k < n else h / 2
        seg = ET.SubElement(parent, "body", name=f"link{i}_s{k}", pos=_vec(offset, 0, 0))
        _inertial(seg, [], rods=[(rho * length, length / 2, length)])
        ET.SubElement(seg, "joint", name=f"link{i}_h{k}", type="hinge", axis="0 0 1", pos="0 0 0",
                      stiffness=_fmt(ei / h), damping=_fmt(beta * ei / h))
        parent, offset = seg, h
    tip = ET.SubElement(parent, "body", name=f"tip{i}", pos=_vec(h / 2, 0, 0))
    if tip_mass_kg > 0.0 or tip_inertia_kg_m2 > 0.0:
        _inertial(tip, [(max(tip_mass_kg, 1e-9), 0.0, 0.0)], tip_inertia_kg_m2)
    return tip


def _rayleigh_beta(link: LinkSpecModel) -> float:
    """Rayleigh β [s] of C = β K: the case's own, plus the β that gives its modal damping ratio on mode 1.

    The analytic model's modal damping ratio has no MuJoCo counterpart; it is mapped to the β that gives
    the same ratio on the link's first clamped mode (exact there, stiffer damping above).
    """
    beta = link.damping_stiffness_s
    if link.damping_ratio > 0.0:
        omega1 = 2 * math.pi * float(euler_bernoulli_frequencies_hz(
            link.length_m, link.mass_per_length_kg_m, link.youngs_modulus_pa * link.area_moment_m4, 1)[0])
        beta += 2.0 * link.damping_ratio / omega1
    return beta


def base_drive_mass_kg(case: Case, payload_kg: float, settings: MujocoSettings) -> float:
    """Mass M the base drive is tuned for: the slides' armature plus everything on the base [kg].

    MuJoCo cannot prescribe a joint's motion. Each base slide is driven by an actuator
    f = ctrl − M ω² x − 2 M ω ẋ with ctrl = M (ẍ_ref + 2 ω ẋ_ref + ω² x_ref), a critically damped
    tracking loop of natural frequency ω = :data:`BASE_DRIVE_OMEGA` that MuJoCo evaluates at every
    step; with the large armature the arm's reaction moves the base by micrometres (measured and
    reported by :mod:`mujoco_sim.simulate`).
    """
    arm = sum(lk.mass_per_length_kg_m * lk.length_m + lk.hub_mass_kg for lk in case.links)
    return settings.base_armature_kg + max(case.base.mass_kg, 1e-3) + arm + payload_kg


def build_mjcf(case: Case, payload_kg: float, settings: MujocoSettings = MujocoSettings(),
               joint_servo: tuple | None = None) -> str:
    """MJCF text of the case's arm carrying ``payload_kg``.

    Parameters
    ----------
    case : Case
    payload_kg : float
        Point mass at the last tip [kg], with rotary inertia m k² (k = the case's
        ``payload_gyration_radius_m``).
    settings : MujocoSettings
    joint_servo : (kp, kv), optional
        Make the joint actuators servos τ = ctrl − kp θ − kv θ̇ [N·m/rad, N·m·s/rad], one value for
        every joint or one per joint (with ctrl = kp θ_d + kv θ̇_d: a stiff tracking loop, or a
        controller's joint PD run by the drive, which MuJoCo's discrete integrator treats
        implicitly) instead of plain torque motors.

    Returns
    -------
    str
        An MJCF document (MuJoCo ≥ 4.0). Names: bodies ``base``, ``link{i}``, ``link{i}_v{k}``,
        ``tip{i}``; joints ``base_x``, ``base_y``, ``joint{i}``, ``link{i}_v{k}_x|y``, ``tip{i}_x|y|r``;
        flexes ``rod{i}``; actuators ``base_x``, ``base_y``, ``motor{i}``; site ``end_effector``.
    """
    check_settings(settings)
    root, world, deformable, equality, actuator = _document(f"{case.name}_flexible_arm", settings)
    base = ET.SubElement(world, "body", name="base", pos="0 0 0")
    # the base's own mass only changes the base force; MuJoCo needs a positive mass on a moving body
    _inertial(base, [(max(case.base.mass_kg, 1e-3), 0.0, 0.0)])
    mass = base_drive_mass_kg(case, payload_kg, settings)
    w = BASE_DRIVE_OMEGA
    for axis, name in (("1 0 0", "base_x"), ("0 1 0", "base_y")):
        ET.SubElement(base, "joint", name=name, type="slide", axis=axis, armature=_fmt(settings.base_armature_kg))
        ET.SubElement(actuator, "general", name=name, joint=name, gainprm="1", biastype="affine",
                      biasprm=_vec(0.0, -mass * w * w, -2.0 * mass * w))
    parent = base
    n_links = len(case.links)
    k_gyr = case.dlcc.payload_gyration_radius_m
    for i, link in enumerate(case.links, start=1):
        body = ET.SubElement(parent, "body", name=f"link{i}", pos="0 0 0")  # on the joint: the previous tip
        _joint(body, f"joint{i}", "hinge", "0 0 1")
        if joint_servo is None:
            ET.SubElement(actuator, "motor", name=f"motor{i}", joint=f"joint{i}")
        else:
            kp, kv = (float(np.broadcast_to(g, (n_links,))[i - 1]) for g in joint_servo)
            ET.SubElement(actuator, "general", name=f"motor{i}", joint=f"joint{i}", gainprm="1",
                          biastype="affine", biasprm=_vec(0.0, -kp, -kv))
        last = i == n_links
        parent = _link(body, deformable, equality, i, link, settings,
                       payload_kg if last else 0.0, payload_kg * k_gyr * k_gyr if last else 0.0)
        if last:
            ET.SubElement(parent, "site", name="end_effector", pos="0 0 0", size="0.01")
    return _finish(root, f"Generated by `dlcc mjcf` from case '{case.name}' (payload {payload_kg:g} kg, "
                         f"{settings.segments_per_link} rod segments per link). Do not edit: edit the case "
                         "file and regenerate.")


def cantilever_mjcf(link: LinkSpecModel, settings: MujocoSettings = MujocoSettings(),
                    tip_mass_kg: float = 0.0, tip_inertia_kg_m2: float = 0.0) -> str:
    """MJCF of one link as a cantilever clamped to the world (for frequency and deflection checks).

    A motor ``tip_force`` pushes the tip body along y.
    """
    check_settings(settings)
    root, world, deformable, equality, actuator = _document("cantilever", settings)
    body = ET.SubElement(world, "body", name="link1", pos="0 0 0")  # no joint: welded to the world
    tip = _link(body, deformable, equality, 1, link, settings, tip_mass_kg, tip_inertia_kg_m2)
    ET.SubElement(tip, "site", name="tip", pos="0 0 0", size="0.01")
    # a force along the tip's own y axis (a follower load: the same as a dead load to O(slope²))
    ET.SubElement(actuator, "general", name="tip_force", site="tip", gear="0 1 0 0 0 0")
    return _finish(root, "Clamped-free rod of one link, generated by mujoco_sim.mjcf.cantilever_mjcf")
