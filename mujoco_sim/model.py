"""The compiled MuJoCo arm and the map from its state to the analytic model's coordinates.

:func:`build_mujoco_arm` compiles the MJCF of :mod:`mujoco_sim.mjcf` once per payload and
collects the addresses the step loop needs. :func:`analytic_state` turns a MuJoCo state into
the analytic generalized coordinates q = [x0, y0, θ1, δ1, θ2, δ2, ...] of
:mod:`fem_model.arm`, which is what the controller (eqs. 9–10) is evaluated on:

* x0, y0, θi are read from the base slides and the joint hinges;
* δi, the Hermite nodal displacements and slopes of link i (paper's u3, u4, w3, w4 for one
  element), are a least-squares fit of the clamped element shape functions to the rod's
  lateral vertex displacements in the link frame, the lateral displacement of the tip point
  (x = L) and the tip slope (the direction of the rod's last edge, which the tip body holds);
  the slope row is weighted by one segment length so that all rows are in metres. Axial
  vertex displacements (foreshortening, second order) are not part of the linear model and
  are left out of the fit. Rates use the same fit on the vertex velocities relative to the
  link frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numba
import numpy as np

from dlcc.case import Case
from dlcc.errors import DlccError
from fem_model.arm import ArmModel
from fem_model.beam import deflection_along
from mujoco_sim.mjcf import MujocoSettings, base_drive_mass_kg, build_mjcf


def keep_mujoco_log_on_console() -> None:
    """MuJoCo's default log handler appends every warning to ``MUJOCO_LOG.TXT`` in the *current* folder, outside
    any output folder the user chose: keep its messages on the console (stderr) only. The runs read MuJoCo's
    warning counters themselves (:mod:`mujoco_sim.simulate`), so nothing is lost. Called on import."""
    config = mujoco.MjLogConfig.get()
    if config.logto_file:
        config.logto_file = False
        config.set()


keep_mujoco_log_on_console()


@numba.njit(cache=True, nogil=True)
def _chain_shape_data(qpos: np.ndarray, qvel: np.ndarray, chain_qpos: np.ndarray, chain_dof: np.ndarray,
                      half_segment_m: float, data: np.ndarray, rate: np.ndarray) -> None:
    """:meth:`LinkAddresses.shape_data` of a hinge chain for one state, into ``data`` and ``rate`` (shape (n + 2,)).

    The chain's exact planar kinematics: hinge k turns the rest of the link by its angle, so the piece after
    hinge k points at ψ_k = Σ_{i≤k} φ_i, and hinge k + 1 sits 2 (h/2) sin ψ_k further out laterally.
    """
    n = chain_qpos.size
    psi = psi_d = y = y_d = 0.0
    for k in range(n):
        psi += qpos[chain_qpos[k]]
        psi_d += qvel[chain_dof[k]]
        data[k], rate[k] = y, y_d
        step, step_d = 2.0 * half_segment_m * np.sin(psi), 2.0 * half_segment_m * np.cos(psi) * psi_d
        if k < n - 1:
            y, y_d = y + step, y_d + step_d
        else:  # the half piece at the tip
            data[n], rate[n] = y + 0.5 * step, y_d + 0.5 * step_d
    data[n + 1], rate[n + 1] = 2.0 * half_segment_m * psi, 2.0 * half_segment_m * psi_d


@dataclass(frozen=True)
class LinkAddresses:
    """qpos/qvel addresses of one link's joints in the MuJoCo model (all int arrays).

    A flex rod has vertex and tip-body slides (``chain_qpos`` empty); a hinge chain has its n
    hinges ``chain_qpos`` (the others empty).
    """

    hinge_qpos: int
    hinge_dof: int
    vertex_y_qpos: np.ndarray  # (n − 2,) lateral slide of vertices 2..n − 1
    vertex_y_dof: np.ndarray
    tip_qpos: np.ndarray  # (3,) tip body x, y, r
    tip_dof: np.ndarray
    fit: np.ndarray = field(repr=False)  # (2 n_e, n + 2) least-squares map data → δ
    half_segment_m: float = 0.0
    chain_qpos: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))  # (n,) hinge springs
    chain_dof: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    def shape_data(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rod data of the fit and its rate: lateral displacement at x = (k − ½) h, k = 1..n, at the tip,
        and h × tip slope, in the link frame [m], shape (..., n + 2) each for ``qpos``, ``qvel`` of shape
        (..., nq), (..., nv) (one state or many)."""
        hh = self.half_segment_m
        if self.chain_qpos.size and qpos.ndim == 1:  # one state: compiled (the closed loop maps one per period)
            n = self.chain_qpos.size
            data, rate = np.empty(n + 2), np.empty(n + 2)
            _chain_shape_data(qpos, qvel, self.chain_qpos, self.chain_dof, hh, data, rate)
            return data, rate
        zero = np.zeros(qpos.shape[:-1] + (1,))
        if self.chain_qpos.size:  # exact planar kinematics of the chain
            psi = np.cumsum(qpos[..., self.chain_qpos], axis=-1)
            psi_d = np.cumsum(qvel[..., self.chain_dof], axis=-1)
            step, step_d = 2 * hh * np.sin(psi), 2 * hh * np.cos(psi) * psi_d
            y = np.concatenate([zero, np.cumsum(step[..., :-1], axis=-1)], axis=-1)
            y_d = np.concatenate([zero, np.cumsum(step_d[..., :-1], axis=-1)], axis=-1)
            tip, tip_d = y[..., -1:] + 0.5 * step[..., -1:], y_d[..., -1:] + 0.5 * step_d[..., -1:]
            return (np.concatenate([y, tip, 2 * hh * psi[..., -1:]], axis=-1),
                    np.concatenate([y_d, tip_d, 2 * hh * psi_d[..., -1:]], axis=-1))
        ty, tr = qpos[..., self.tip_qpos[1]], qpos[..., self.tip_qpos[2]]
        vy, vr = qvel[..., self.tip_dof[1]], qvel[..., self.tip_dof[2]]
        c, s = np.cos(tr), np.sin(tr)
        data = np.concatenate([zero, qpos[..., self.vertex_y_qpos],
                               np.stack([ty - hh * s, ty, 2.0 * hh * tr], axis=-1)], axis=-1)
        rate = np.concatenate([zero, qvel[..., self.vertex_y_dof],
                               np.stack([vy - hh * c * vr, vy, 2.0 * hh * vr], axis=-1)], axis=-1)
        return data, rate


