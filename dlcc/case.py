"""Case files: a TOML description of one arm, its path, its motors and the DLCC task.

The schema is below as pydantic models (unknown keys are errors, so a typo is
caught). :func:`load_case` turns any problem into one :class:`CaseFileError`
that names the file, the field and the value. Paths are data: polynomials,
sinusoids, sums, straight segments and circular arcs with a speed profile;
nothing in a case file is ever evaluated as code.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, Discriminator, Field, Tag, ValidationError, field_validator, model_validator

from dlcc.case_table import CaseTable
from dlcc.controllers import BY_NAME as CONTROLLERS
from dlcc.controllers import ControlSpec, default_spec
from dlcc.errors import CaseFileError
from fem_model import paths as P
from fem_model.modes import first_clamped_free_frequency_hz

Positive = Annotated[float, Field(gt=0.0)]
NonNegative = Annotated[float, Field(ge=0.0)]
Point = tuple[float, float]


class _Strict(CaseTable):
    """Unknown keys are errors, values are final, a number is a number, inf / nan are refused
    (:class:`dlcc.case_table.CaseTable`)."""


#: Output steps a path must have at least (the constraints are checked at the output instants; the shipped cases
#: have 4000–20,000) and at most (each run keeps its state at every one: a million is ~0.3 GB per run of a
#: two-link arm).
MIN_OUTPUT_SAMPLES = 10
MAX_OUTPUT_SAMPLES = 1_000_000

#: Largest case file read [bytes]: the shipped ones are ~3 kB; a file this big is not a case.
MAX_CASE_BYTES = 1_000_000

#: What a case's ``name`` may be: it names the output folder (``out/<name>``), so no path parts.
NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


# ----------------------------------------------------------------- scalar functions of time
class PolynomialSpec(_Strict):
    """f(t) = Σ c_k t^k; ``coefficients`` in ascending powers of t [s]."""

    type: Literal["polynomial"]
    coefficients: list[float] = Field(min_length=1)


class SinusoidSpec(_Strict):
    """f(t) = offset + amplitude · sin(2π frequency_hz · t + phase_rad)."""

    type: Literal["sinusoid"]
    amplitude: float
    frequency_hz: float
    phase_rad: float = 0.0
    offset: float = 0.0


class ScalarSumSpec(_Strict):
    type: Literal["sum"]
    terms: list[ScalarSpec] = Field(min_length=1)


def _scalar_tag(v: Any) -> str:
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return "number"
    if isinstance(v, dict):
        return str(v.get("type", "missing-type"))
    return getattr(v, "type", "invalid")


ScalarSpec = Annotated[
    Annotated[float, Tag("number")]
    | Annotated[PolynomialSpec, Tag("polynomial")]
    | Annotated[SinusoidSpec, Tag("sinusoid")]
    | Annotated[ScalarSumSpec, Tag("sum")],
    Discriminator(_scalar_tag, custom_error_type="invalid_function",
                  custom_error_message="expected a number or a table with type = "
                  "'polynomial', 'sinusoid' or 'sum'"),
]


# ----------------------------------------------------------------- planar paths
class ProfileSpec(_Strict):
    """Speed profile along a segment or arc (see :mod:`fem_model.paths`)."""

    type: Literal["trapezoidal", "constant_acceleration", "quintic"]
    accel_fraction: Annotated[float, Field(gt=0.0, le=0.5)] = 0.25
    duration_s: Positive | None = None  # default: path.duration_s
    start_s: NonNegative = 0.0


class ComponentsSpec(_Strict):
    type: Literal["components"]
    x: ScalarSpec
    y: ScalarSpec


class SegmentSpec(_Strict):
    type: Literal["segment"]
    start: Point
    end: Point
    profile: ProfileSpec


class ArcSpec(_Strict):
    """Arc about ``center`` from ``start_angle_deg`` through ``sweep_deg`` (< 0: clockwise)."""

    type: Literal["arc"]
    center: Point
    radius_m: Positive
    start_angle_deg: float
    sweep_deg: float
    profile: ProfileSpec

    @model_validator(mode="after")
    def _nonzero_sweep(self) -> ArcSpec:
        if self.sweep_deg == 0.0:
            raise ValueError("sweep_deg must be non-zero")
        return self


class PlanarSumSpec(_Strict):
    type: Literal["sum"]
    terms: list[PlanarSpec] = Field(min_length=1)


PlanarSpec = Annotated[
    ComponentsSpec | SegmentSpec | ArcSpec | PlanarSumSpec, Field(discriminator="type")
]
ScalarSumSpec.model_rebuild()
PlanarSumSpec.model_rebuild()


# ----------------------------------------------------------------- the arm
class MotorSpec(_Strict):
    """DC motor torque–speed bounds U± = ±k1 − k2 q̇ (paper eq. 14)."""

    stall_torque_nm: Positive  # k1 = T_s
    speed_coefficient_nm_s_rad: NonNegative  # k2 = T_s / ω_nl


#: The stiffest link a case may have: its first clamped–free mode [Hz] (arm links ring at 1–1000 Hz, a MEMS cantilever
#: at up to some MHz; beyond this the steps and the eigenvalues leave double precision's range).
MAX_LINK_FREQUENCY_HZ = 1e8


class LinkSpecModel(_Strict):
    length_m: Positive
    mass_per_length_kg_m: Positive
    youngs_modulus_pa: Positive
    area_moment_m4: Positive
    n_elements: Annotated[int, Field(ge=1, le=64)] = 1
    hub_mass_kg: NonNegative = 0.0
    hub_inertia_kg_m2: NonNegative = 0.0
    damping_ratio: Annotated[float, Field(ge=0.0, lt=1.0)] = 0.0
    damping_stiffness_s: NonNegative = 0.0
    motor: MotorSpec

    @model_validator(mode="after")
    def _a_beam_that_can_ring(self) -> LinkSpecModel:
        """A first clamped–free mode above :data:`MAX_LINK_FREQUENCY_HZ` is no arm link (1e300 Pa gave 1e146 Hz, whose
        modes `dlcc modes` printed as 0 Hz and 140 digits and whose gains `dlcc controllers` gave as 0)."""
        first_hz = first_clamped_free_frequency_hz(self.length_m, self.mass_per_length_kg_m,
                                                   self.youngs_modulus_pa * self.area_moment_m4)
        if not first_hz <= MAX_LINK_FREQUENCY_HZ:
            raise ValueError(f"youngs_modulus_pa = {self.youngs_modulus_pa:g}, area_moment_m4 = "
                             f"{self.area_moment_m4:g}, mass_per_length_kg_m = {self.mass_per_length_kg_m:g} and "
                             f"length_m = {self.length_m:g} "
                             f"give a first clamped-free mode of {first_hz:.3g} Hz, above {MAX_LINK_FREQUENCY_HZ:g} Hz "
                             "(Euler-Bernoulli): no flexible link is that stiff; check the units (SI: Pa, m^4, kg/m)")
        return self


class PathSpec(_Strict):
    duration_s: Positive
    elbow: Literal["up", "down"] = "up"
    base: PlanarSpec
    end_effector: PlanarSpec | None = None
    joints: list[ScalarSpec] | None = None

    @model_validator(mode="after")
    def _one_reference(self) -> PathSpec:
        if (self.end_effector is None) == (self.joints is None):
            raise ValueError("give exactly one of path.end_effector (two-link arms) or path.joints")
        return self


class DlccSpec(_Strict):
    initial_payload_kg: Positive
    accuracy_bound_m: Positive
    payload_gyration_radius_m: NonNegative = 0.0
    #: at least 1e-9 kg: finer than that, the payloads of a bracket are within rounding of each other
    search_tolerance_kg: Annotated[float, Field(ge=1e-9)] = 1e-3
    search_max_kg: Positive = 1000.0
    # points of the exact search's scan below the capacity: it sees infeasible windows wider than capacity / (N + 1)
    search_scan_points: Annotated[int, Field(ge=0, le=100)] = 4

    @model_validator(mode="after")
    def _tolerance_below_the_limit(self) -> DlccSpec:
        if self.search_tolerance_kg >= self.search_max_kg:
            raise ValueError(f"search_tolerance_kg = {self.search_tolerance_kg:g} kg must be below search_max_kg = "
                             f"{self.search_max_kg:g} kg")
        return self


class SimulationSpec(_Strict):
    """Integration settings, chosen by the tolerance study of ``benchmarks/bench.py --convergence``.

    The default under the paper's law is the exponential method exprb43 at rtol 1e-5, atol 1e-7 (the Runge-Kutta
    pairs' default is rtol 1e-6, atol 1e-8: :data:`dlcc.simulation.DEFAULT_RTOL`). Against DOP853 at rtol
    1e-12 it puts C within 2.1e-7 (case 1), the peak deviation within 2.8e-8 and the peak torques within 2.4e-7
    relative, with torque errors ≤ 1.6e-4 N·m, in 0.72 of DOP853's time at rtol 1e-6 (14,667 right-hand sides
    against 51,133), whose errors are 2.1e-5, 5.9e-8, 5.1e-6 and 9.0e-4 N·m; the other cases in docs/speed.md.
    C, a ratio of small torque differences τ_e, is the sensitive output. Case 3's C (−8583 converged: the load
    barely changes the torque that binds) is 1.1e-3 off under exprb43 at rtol 1e-5 and 7.4e-2 under DOP853 at 1e-6.
    Its sign, and so its DLCC (0 kg: the arm exceeds a bound even without load), is the same at every tolerance. On a
    model whose fastest link mode is below 200 Hz (soft links) the paper's law runs DOP853, which is faster there
    (:data:`dlcc.simulation.EXPONENTIAL_FROM_HZ`)."""

    output_step_s: Positive = 5e-4
    #: the compiled integrator: "dop853" (Dormand-Prince 8(5,3), dlcc.integrator), "dopri5" (5(4)), "exprb43"
    #: (dlcc.exponential: the exponential Rosenbrock method, with the stiff linear part's Jacobian refreshed every
    #: 20 ms), or "auto": the controller's choice on the model a run integrates (dlcc.integration_choice): exprb43
    #: for the paper's law on links of 200 Hz and more (DOP853 below) and for fe_feedforward_pd on every model,
    #: falling back to DOP853 for a run whose Jacobian it cannot use; for joint_pd, whose stiff joint gain makes an
    #: explicit step stability-bound, exprb43 from 1000 Hz (reduced meshes) and DOPRI5 below; DOP853 for the
    #: open-loop sources
    method: Literal["auto", "dopri5", "dop853", "exprb43"] = "auto"
    #: relative and absolute tolerances of the step control (atol in metres and radians, and per second);
    #: rtol unset: the method's default (dlcc.simulation.DEFAULT_RTOL: 1e-5 for exprb43, 1e-6 for the Runge-Kutta
    #: pairs); atol unset: rtol / 100
    rtol: Annotated[float, Field(gt=0.0, le=1e-2)] | None = None  # above 1e-2 the peaks are off by percents
    #: at most 1e-4 (what rtol's cap gives unset): the links' deflections, 1e-4 to 1e-2 m, are resolved only below it
    atol: Annotated[float, Field(gt=0.0, le=1e-4)] | None = None
    divergence_deflection_fraction: Positive = 0.1
    #: Reduce each link to its fixed-interface modes below this frequency [Hz] plus its tip displacement and
    #: slope (Craig-Bampton, fem_model.reduction); unset: every finite-element coordinate. With 8 elements per
    #: link, 1000 Hz (two modes per link on the shipped cases) is within 0.07 % of the full 8-element model in
    #: peak deviation and peak torques at 1/100 to 1/230 of its cost (docs/speed.md).
    component_cutoff_hz: Positive | None = None


class MujocoSpec(_Strict):
    """Resolution of the MuJoCo cross-check (:mod:`mujoco_sim`), chosen by ``benchmarks/bench_mujoco.py --table``.

    ``integrator`` and ``timestep_s`` default by link model (:data:`mujoco_sim.LINK_MODEL_DEFAULTS`): the
    hinge chain under ``implicitfast`` at h = 2.5e-5 s, which keeps every joint-servo comparison of the
    three cases within 2 % in peak deviation and 0.05 in deviation NRMSE at under 0.5 s of wall time per
    simulated second (``discrete`` at 1e-5 s was within 4.2 % at twice the cost, through its numerical
    damping); the flex rod under ``discrete`` (MuJoCo integrates flex elasticity implicitly only
    there) at 2e-5 s (docs/mujoco.md, "Link models")."""

    link_model: Literal["flex", "hinge_chain"] = "hinge_chain"
    segments_per_link: Annotated[int, Field(ge=3, le=200)] = 10
    timestep_s: Positive | None = None
    control_period_s: Positive = 5e-4
    constraint_timeconst_s: Positive = 1e-5
    integrator: Literal["discrete", "implicitfast"] | None = None


class BaseSpec(_Strict):
    mass_kg: NonNegative = 0.0


class Case(_Strict):
    """A whole case file."""

    name: str
    description: str = ""
    links: list[LinkSpecModel] = Field(min_length=1, max_length=12)
    base: BaseSpec = BaseSpec()
    path: PathSpec
    control: ControlSpec = Field(default_factory=lambda: default_spec("feedback_linearization"))
    dlcc: DlccSpec
    simulation: SimulationSpec = SimulationSpec()
    mujoco: MujocoSpec = MujocoSpec()

    @field_validator("name")
    @classmethod
    def _name_is_a_plain_name(cls, v: str) -> str:
        if not NAME_PATTERN.fullmatch(v):
            raise ValueError("must be a plain name (letters, digits, '.', '_', '-', starting with a letter or "
                             "digit, at most 100 characters): it names the output folder")
        return v

    @model_validator(mode="after")
    def _output_samples_in_range(self) -> Case:
        samples = self.path.duration_s / self.simulation.output_step_s
        if samples < MIN_OUTPUT_SAMPLES:
            raise ValueError(f"simulation.output_step_s = {self.simulation.output_step_s:g} s leaves {samples:.3g} "
                             f"output steps on the {self.path.duration_s:g} s path, fewer than {MIN_OUTPUT_SAMPLES}: "
                             "the constraints are checked at the output instants")
        if samples > MAX_OUTPUT_SAMPLES:
            raise ValueError(f"path.duration_s / simulation.output_step_s = {samples:.3g} output steps, more than "
                             f"{MAX_OUTPUT_SAMPLES:,} (each run keeps its state at every one): raise output_step_s "
                             "or shorten the path")
        return self

    @model_validator(mode="after")
    def _profiles_start_within_the_path(self) -> Case:
        """A segment's or arc's speed profile that starts at or after the path's end never moves the arm (one that
        starts within it and ends after is cut off with the path, and is allowed)."""
        for where, profile in _profiles(self.path, "path"):
            if profile.start_s >= self.path.duration_s:
                raise ValueError(f"{where}.start_s = {profile.start_s:g} s is not before the path's end "
                                 f"(path.duration_s = {self.path.duration_s:g} s): that motion never starts")
        return self

    @model_validator(mode="after")
    def _reference_matches_links(self) -> Case:
        if self.path.end_effector is not None and len(self.links) != 2:
            raise ValueError(f"path.end_effector needs exactly 2 links (inverse kinematics), the case "
                             f"has {len(self.links)}; give path.joints instead")
        if self.path.joints is not None and len(self.path.joints) != len(self.links):
            raise ValueError(f"path.joints has {len(self.path.joints)} entries for {len(self.links)} links")
        return self


def _profiles(spec: BaseModel | list, where: str):
    """(dotted place, spec) of every speed profile under ``spec`` (segments and arcs of a path, in sums too)."""
    items = enumerate(spec) if isinstance(spec, list) else ((k, getattr(spec, k)) for k in type(spec).model_fields)
    for key, value in items:
        place = f"{where}[{key}]" if isinstance(spec, list) else f"{where}.{key}"
        if isinstance(value, ProfileSpec):
            yield place, value
        elif isinstance(value, (BaseModel, list)):
            yield from _profiles(value, place)


# ----------------------------------------------------------------- loading
def models_dir() -> Path:
    """Folder holding the shipped case files (``models/`` of the source tree or the wheel)."""
    here = Path(__file__).resolve().parent
    for cand in (here / "models", here.parent / "models"):
        if (cand / "case1.toml").is_file():
            return cand
    raise CaseFileError(f"cannot find the shipped case files next to {here}")


def resolve_case_path(name_or_path: str) -> Path:
    """A case file path from a path, or from a shipped case name such as ``case1``."""
    p = Path(name_or_path)
    shipped = models_dir() / f"{name_or_path}.toml"
    if p.suffix == ".toml" or p.is_file() or (p.exists() and not shipped.is_file()):
        if not p.is_file():
            raise CaseFileError(f"case file {str(p)!r} " + ("is a folder, not a case file" if p.is_dir() else
                                                           "is not a file" if p.exists() else "does not exist"))
        return p
    if shipped.is_file():  # a shipped name, even where a folder of that name is here (out/ holds out/case1)
        return shipped
    names = ", ".join(sorted(f.stem for f in models_dir().glob("*.toml")))
    raise CaseFileError(f"no case file {name_or_path!r}: give a .toml path or one of: {names}")


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("number", "polynomial", "sinusoid", "sum", "components", "segment", "arc", *CONTROLLERS):
            continue  # union tags add nothing for a reader
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def format_validation_error(source: str, err: ValidationError) -> str:
    lines = []
    for e in err.errors(include_url=False):
        got = e.get("input")
        shown = "" if isinstance(got, dict) else f" (got {got!r})"
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"] == "union_tag_not_found":  # pydantic: "Unable to extract tag using discriminator 'type'"
            msg = "needs a `type`, which says what kind of table it is (see the shipped case files)"
        elif isinstance(got, dict) and "type" in got and e["type"] == "invalid_controller":
            shown = f" (got type = {got['type']!r})"
        lines.append(f"  field {_loc(e['loc'])}: {msg}{shown}")
    head = f"case file {source}: {len(lines)} problem{'s' if len(lines) > 1 else ''}"
    return head + "\n" + "\n".join(lines)


def parse_case(data: dict, source: str = "<memory>") -> Case:
    """Validate a case given as a dict (as read from TOML)."""
    try:
        return Case.model_validate(data)
    except ValidationError as err:
        raise CaseFileError(format_validation_error(source, err)) from None


def load_case(name_or_path: str | Path) -> tuple[Case, str]:
    """Read and validate a case file.

    Returns
    -------
    case : Case
    text : str
        The TOML text as read (for logs and provenance).
    """
    path = resolve_case_path(str(name_or_path))
    text = read_case_text(path)
    return parse_case(parse_case_text(text, path), repr(str(path))), text


def read_case_text(path: Path) -> str:
    """The text of a case file: at most :data:`MAX_CASE_BYTES`, UTF-8 (CaseFileError otherwise)."""
    try:
        size = path.stat().st_size
        if size > MAX_CASE_BYTES:
            raise CaseFileError(f"case file {str(path)!r} is {size} bytes, more than a case file can be "
                                f"({MAX_CASE_BYTES} bytes): is it the right file?")
        raw = path.read_bytes()
    except OSError as err:
        raise CaseFileError(f"cannot read case file {str(path)!r}: {err.strerror}") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise CaseFileError(f"case file {str(path)!r} is not a UTF-8 text file (byte {err.start}): "
                            "a case file is TOML text") from None


def parse_case_text(text: str, path: Path | str = "<memory>") -> dict:
    """The TOML table of a case file's text (CaseFileError naming the file on bad or empty TOML)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseFileError(f"case file {str(path)!r} is not valid TOML: {err}") from None
    if not data:
        raise CaseFileError(f"case file {str(path)!r} is empty: see models/case1.toml for a complete case")
    return data


