"""Plant configuration schema (SI units; names carry the unit).

Every field without a default is physical data that must be given in the YAML.  Fields with
a default are numerical or output options.  Values the paper does not give carry an
``assumption`` text (see ``tow_runtime.config.assumptions``) and are labelled in the shipped
YAML files too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal, Optional

from tow_runtime.config import (ConfigError, apply_overrides, build, build_section, load_yaml_tree,
                                 resolve_path, spec)

from .faults import FaultConfig, check_schedule, parse_fault_option
from .turbulence import TurbulenceConfig

Vec3 = tuple[float, ...]


@dataclass(frozen=True, kw_only=True)
class AtmosphereConfig:
    altitude_m: Optional[float] = spec(None, ge=-500.0, le=11000.0, doc="optional cross-check only: the air is the ISA at the tug's altitude "
                                       "tug.initial_altitude_m (ASSUMPTION, docs/physics.md \"Air\"); if given it must equal it (m)")
    temperature_offset_K: float = spec(0.0, ge=-60.0, le=60.0, doc="ISA temperature offset (K); 0 = standard day")


@dataclass(frozen=True, kw_only=True)
class TugManeuverConfig:
    t_start_s: float = spec(ge=0.0, doc="time the transition into this flight condition starts (s)")
    kind: Literal["level", "turn", "climb"] = spec(doc="flight condition entered")
    transition_s: float = spec(gt=0.0, doc="duration of the smooth (cosine) transition (s)")
    turn_rate_dps: Optional[float] = spec(None, ge=-30.0, le=30.0, doc="turn rate for kind=turn (deg/s, + = right turn)")
    bank_deg: Optional[float] = spec(None, gt=-80.0, lt=80.0, doc="bank angle for kind=turn (deg); alternative to turn_rate_dps")
    climb_angle_deg: float = spec(0.0, ge=-30.0, le=30.0, doc="flight path angle (deg, + = climb); any kind may combine a climb angle")

    def validate(self):
        if self.kind == "turn":
            if (self.turn_rate_dps is None) == (self.bank_deg is None):
                raise ValueError("turn_rate_dps: a turn needs exactly one of turn_rate_dps or bank_deg")
        elif self.turn_rate_dps is not None or self.bank_deg is not None:
            raise ValueError(f"kind: '{self.kind}' takes neither turn_rate_dps nor bank_deg ({self.kind!r})")
        if self.kind == "climb" and self.climb_angle_deg == 0.0:
            raise ValueError("climb_angle_deg: kind=climb needs a non-zero climb_angle_deg (0.0)")


@dataclass(frozen=True, kw_only=True)
class TugConfig:
    speed_mps: float = spec(gt=1.0, le=400.0, doc="true airspeed of the tug, constant (m/s)")
    initial_altitude_m: float = spec(ge=0.0, le=11000.0, doc="altitude of the tug at t=0 (m); NED origin is on the ground below")
    tow_point_body_m: Vec3 = spec(length=3, doc="tow point P in tug body axes (x fwd, y right, z down) from the tug c.g. (m)")
    angle_of_attack_deg: float = spec(ge=-10.0, le=20.0, doc="tug angle of attack: pitch attitude = flight-path angle + this (deg)")
    mass_kg: float = spec(gt=0.0, doc="tug mass (kg): sets the wake vortex circulation")
    wingspan_m: float = spec(gt=0.0, doc="tug wing span (m): sets the wake vortex spacing")
    maneuvers: tuple[TugManeuverConfig, ...] = spec(default_factory=tuple, doc="timed sequence of flight conditions; empty = straight and level")

    def validate(self):
        last = -1.0
        for i, m in enumerate(self.maneuvers):
            if m.t_start_s < last:
                raise ValueError(f"maneuvers[{i}].t_start_s: maneuvers must start after the previous transition ended ({m.t_start_s})")
            last = m.t_start_s + m.transition_s


@dataclass(frozen=True, kw_only=True)
class FlowConfig:
    model: Literal["uniform", "wake"] = spec(doc="uniform flow, or the tug's trailing-vortex wake superposed")
    wind_ned_mps: Vec3 = spec(length=3, doc="steady wind, Earth NED axes (m/s)")
    wake_core_radius_m: Optional[float] = spec(None, gt=0.0, doc="vortex core radius (m)",
                                               assumption="Not in the paper. Lamb-Oseen core; a few % of span is typical for a young wake.")
    wake_span_factor: float = spec(math.pi / 4.0, gt=0.0, le=1.0, doc="vortex spacing / span (pi/4 = elliptic loading)",
                                   assumption="elliptic spanwise loading of the tug wing")

    def validate(self):
        if self.model == "wake" and self.wake_core_radius_m is None:
            raise ValueError("wake_core_radius_m: required for model=wake (None)")


@dataclass(frozen=True, kw_only=True)
class CableConfig:
    diameter_m: float = spec(gt=0.0, le=0.2, doc="cable diameter d_c (m); paper 0.0239 ft = 7.2847e-3 m")
    mass_per_length_kg_per_m: float = spec(gt=0.0, doc="cable mass per length (kg/m); paper 0.04 lb/ft = 0.059527 kg/m")
    length_m: float = spec(gt=0.0, le=20000.0, doc="deployed cable length at t=0 (m)")
    n_segments: int = spec(ge=1, le=2000, doc="number of segments = number of masses n including the vehicle (paper's n)")
    drag_model: Literal["paper_mach", "constant"] = spec(doc="paper_mach: C_c(M_n), pi*C_f(M_p) of Sec. IV; constant: the two constants below")
    crossflow_cd: Optional[float] = spec(None, gt=0.0, doc="constant crossflow drag coefficient C_c (drag_model=constant)")
    tangential_picf: Optional[float] = spec(None, ge=0.0, doc="constant pi*C_f (drag_model=constant)")
    aerodynamics: bool = spec(True, doc="false switches off all cable aerodynamics (validation runs)")
    attached: bool = spec(True, doc="false: the vehicle flies free, no cable (the free vehicle of Sec. III's SCAS synthesis)")
    deploy_segment_length_m: Optional[float] = spec(None, gt=0.0, doc="nominal length of the segments created during deployment and of the inner segments (m); default length_m / n_segments")
    split_fraction: float = spec(1.5, gt=1.0, le=3.0, doc="deployment: the top segment splits when longer than this x nominal length")
    merge_fraction: float = spec(0.25, gt=0.0, lt=1.0, doc="retrieval: the top segment merges into the next when shorter than this x nominal length")
    tension_model: Literal["bilateral", "unilateral"] = spec(
        "bilateral", doc="bilateral (default, the paper's model): inextensible segments, a tension may come out negative (the model's cable pushing; counted in summary.json); unilateral: tensions >= 0, a segment may be shorter than its length (slack) but never longer, slack-taut transitions are inelastic (docs/physics.md, 'Slack cable')",
        assumption="unilateral is not in the paper: a slack segment is a straight chord (no sag or bending), it snaps taut inelastically (no restitution)")
    drag_lumping: Literal["paper", "midpoint", "node"] = spec(
        doc="where Eq. (10)'s drag of a segment acts (docs/physics.md, 'Lumping'). paper: Eqs. (4), (10) as written, "
            "the whole drag of segment j evaluated with the velocity of its lower mass m_j (relative to the air there) "
            "and acting on m_j (segment 1's on the vehicle mass, none on P: the force on the tug is the top segment's "
            "tension); midpoint: evaluated with the mean of the two end velocities relative to the air at the "
            "segment's midpoint, half on each end (the top segment's upper half on the tug); node: MoorDyn's, each "
            "end carries half of the segment, evaluated with that end's own velocity and air",
        assumption="paper: segment 1's drag is added to the vehicle's aerodynamic force A_1 (the text also calls A_1 "
                   "'the aerodynamic force on the towed vehicle' and does not say whether the drag of segment 1 is "
                   "included); midpoint and node are not the paper's")

    def validate(self):
        if self.drag_model == "constant" and (self.crossflow_cd is None or self.tangential_picf is None):
            raise ValueError("crossflow_cd: drag_model=constant needs crossflow_cd and tangential_picf (None)")

    @property
    def segment_length_m(self) -> float:
        return self.deploy_segment_length_m or self.length_m / self.n_segments


# Stability derivatives the model does not have (structurally zero): not in Table 1 and not
# given elsewhere in the paper.  ASSUMPTION, labelled in config/vehicles/table1.yaml and
# docs/physics.md; tests/test_zero_derivatives.py holds that the aerodynamics indeed do not
# respond to them.  name -> (input, output coefficient) of dynamics.vehicle_aero.
ZERO_DERIVATIVES = {
    "CL_q": ("q", "CZ"), "CL_alphadot": ("alpha_dot", "CZ"), "Cm_alphadot": ("alpha_dot", "Cm"),
    "CY_p": ("p", "CY"), "CY_r": ("r", "CY"), "CY_betadot": ("beta_dot", "CY"), "Cn_betadot": ("beta_dot", "Cn"),
    "Cn_p": ("p", "Cn"), "Cl_r": ("r", "Cl"), "Cl_q": ("q", "Cl"), "Cm_p": ("p", "Cm"), "Cm_r": ("r", "Cm"),
    "Cl_alpha": ("alpha", "Cl"), "Cm_beta": ("beta", "Cm"), "Cn_alpha": ("alpha", "Cn"),
    "CX_alpha": ("alpha", "CX"), "CX_beta": ("beta", "CX"),
    "Cl_dr": ("rudder", "Cl"), "Cl_de": ("elevator", "Cl"), "Cn_da": ("aileron", "Cn"), "Cm_da": ("aileron", "Cm"),
    "CY_da": ("aileron", "CY"), "CL_da": ("aileron", "CZ"), "Cn_de": ("elevator", "Cn"), "Cm_dr": ("rudder", "Cm"),
    "CY_de": ("elevator", "CY"), "CL_dr": ("rudder", "CZ"),
}


@dataclass(frozen=True, kw_only=True)
class VehicleConfig:
    mass_kg: float = spec(gt=0.0, doc="Table 1: m = 30.91 kg")
    length_m: float = spec(gt=0.0, doc="Table 1: 1.76 m (drawing only)")
    ref_area_m2: float = spec(gt=0.0, doc="Table 1: S = 0.0324 m^2")
    ref_length_m: float = spec(gt=0.0, doc="Table 1: c = 0.203 m (all moment coefficients and rate nondimensionalisation c/2V)")
    x_cr_m: float = spec(doc="Table 1: X_CR = 0.889 m (reference point station; recorded, not used by the derivative model)")
    inertia_kg_m2: Vec3 = spec(length=3, gt=0.0, doc="Table 1: principal inertias (I_x, I_y, I_z)")
    CL_alpha: float = spec(doc="Table 1 (1/rad)")
    Cm_alpha: float = spec(doc="Table 1 (1/rad)")
    Cm_q: float = spec(doc="Table 1 (per rad, q nondimensionalised with c/2V)")
    CL_de: float = spec(doc="Table 1 (1/rad), read as C_L_delta_e (NOTES.md)")
    Cm_de: float = spec(doc="Table 1 (1/rad), read as C_m_delta_e (NOTES.md)")
    Cl_p: float = spec(doc="Table 1 (per rad, p nondimensionalised with c/2V)")
    Cl_da: float = spec(doc="Table 1 (1/rad)")
    CY_beta: float = spec(doc="side-force slope (1/rad)", assumption="pitch/yaw symmetry: CY_beta = -CL_alpha")
    Cn_beta: float = spec(doc="yawing-moment slope (1/rad)", assumption="pitch/yaw symmetry: Cn_beta = -Cm_alpha")
    Cn_r: float = spec(doc="yaw damping (per rad, c/2V)", assumption="pitch/yaw symmetry: Cn_r = Cm_q")
    CY_dr: float = spec(doc="side force per rudder (1/rad)", assumption="pitch/yaw symmetry with the paper's yaw-SCAS sign convention: CY_dr = +CL_de")
    Cn_dr: float = spec(doc="yawing moment per rudder (1/rad)", assumption="pitch/yaw symmetry with the paper's yaw-SCAS sign convention: Cn_dr = +Cm_de")
    Cl_beta: float = spec(doc="dihedral effect (1/rad)", assumption="not in Table 1; 0 for a cruciform body")
    CD0: float = spec(ge=0.0, doc="zero-lift axial force coefficient", assumption="not in Table 1")
    induced_drag_k: float = spec(ge=0.0, doc="nonlinear model: C_X = -(CD0 + k (C_Z^2 + C_Y^2))", assumption="not in Table 1")
    CN_max: float = spec(gt=0.0, doc="nonlinear model: normal/side force coefficients saturate smoothly at +-CN_max", assumption="not in Table 1")
    aero_model: Literal["linear", "nonlinear"] = spec(doc="linear stability-derivative model or the nonlinear option (saturation, induced drag)")
    attach_point_body_m: Vec3 = spec((0.0, 0.0, 0.0), length=3, doc="cable attachment in body axes from the c.g. (m); (0,0,0) = c.g. as in Secs. II-IV")
    thrust_N: float = spec(0.0, ge=0.0, doc="constant thrust along body x (N); 0 for the unpowered tow target (free-flight checks only)")
    wing_span_m: Optional[float] = spec(None, gt=0.0, le=20.0, doc="tip-to-tip span b of the wing pair carrying the ailerons (m), "
                                        "body y axis; used only by wake_strip_points > 1",
                                        assumption="not in the paper (Table 1 gives S = body cross-section, c = diameter)")
    wake_strip_points: int = spec(1, ge=1, le=64, doc="beyond the paper: spanwise stations at which the tug's wake is "
                                  "sampled (strip theory, docs/physics.md 'Wake across the span'); 1 = the paper's c.g. "
                                  "evaluation. The station mean is the c.g. relative wind, the spanwise upwash gradient a "
                                  "rolling moment through C_l_p. Uniform flow: no effect")

    def validate(self):
        if self.wake_strip_points > 1 and self.wing_span_m is None:
            raise ValueError(f"wing_span_m: required for wake_strip_points = {self.wake_strip_points} (None)")


@dataclass(frozen=True, kw_only=True)
class ActuatorConfig:
    natural_frequency_hz: float = spec(gt=0.0, doc="Eq. (14) bandwidth, 10 Hz")
    damping_ratio: float = spec(gt=0.0, le=2.0, doc="Eq. (14) damping", assumption="zeta not given in the paper; 0.7")
    gain: float = spec(gt=0.0, doc="K_ACT as a dimensionless rad/rad gain (the 2 deg/V scale lives in the autopilot's bookkeeping)")
    scale_error: float = spec(ge=-0.5, le=0.5, doc="epsilon of Eq. (14): feed-through error proportional to the input")
    max_deflection_rad: float = spec(gt=0.0, le=1.0, doc="position limit (rad)", assumption="not in the paper; 20 deg")
    max_rate_rad_s: float = spec(gt=0.0, doc="rate limit (rad/s)", assumption="not in the paper; 300 deg/s, a fast dc servo")
    aileron_max_deflection_rad: Optional[float] = spec(
        None, gt=0.0, le=1.0, doc="aileron position limit (rad); none = max_deflection_rad. The paper's D = 27.3 N m is 'the "
        "steady-state rolling moment generated by the maximum aileron deflection': with Table 1 at 100 m/s, sea level, "
        "delta_a,max = D / (qbar S c C_l_da) = 27.3 / 612.3 = 0.04458 rad (2.554 deg) (docs/physics.md, 'Aileron authority')")

    @property
    def limits_rad(self) -> tuple[float, float, float]:
        """Position limits (aileron, elevator, rudder) in rad."""
        a = self.aileron_max_deflection_rad
        return (self.max_deflection_rad if a is None else a, self.max_deflection_rad, self.max_deflection_rad)


@dataclass(frozen=True, kw_only=True)
class ReelConfig:
    profile: Literal["hold", "constant_rate", "ramp"] = spec(doc="hold; constant_rate from start_s to end_s; ramp: the Sec. IV cosine ramp-up / constant / cosine ramp-down")
    min_length_m: float = spec(gt=0.0, doc="shortest deployed length the reel allows (m)")
    max_length_m: float = spec(gt=0.0, doc="longest deployed length the reel allows (m)")
    start_s: float = spec(0.0, ge=0.0, doc="time the reel starts (s)")
    rate_max_mps: float = spec(0.0, doc="peak reel rate (m/s): + deploys, - retrieves")
    ramp_s: float = spec(0.0, ge=0.0, doc="ramp: cosine ramp-up duration t_1 (s)")
    ramp_down_start_s: float = spec(0.0, ge=0.0, doc="ramp: time after start_s the ramp-down begins, t_2 (s)")
    end_s: float = spec(0.0, ge=0.0, doc="time after start_s the reel stops (s); ramp: t_2 + ramp-down duration")

    def validate(self):
        if self.max_length_m < self.min_length_m:
            raise ValueError(f"max_length_m: must be >= min_length_m = {self.min_length_m} m "
                             f"(got max_length_m = {self.max_length_m} m)")
        if self.profile == "ramp":
            if not (0 < self.ramp_s <= self.ramp_down_start_s < self.end_s):
                raise ValueError(f"ramp_s: ramp needs 0 < ramp_s <= ramp_down_start_s < end_s ({self.ramp_s}, {self.ramp_down_start_s}, {self.end_s})")
        if self.profile == "constant_rate" and self.end_s <= 0:
            raise ValueError(f"end_s: constant_rate needs end_s > 0 ({self.end_s})")


@dataclass(frozen=True, kw_only=True)
class TrimConfig:
    by: Literal["angles", "cable_angles", "free_flight", "passive"] = spec(doc="angles: given alpha/beta; cable_angles: solve for the Phi_T/Theta_T position; free_flight: steady wings-level flight of the free vehicle (cable.attached=false) at the tug speed; passive: surfaces fixed at zero, the pitch attitude where the aerodynamic and tether moments balance (a model without controls, Sec. V)")
    alpha_deg: float = spec(0.0, ge=-30.0, le=30.0, doc="by=angles: vehicle angle of attack (deg)")
    beta_deg: float = spec(0.0, ge=-30.0, le=30.0, doc="by=angles: vehicle sideslip (deg)")
    phi_t_deg: float = spec(0.0, ge=-180.0, le=180.0, doc="by=cable_angles: cable azimuth Phi_T at the vehicle (deg)")
    theta_t_deg: float = spec(30.0, gt=0.0, lt=180.0, doc="by=cable_angles: cable elevation Theta_T (deg, from the trailing direction)")
    roll_deg: float = spec(0.0, ge=-90.0, le=90.0, doc="vehicle roll attitude at trim (deg); the roll SCAS holds 0")


@dataclass(frozen=True, kw_only=True)
class PerturbationConfig:
    body_rates_radps: Vec3 = spec((0.0, 0.0, 0.0), length=3, doc="added to (p, q, r) of the initial state (rad/s)")
    at_s: float = spec(0.0, ge=0.0, doc="time the rate perturbation is applied (s)")


@dataclass(frozen=True, kw_only=True)
class DisturbanceConfig:
    roll_moment_Nm: float = spec(0.0, doc="external rolling moment D (N m), Fig. 5a")
    start_s: float = spec(0.0, ge=0.0, doc="time the disturbance moment starts (s)")
    turbulence: Optional[TurbulenceConfig] = spec(None, doc="Dryden turbulence, a frozen field along the flight path, seeded by the run's seed (core/turbulence.py, docs/faults.md)")


@dataclass(frozen=True, kw_only=True)
class ControlsConfig:
    mode: Literal["trim", "fixed", "autopilot"] = spec(doc="trim: hold the trim deflections; fixed: hold fixed_rad; autopilot: the autopilot section drives them")
    fixed_rad: Vec3 = spec((0.0, 0.0, 0.0), length=3, doc="mode=fixed: commanded (aileron, elevator, rudder) (rad)")


@dataclass(frozen=True, kw_only=True)
class SimConfig:
    duration_s: float = spec(gt=0.0, le=36000.0, doc="simulated duration (s)")
    plant_dt_s: float = spec(gt=0.0, le=0.1, doc="plant integration step (s)")
    integrator: Literal["rk4", "euler"] = spec("rk4", doc="fixed-step integrator")
    control_rate_hz: float = spec(100.0, gt=0.0, le=2000.0, doc="sensor/autopilot rate; must divide the plant rate")
    project_constraints: bool = spec(True, doc="project positions/velocities back onto the segment-length constraints after each step")

    def validate(self):
        ratio = 1.0 / (self.plant_dt_s * self.control_rate_hz)
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(f"control_rate_hz: plant steps per control period must be an integer ({ratio})")


@dataclass(frozen=True, kw_only=True)
class RecordConfig:
    state_rate_hz: float = spec(100.0, gt=0.0, doc="rate of odometry, tension, reel, surfaces topics")
    cable_rate_hz: float = spec(20.0, gt=0.0, doc="rate of /tow/cable/points")
    clock_rate_hz: float = spec(100.0, gt=0.0, doc="rate of /clock")


@dataclass(frozen=True, kw_only=True)
class ScenarioConfig:
    name: str = spec(doc="scenario name")
    description: str = spec("", doc="free text")
    atmosphere: AtmosphereConfig = spec()
    tug: TugConfig = spec()
    flow: FlowConfig = spec()
    cable: CableConfig = spec()
    vehicle: VehicleConfig = spec()
    actuator: ActuatorConfig = spec()
    reel: ReelConfig = spec()
    sim: SimConfig = spec()
    trim: TrimConfig = spec()
    controls: ControlsConfig = spec()
    perturbation: PerturbationConfig = spec(default_factory=PerturbationConfig)
    disturbance: DisturbanceConfig = spec(default_factory=DisturbanceConfig)
    record: RecordConfig = spec(default_factory=RecordConfig)
    seed: int = spec(0, ge=0, doc="seed of every random number generator of the run")
    faults: tuple[FaultConfig, ...] = spec(default_factory=tuple, doc="fault schedule (docs/faults.md); --fault adds entries")
    # Sections owned by other modules; validated by their own schemas (see load_scenario).
    sensors: Any = spec(None, doc="tow_sim.core.sensors.SensorsConfig")
    autopilot: Any = spec(None, doc="tow_autopilot.core.config.AutopilotConfig")
    network: Any = spec(None, doc="tow_sim.network config (node rates, lockstep timeout, failsafe)")
    expect: Any = spec(default_factory=tuple, doc="pass/fail criteria of the run: tow_sim.verdict.criteria.Criterion entries (docs/verdict.md), built by load_scenario")

    @property
    def air_altitude_m(self) -> float:
        """The one altitude of the ISA air every mass sees (m): the tug's initial altitude.
        ASSUMPTION (docs/physics.md "Air"): uniform air as in the paper's Eq. (10) (one rho), at the
        tug's altitude; the vehicle 35 m below the tug and a climbing tug see the same air."""
        return self.tug.initial_altitude_m

    def validate(self):
        alt = self.atmosphere.altitude_m
        if alt is not None and alt != self.tug.initial_altitude_m:
            raise ValueError(f"atmosphere.altitude_m: the air is the ISA at the tug's altitude tug.initial_altitude_m = "
                             f"{self.tug.initial_altitude_m:g} m (one altitude for the tug, the cable and the vehicle, "
                             f"docs/physics.md \"Air\"); drop the key or make the two equal ({alt:g})")
        if not self.cable.attached:
            if self.cable.n_segments != 1:
                raise ValueError(f"cable.n_segments: free flight (cable.attached=false) needs n_segments=1 ({self.cable.n_segments})")
            if self.trim.by != "free_flight":
                raise ValueError(f"trim.by: free flight (cable.attached=false) needs trim.by=free_flight ({self.trim.by})")
        elif self.trim.by == "free_flight":
            raise ValueError("trim.by: free_flight needs cable.attached=false (free_flight)")
        if self.cable.tension_model == "unilateral" and not self.sim.project_constraints:
            raise ValueError("cable.tension_model: unilateral needs sim.project_constraints=true (a slack segment is "
                             "snapped taut by the projection) (unilateral)")
        L0 = self.cable.length_m
        if not (self.reel.min_length_m <= L0 <= self.reel.max_length_m):
            raise ValueError(f"cable.length_m: outside the reel's [min_length_m, max_length_m] ({L0})")
        from .reel import ReelProfile  # local import: reel depends on config
        prof = ReelProfile.from_config(self.reel, L0)
        lo, hi = prof.length_extrema(self.sim.duration_s)
        if lo < self.reel.min_length_m - 1e-9 or hi > self.reel.max_length_m + 1e-9:
            raise ValueError(f"reel.profile: the profile takes the length to [{lo:.4g}, {hi:.4g}] m, outside the reel bounds [{self.reel.min_length_m}, {self.reel.max_length_m}] ({self.reel.profile})")