@dataclass(frozen=True)
class MujocoArm:
    """A compiled MuJoCo arm: the model (never stepped itself), its MJCF and the addresses.

    Attributes
    ----------
    model : mujoco.MjModel
    xml : str
        The MJCF it was compiled from.
    payload_kg : float
    settings : MujocoSettings
    base_qpos, base_dof : ndarray of int, shape (2,)
    base_actuators, joint_actuators : ndarray of int
    links : tuple of LinkAddresses
    end_effector_site : int
    base_drive_mass_kg : float
        Armature plus total moving mass on the base slides, the mass the base drive's actuators are
        tuned for (:func:`mujoco_sim.mjcf.base_drive_mass_kg`).
    base_body : int
        Id of the base body (its subtree is everything the base carries).
    """

    model: mujoco.MjModel = field(repr=False)
    xml: str = field(repr=False)
    payload_kg: float
    settings: MujocoSettings
    base_qpos: np.ndarray
    base_dof: np.ndarray
    base_actuators: np.ndarray
    joint_actuators: np.ndarray
    links: tuple[LinkAddresses, ...]
    end_effector_site: int
    base_drive_mass_kg: float
    base_body: int = 0

    @property
    def total_mass_kg(self) -> float:
        """Mass of everything on the base, base body excluded [kg]."""
        m = self.model
        base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "base")
        return float(m.body_subtreemass[base] - m.body_mass[base])