# ----------------------------------------------------------------- spec → path objects
def scalar_function(spec: Any) -> P.ScalarFunction:
    if isinstance(spec, (int, float)):
        return P.Constant(float(spec))
    if isinstance(spec, PolynomialSpec):
        return P.Polynomial(tuple(spec.coefficients))
    if isinstance(spec, SinusoidSpec):
        return P.Sinusoid(spec.amplitude, spec.frequency_hz, spec.phase_rad, spec.offset)
    if isinstance(spec, ScalarSumSpec):
        return P.ScalarSum(tuple(scalar_function(t) for t in spec.terms))
    raise TypeError(f"not a scalar function spec: {spec!r}")


def _profile(spec: ProfileSpec, distance_m: float, default_duration_s: float) -> P.SpeedProfile:
    return P.SpeedProfile(spec.type, distance_m, spec.duration_s or default_duration_s,
                          spec.accel_fraction, spec.start_s)


def planar_path(spec: Any, default_duration_s: float) -> P.PlanarPath:
    if isinstance(spec, ComponentsSpec):
        return P.Components(scalar_function(spec.x), scalar_function(spec.y))
    if isinstance(spec, SegmentSpec):
        dist = math.dist(spec.start, spec.end)
        return P.Segment(tuple(spec.start), tuple(spec.end), _profile(spec.profile, dist, default_duration_s))
    if isinstance(spec, ArcSpec):
        sweep = math.radians(spec.sweep_deg)
        prof = _profile(spec.profile, spec.radius_m * abs(sweep), default_duration_s)
        return P.Arc(tuple(spec.center), spec.radius_m, math.radians(spec.start_angle_deg),
                     math.copysign(1.0, sweep), prof)
    if isinstance(spec, PlanarSumSpec):
        return P.PlanarSum(tuple(planar_path(t, default_duration_s) for t in spec.terms))
    raise TypeError(f"not a planar path spec: {spec!r}")