_SECTION_BUILDERS: dict[str, tuple[str, str]] = {
    "sensors": ("tow_sim.core.sensors", "SensorsConfig"),
    "autopilot": ("tow_autopilot.core.config", "AutopilotConfig"),
    "network": ("tow_sim.network_config", "NetworkConfig"),
}


def duration_overridden(overrides) -> bool:
    """True if ``--set`` overrides change sim.duration_s (the run is shortened or lengthened:
    criteria beyond its end are skipped, not refused)."""
    return any(str(o).partition("=")[0].strip() in ("sim.duration_s", "sim") for o in (overrides or []))


def add_fault_options(tree, fault_options: list[str] | None) -> None:
    """Append the ``--fault`` entries (``faults.parse_fault_option`` syntax) to the tree's
    ``faults`` list; their keys' origin is ``--fault``."""
    if not fault_options:
        return
    lst = tree.data.get("faults")
    if lst is None:
        lst = tree.data["faults"] = []
    if not isinstance(lst, list):
        raise ConfigError(tree.origin("faults"), "faults", "must be a list", lst)
    for text in fault_options:
        i = len(lst)
        try:
            entry = parse_fault_option(text)
        except ValueError as exc:
            raise ConfigError("--fault", f"faults[{i}]", str(exc), text) from None
        lst.append(entry)
        tree.origins[f"faults[{i}]"] = "--fault"