def _fit_matrix(arm: ArmModel, i: int, n_segments: int) -> np.ndarray:
    """Least-squares map from the rod data of link i to its flexural dofs δi, shape (n_flex, n + 2).

    Data order: lateral displacement at vertices 1..n (x = (k − ½) h), at the tip point x = L,
    then h × tip slope. A reduced link (:mod:`fem_model.reduction`) is fitted in its own coordinates.
    """
    spec = arm.links[i]
    length, n_e = spec.length_m, spec.n_elements
    h = length / n_segments
    x = np.concatenate([(np.arange(1, n_segments + 1) - 0.5) * h, [length]])
    basis = deflection_along(np.eye(2 * n_e), length, n_e, x).T  # (n + 1, 2 n_e)
    slope_row = np.zeros((1, 2 * n_e))
    slope_row[0, -1] = h  # δ[-1] is the tip slope
    return np.linalg.pinv(np.vstack([basis, slope_row]) @ arm.bases[i])


def _addr(model: mujoco.MjModel, joint: str) -> tuple[int, int]:
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    if j < 0:
        raise KeyError(f"joint {joint!r} missing from the generated MJCF")
    return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])


def _linear_terms(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint-space inertia M at ``qpos0`` and the diagonal position stiffness K and damping D [SI] of the joint
    springs and dampers and of the affine joint actuators (servos and the base drive), shapes (nv, nv), (nv,), (nv,)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    stiffness, damping = np.zeros(model.nv), model.dof_damping.copy()
    for j in range(model.njnt):
        if int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            stiffness[model.jnt_dofadr[j]] += model.jnt_stiffness[j]
    for a in range(model.nu):
        if int(model.actuator_trntype[a]) == int(mujoco.mjtTrn.mjTRN_JOINT) and int(model.actuator_biastype[a]) != 0:
            dof, gear2 = model.jnt_dofadr[model.actuator_trnid[a, 0]], model.actuator_gear[a, 0] ** 2
            stiffness[dof] -= model.actuator_biasprm[a, 1] * gear2
            damping[dof] -= model.actuator_biasprm[a, 2] * gear2
    return mass, stiffness, damping


def implicitfast_spectral_radius(model: mujoco.MjModel, timestep_s: float) -> float:
    """Spectral radius of ``implicitfast``'s step map linearized about ``qpos0`` (stable if ≤ 1).

    With M̂ = M + h D the step is v⁺ = v + h M̂⁻¹ (−K q − D v), q⁺ = q + h v⁺ (velocity implicit,
    position explicit); K and D from :func:`_linear_terms`, Coriolis terms (zero at rest) left out.
    """
    mass, stiffness, damping = _linear_terms(model)
    h, n = timestep_s, model.nv
    inv = np.linalg.inv(mass + h * np.diag(damping))
    dv_dq, dv_dv = -h * inv * stiffness, np.eye(n) - h * inv * damping
    step = np.block([[np.eye(n) + h * dv_dq, h * dv_dv], [dv_dq, dv_dv]])
    return float(np.abs(np.linalg.eigvals(step)).max())


def implicitfast_step_limit_s(model: mujoco.MjModel) -> float:
    """Longest time step [s] at which ``implicitfast`` is stable on ``model`` (bisection on the spectral radius)."""
    lo, hi = 1e-9, 1e-2
    for _ in range(40):
        mid = np.sqrt(lo * hi)
        lo, hi = (mid, hi) if implicitfast_spectral_radius(model, mid) <= 1.0 + 1e-12 else (lo, mid)
    return lo


def check_explicit_stability(model: mujoco.MjModel, settings: MujocoSettings, what: str) -> None:
    """Raise a :class:`DlccError` if ``implicitfast`` is unstable on ``model`` at ``settings.timestep_s``."""
    if implicitfast_spectral_radius(model, settings.timestep_s) > 1.0 + 1e-12:
        limit_s = implicitfast_step_limit_s(model)
        period = settings.control_period_s
        longest = period / np.ceil(period / limit_s - 1e-9)
        raise DlccError(
            f"mujoco.timestep_s = {settings.timestep_s:g} s is beyond the stability limit of mujoco.integrator = "
            f"'implicitfast' for {what} at {settings.segments_per_link} segments per link: its linearized step "
            f"grows without bound above h = {limit_s:.3g} s. Use timestep_s = {longest:.3g} s (the longest "
            f"stable step that divides the control period {period:g} s), fewer segments, or integrator = "
            "'discrete'")


def check_case_stability(case: Case, settings: MujocoSettings, payload_kg: float = 0.0) -> None:
    """Raise a :class:`DlccError` if ``settings`` make an unstable model of ``case`` (``implicitfast`` only).

    For a command to fail before it starts; every compiled arm is checked again by :func:`build_mujoco_arm`.
    A heavier payload lowers the chain's fastest mode, so the no-load arm is the one to check.
    """
    if settings.integrator == "implicitfast":
        model = mujoco.MjModel.from_xml_string(build_mjcf(case, payload_kg, settings))
        check_explicit_stability(model, settings, f"case {case.name!r} at {payload_kg:g} kg")


def build_mujoco_arm(case: Case, arm: ArmModel, payload_kg: float,
                     settings: MujocoSettings | None = None,
                     joint_servo: tuple[float, float] | None = None) -> MujocoArm:
    """Compile the MuJoCo arm of ``case`` carrying ``payload_kg``.

    Parameters
    ----------
    case : Case
    arm : ArmModel
        The analytic model whose coordinates the state is mapped to (its element counts).
    payload_kg : float
    settings : MujocoSettings, optional
    joint_servo : (kp, kv), optional
        Stiff joint servos instead of torque motors (see :func:`mujoco_sim.mjcf.build_mjcf`).
    """
    settings = settings or MujocoSettings()
    xml = build_mjcf(case, payload_kg, settings, joint_servo)
    model = mujoco.MjModel.from_xml_string(xml)
    if settings.integrator == "implicitfast":
        check_explicit_stability(model, settings, f"case {case.name!r} at {payload_kg:g} kg")
    n = settings.segments_per_link
    base = [_addr(model, "base_x"), _addr(model, "base_y")]
    act = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a): a for a in range(model.nu)}
    links = []
    for i in range(arm.n_links):
        li = i + 1
        hq, hd = _addr(model, f"joint{li}")
        chain = settings.link_model == "hinge_chain"
        vy = [] if chain else [_addr(model, f"link{li}_v{k}_y") for k in range(2, n)]
        tip = [] if chain else [_addr(model, f"tip{li}_{s}") for s in ("x", "y", "r")]
        hinges = [_addr(model, f"link{li}_h{k}") for k in range(1, n + 1)] if chain else []

        def ints(pairs, which):
            return np.array([p[which] for p in pairs], dtype=np.int64)

        links.append(LinkAddresses(
            hinge_qpos=hq, hinge_dof=hd, vertex_y_qpos=ints(vy, 0), vertex_y_dof=ints(vy, 1),
            tip_qpos=ints(tip, 0), tip_dof=ints(tip, 1), fit=_fit_matrix(arm, i, n),
            half_segment_m=0.5 * case.links[i].length_m / n, chain_qpos=ints(hinges, 0), chain_dof=ints(hinges, 1)))
    return MujocoArm(
        model=model, xml=xml, payload_kg=float(payload_kg), settings=settings,
        base_qpos=np.array([a for a, _ in base]), base_dof=np.array([d for _, d in base]),
        base_actuators=np.array([act["base_x"], act["base_y"]]),
        joint_actuators=np.array([act[f"motor{i + 1}"] for i in range(arm.n_links)]),
        links=tuple(links),
        end_effector_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "end_effector"),
        base_drive_mass_kg=base_drive_mass_kg(case, payload_kg, settings),
        base_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base"))


def analytic_state(marm: MujocoArm, arm: ArmModel, qpos: np.ndarray, qvel: np.ndarray,
                   q: np.ndarray, qd: np.ndarray) -> None:
    """Fill the analytic q, q̇ (shape (..., n_q)) from MuJoCo states ``qpos``, ``qvel`` (shape (..., nq), (..., nv)):
    one state or many (see the module docstring)."""
    q[..., 0:2] = qpos[..., marm.base_qpos]
    qd[..., 0:2] = qvel[..., marm.base_dof]
    for i, la in enumerate(marm.links):
        ti = arm.theta_index[i]
        q[..., ti] = qpos[..., la.hinge_qpos]
        qd[..., ti] = qvel[..., la.hinge_dof]
        data, rate = la.shape_data(qpos, qvel)
        sl = arm.link_flex_slice(i)
        q[..., sl] = data @ la.fit.T
        qd[..., sl] = rate @ la.fit.T