def with_overrides(case: Case, n_elements: int | None = None, component_cutoff_hz: float | None = None) -> Case:
    """The case with every link's element count and the component-mode cut-off replaced, re-validated by the schema.

    ``None`` keeps the case's value; a cut-off of ``inf`` means the full mesh (the field unset). A bad value is one
    :class:`CaseFileError` naming the field it lands in (``links.0.n_elements``, ``simulation.component_cutoff_hz``).
    """
    if n_elements is None and component_cutoff_hz is None:
        return case
    data = case.model_dump(mode="json", exclude_none=True)
    if n_elements is not None:
        for link in data["links"]:
            link["n_elements"] = n_elements
    if component_cutoff_hz is not None:
        if math.isinf(component_cutoff_hz) and component_cutoff_hz > 0:
            data["simulation"].pop("component_cutoff_hz", None)
        else:
            data["simulation"]["component_cutoff_hz"] = component_cutoff_hz
    try:
        return Case.model_validate(data)
    except ValidationError as err:
        problems = []
        for e in err.errors(include_url=False):  # one line per field, not per link
            line = f"{_loc(e['loc'])}: {e['msg'].removeprefix('Value error, ')} (got {e.get('input')!r})"
            line = re.sub(r"^links\[\d+\]", "links[*]", line)
            if line not in problems:
                problems.append(line)
        asked = ", ".join(f"{k} = {v!r}" for k, v in (("n_elements", n_elements),
                                                        ("component_cutoff_hz", component_cutoff_hz)) if v is not None)
        raise CaseFileError(f"{case.name} with {asked}: " + "; ".join(problems)) from None


def with_controller(case: Case, case_text: str, controller: str) -> tuple[Case, str]:
    """The case with controller ``controller`` at its default gains in place of its ``[control]`` table.

    Returns the new case and a TOML text that reproduces it (for logs and ``replay --resimulate``):
    the original file's data (or the case's, if the text is not this case) with the new table,
    re-serialized, under a comment that says so.
    The original text is returned unchanged when the case already uses that controller at its defaults.

    Raises
    ------
    CaseFileError
        If ``controller`` is not a known controller.
    """
    import tomli_w

    if controller not in CONTROLLERS:
        raise CaseFileError(f"unknown controller {controller!r}: choose one of {', '.join(CONTROLLERS)}")
    spec = default_spec(controller)
    if case.control == spec:
        return case, case_text
    data = tomllib.loads(case_text) if case_text else None
    if data is None or parse_case(data) != case:  # the text is not this case (e.g. a changed duration)
        data = case.model_dump(mode="json", exclude_none=True)
    data["control"] = spec.model_dump(exclude_none=True)
    text = (f"# Case {case.name!r} with its [control] table replaced by controller {controller!r} at its "
            "default gains (--controller).\n" + tomli_w.dumps(data))
    return parse_case(data, f"{case.name!r} with controller {controller!r}"), text