def load_scenario(path: str, overrides: list[str] | None = None,
                  fault_options: list[str] | None = None) -> ScenarioConfig:
    """Load and validate a scenario file (with includes, ``--set`` overrides and ``--fault``
    entries).

    The ``sensors``, ``autopilot`` and ``network`` sections are built into their owners'
    dataclasses; a section that is present is validated like the rest.  The fault schedule is
    checked against the run (windows inside it, targets it has).
    """
    import dataclasses
    import importlib

    tree = load_yaml_tree(path)
    apply_overrides(tree, overrides)
    add_fault_options(tree, fault_options)
    cfg = build(ScenarioConfig, tree)
    repl = {}
    if tree.data.get("expect") is not None:
        # the criteria section, owned by tow_sim.verdict (like the sections below): unique ids;
        # a window beyond the file's own duration is a mistake in the file, while a run shortened
        # with --set sim.duration_s=... skips the criteria beyond its end instead
        # (tow_sim.verdict.evaluate(skip_beyond=True), said in the verdict table)
        crit = importlib.import_module("tow_sim.verdict.criteria")
        repl["expect"] = build_section(crit.ExpectFile, {"expect": tree.data["expect"]}, tree, "").expect
        try:
            if tree.origin("sim.duration_s") != "--set":
                crit.check_criteria(repl["expect"], cfg.sim.duration_s)
        except ValueError as exc:
            key, _, rest = str(exc).partition(": ")
            raise ConfigError(tree.origin(key), key, rest) from None
    for key, (mod, cls) in _SECTION_BUILDERS.items():
        raw = tree.data.get(key)
        if raw is None:
            continue
        try:
            klass = getattr(importlib.import_module(mod), cls)
        except (ImportError, AttributeError):
            raise ConfigError(tree.origin(key), key, f"section not supported by this build ({mod}.{cls} missing)")
        repl[key] = build_section(klass, raw, tree, key)
        if key == "autopilot" and getattr(repl[key], "trim_table", None):
            # a relative trim-table path is relative to the file that names it (cwd for --set)
            p = resolve_path(tree, "autopilot.trim_table", repl[key].trim_table,
                             hint="make it with tow-sil trim-table")
            repl[key] = dataclasses.replace(repl[key], trim_table=p)
    if repl:
        cfg = dataclasses.replace(cfg, **repl)
    for i, key, problem in check_schedule(cfg.faults, cfg):
        k = f"faults[{i}].{key}"
        raise ConfigError(tree.origin(k), k, problem)
    return cfg
