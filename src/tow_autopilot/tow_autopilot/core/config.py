"""Autopilot configuration (the scenario's ``autopilot:`` section).

Values from the paper cite their source (Table 2: roll, Table 3: pitch/yaw, Eqs.); everything
else carries an ``assumption`` text (``tow_runtime.config.assumptions(AutopilotConfig)`` lists
them).  Units are in the names.  The loop-gain bookkeeping is explained in docs/autopilot.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Optional

from tow_runtime.config import spec

DEG = math.pi / 180.0


@dataclass(frozen=True)
class RollScasConfig:
    K_ACT_deg_per_V: float = spec(2.0, gt=0.0, doc="Eq. (14): nominal actuator scale factor K_ACT, 2 deg/V")
    K_ACT_factor: float = spec(3.0, gt=0.0, doc="Table 2: K'_ACT = 3 K_ACT")
    K_VG_V_per_deg: float = spec(1.0, gt=0.0, doc="vertical gyro gain K_VG (V/deg)",
                                 assumption="not in the paper; 1 V/deg like the rate gyro's K_RG")
    K_VG_factor: float = spec(10.0, gt=0.0, doc="Table 2: K'_VG = 10 K_VG (K_c2 = 1/K'_VG)")
    forward_gain_V_per_rad: float = spec(4.7746, gt=0.0,
                                         doc="K_F: autopilot computer output scaling, V of delta_AC per rad of roll error",
                                         assumption="Fig. 4 missing: chosen so that K_F*K'_ACT*K_c2*K'_VG = 0.5, which reproduces Table 2's 17 dB / 70 deg with the lag-lead G_c1 (NOTES.md)")
    compensator: Literal["lag_lead", "unity"] = spec("lag_lead", doc="G_c1 of Eq. (15), or unity (the paper's Sec. IV runs used G_c1 = 1)")
    unity_forward_gain_V_per_rad: float = spec(1.0, gt=0.0,
                                               doc="K_F used when compensator=unity",
                                               assumption="loop gain 0.105 (K'_ACT in rad/V times 1 V/rad): GM 13 dB / PM 32 deg with G_c1=1; 0.5 would be unstable without the compensator")
    inv_Tc_radps: float = spec(0.6, gt=0.0, doc="Table 2: 1/T_c")
    inv_alpha_Tc_radps: float = spec(0.1, gt=0.0, doc="Table 2: 1/(alpha T_c)")
    inv_Tb_radps: float = spec(5.35, gt=0.0, doc="Table 2: 1/T_b (cancels the roll mode b)")
    inv_beta_Tb_radps: float = spec(100.0, gt=0.0, doc="Table 2: 1/(beta T_b)")

    @property
    def K_ACT_prime_rad_per_V(self) -> float:
        return self.K_ACT_factor * self.K_ACT_deg_per_V * DEG

    @property
    def K_VG_prime_V_per_rad(self) -> float:
        return self.K_VG_factor * self.K_VG_V_per_deg / DEG

    @property
    def K_c2_rad_per_V(self) -> float:
        return 1.0 / self.K_VG_prime_V_per_rad

    def forward_gain(self) -> float:
        return self.forward_gain_V_per_rad if self.compensator == "lag_lead" else self.unity_forward_gain_V_per_rad

    def loop_gain(self) -> float:
        """K_L = K_F K'_ACT K_c2 K'_VG (rad of aileron per rad of roll error)."""
        return self.forward_gain() * self.K_ACT_prime_rad_per_V * self.K_c2_rad_per_V * self.K_VG_prime_V_per_rad

    def gc1(self) -> tuple[list, list]:
        """G_c1(s) of Eq. (15) as (num, den), or (1, 1)."""
        if self.compensator == "unity":
            return [1.0], [1.0]
        Tc, aTc = 1.0 / self.inv_Tc_radps, 1.0 / self.inv_alpha_Tc_radps
        Tb, bTb = 1.0 / self.inv_Tb_radps, 1.0 / self.inv_beta_Tb_radps
        import numpy as np
        return (list(np.polymul([Tc, 1.0], [Tb, 1.0])), list(np.polymul([aTc, 1.0], [bTb, 1.0])))

    def validate(self):
        if self.compensator == "lag_lead":
            if not self.inv_alpha_Tc_radps < self.inv_Tc_radps:
                raise ValueError(f"inv_alpha_Tc_radps: alpha > 1 needs 1/(alpha T_c) < 1/T_c ({self.inv_alpha_Tc_radps})")
            if not self.inv_beta_Tb_radps > self.inv_Tb_radps:
                raise ValueError(f"inv_beta_Tb_radps: beta < 1 needs 1/(beta T_b) > 1/T_b ({self.inv_beta_Tb_radps})")


@dataclass(frozen=True)
class AxisScasConfig:
    """Pitch (or, mirrored, yaw) SCAS: Table 3 and the Fig. 6 reconstruction (docs/autopilot.md)."""

    K1: float = spec(3.5, gt=0.0, doc="Table 3: rate feedback gain (and, with K3, the command gain)")
    K2_radps: float = spec(1.0 / 3.5, gt=0.0, doc="Table 3: K2 = 1/K1, leak of the lagged (pseudo-attitude) integrator (1/s)")
    K3: float = spec(35.0, gt=0.0, doc="Table 3: gain of the rate command from the acceleration-error integrator")
    K_acc: float = spec(-0.1, doc="Table 3: K_z = -0.1 (pitch); yaw: K_y = +0.1")
    K_ACC_V_s2_per_m: float = spec(1.0 / 9.8, gt=0.0, doc="Eq. (19): accelerometer scale K_ACC = 1/9.8 V s^2/m (1 V per g)")
    forward_scale_rad: float = spec(DEG, gt=0.0,
                                    doc="K_Fp: rad of surface per unit of the Table 3 signal (K1 * rad/s)",
                                    assumption="Fig. 6 missing: Table 3 gains read as degrees of surface per rad/s of rate (K_Fp = pi/180); this reproduces Table 3's inner/outer margins (docs/autopilot.md)")

    def integrator_gain(self) -> float:
        """k_o: rate command (rad/s) per (m/s^2 s) of acceleration error, K_acc * K_ACC."""
        return self.K_acc * self.K_ACC_V_s2_per_m


@dataclass(frozen=True)
class LimitsConfig:
    aileron_max_rad: float = spec(0.35, gt=0.0, le=1.0, doc="command limit", assumption="not in the paper; 20 deg like the plant's actuator limit")
    elevator_max_rad: float = spec(0.35, gt=0.0, le=1.0, doc="command limit", assumption="not in the paper; 20 deg")
    rudder_max_rad: float = spec(0.35, gt=0.0, le=1.0, doc="command limit", assumption="not in the paper; 20 deg")


@dataclass(frozen=True)
class StationkeepingConfig:
    K_PhiT_rad_per_rad: float = spec(0.05, ge=0.0, doc="SKA gain on the cable azimuth error (rad of surface per rad)",
                                     assumption="the paper gives no value; placeholder to be tuned in closed loop with the plant")
    K_T_rad_per_N: float = spec(2.0e-4, ge=0.0, doc="SKA gain on the tension error (rad of surface per N)",
                                assumption="the paper gives no value; placeholder to be tuned in closed loop with the plant")
    azimuth_source: Literal["measured", "target"] = spec("measured", doc="Phi_T used to resolve the corrections into elevator/rudder")
    K_PhiT_i_rad_per_rad_s: float = spec(0.0, ge=0.0, doc="integral gain on the azimuth error (rad of surface per rad s); 0 = the paper's law",
                                         assumption="not in the paper: removes the steady azimuth error under a steady side load (tug turn)")
    K_PhiT_d_rad_per_radps: float = spec(0.0, ge=0.0, doc="derivative gain on the azimuth error (rad of surface per rad/s); 0 = the paper's law",
                                         assumption="not in the paper: damps the lightly damped cable pendulum mode")
    derivative_filter_s: float = spec(0.2, gt=0.0, doc="first-order filter time constant of the azimuth-error derivative (s)",
                                      assumption="not in the paper")
    integral_limit_rad: float = spec(0.1, gt=0.0, doc="anti-windup clamp of the integral term (rad of surface)",
                                     assumption="not in the paper; half the 20 deg surface limit")
    K_T_i_rad_per_N_s: float = spec(0.0, ge=0.0, doc="integral gain on the tension error e_T (rad of surface per N s); 0 = the paper's law",
                                    assumption="not in the paper: removes the steady tension (and so Theta_T) error left by the proportional K_T, "
                                               "e.g. against the steady pitch-SCAS offset that the washed-out acceleration integrator keeps after a transient")
    tension_integral_limit_rad: float = spec(0.1, gt=0.0, doc="anti-windup clamp of the tension integral term (rad of surface)",
                                             assumption="not in the paper; about 6 deg, twice the largest steady offset measured (deployment: 3 deg)")
    tension_error_limit_below_N: float = spec(0.0, ge=0.0, doc="limit of e_T = T* - T when the tension is below T* (N), for both the "
                                                               "proportional and the integral tension term; 0 = no limit (the paper's law)",
                                              assumption="not in the paper: after a slack pay-out the cable flutters (transverse waves, 40-50 m/s node "
                                                         "speeds at Theta_T ~ 0-10 deg) and the tug tension swings 50-1000 N about a biased mean; "
                                                         "the limit keeps those swings from saturating the elevator (docs/autopilot.md, slack-cable deployment)")
    tension_error_limit_above_N: float = spec(0.0, ge=0.0, doc="limit of -e_T = T - T* when the tension is above T* (N); 0 = no limit (the paper's law)",
                                              assumption="not in the paper: tighter than the limit below T* because the flutter's tension peaks "
                                                         "(up to 1-2 kN) raise the mean tension, so an unlimited e_T < 0 makes the P and I terms "
                                                         "lift the vehicle away from the cone, where the flutter persists (docs/autopilot.md)")
    derivative_limit_rad: float = spec(0.0, ge=0.0, doc="authority limit |K_PhiT_d * de/dt| <= this (rad of surface); 0 = no limit",
                                       assumption="not in the paper: the filtered derivative's high-frequency gain K_D/derivative_filter_s = "
                                                  "1.5 rad/rad turns the cable-flutter azimuth swings (1-2 Hz, up to 700 deg/s) into full rudder; "
                                                  "the limit keeps the pendulum damping (Case 1: about 0.02 rad) and bounds the rest")


@dataclass(frozen=True)
class MissionItemConfig:
    t_s: float = spec(ge=0.0, doc="time the command is issued (s)")
    mode: Literal["off", "scas", "maneuver", "stationkeep"] = spec(doc="autopilot mode")
    phi_t_deg: Optional[float] = spec(None, ge=-180.0, le=180.0, doc="target cable azimuth Phi_T (deg)")
    theta_t_deg: Optional[float] = spec(None, gt=0.0, lt=180.0, doc="target cable elevation Theta_T (deg)")
    maneuver_time_s: float = spec(4.0, gt=0.0, doc="t_M of Eq. (21); Case 1 uses 4 s")
    delay_s: float = spec(0.0, ge=0.0, doc="t_0 of Eq. (21)")
    scas_roll: bool = spec(True, doc="roll SCAS on")
    scas_pitch: bool = spec(True, doc="pitch SCAS on")
    scas_yaw: bool = spec(True, doc="yaw SCAS on")
    phi_cmd_deg: float = spec(0.0, ge=-90.0, le=90.0, doc="roll command phi_c (deg)")
    nz_cmd_mps2: float = spec(0.0, doc="pitch SCAS normal specific force command (scas mode)")
    ny_cmd_mps2: float = spec(0.0, doc="yaw SCAS lateral specific force command (scas mode)")

    def validate(self):
        if self.mode in ("maneuver", "stationkeep") and (self.phi_t_deg is None or self.theta_t_deg is None):
            raise ValueError(f"phi_t_deg: mode {self.mode} needs phi_t_deg and theta_t_deg ({self.phi_t_deg})")

    def to_command(self):
        from tow_runtime.types import AutopilotCommand
        return AutopilotCommand(
            mode=self.mode,
            phi_t_rad=None if self.phi_t_deg is None else self.phi_t_deg * DEG,
            theta_t_rad=None if self.theta_t_deg is None else self.theta_t_deg * DEG,
            maneuver_time_s=self.maneuver_time_s, delay_s=self.delay_s,
            scas_roll=self.scas_roll, scas_pitch=self.scas_pitch, scas_yaw=self.scas_yaw,
            phi_cmd_rad=self.phi_cmd_deg * DEG, nz_cmd_mps2=self.nz_cmd_mps2, ny_cmd_mps2=self.ny_cmd_mps2)


@dataclass(frozen=True)
class DesignConfig:
    """Continuous-time models used by ``design.py`` / ``tow-sil margins`` (not by the discrete autopilot)."""

    actuator_hz: float = spec(10.0, gt=0.0, doc="Eq. (14): actuator bandwidth 10 Hz")
    actuator_zeta: float = spec(0.7, gt=0.0, doc="Eq. (14) damping", assumption="not in the paper; 0.7 (same as the plant's actuator)")
    accelerometer_lag_radps: float = spec(188.4, gt=0.0, doc="Eq. (19): 188.4 rad/s")
    include_zoh_delay: bool = spec(True, doc="include the digital computer's half-sample delay T/2 (Pade) in the loop models",
                                   assumption="the autopilot is digital (rate_hz); its zero-order hold adds a T/2 delay, needed to reproduce Table 3's 15 dB inner-loop gain margin")


@dataclass(frozen=True)
class AutopilotConfig:
    rate_hz: float = spec(100.0, gt=0.0, le=2000.0, doc="autopilot rate (Hz)")
    discretization: Literal["tustin", "zoh"] = spec("tustin", doc="discretisation of the continuous blocks (tustin prewarped at each block's corner)")
    roll: RollScasConfig = spec(default_factory=RollScasConfig)
    pitch: AxisScasConfig = spec(default_factory=AxisScasConfig)
    yaw: AxisScasConfig = spec(default_factory=lambda: AxisScasConfig(K_acc=0.1))
    limits: LimitsConfig = spec(default_factory=LimitsConfig)
    washout_tau_s: float = spec(1.0, gt=0.0, doc="time constant of the washout filters s T/(T s + 1) on q, r, N_z, N_y in MA/SKA",
                                assumption="the paper gives no value; 1 s, below the 4 s maneuver and above the short period")
    phase_in_s: float = spec(2.0, gt=0.0, doc="cosine phase-in of the acceleration-error integrators and SKA corrections after the maneuver",
                             assumption="the paper gives no value; 2 s, the settling period of Case 1")
    trim_speed_mps: float = spec(100.0, gt=0.0, doc="flight speed used for the trim-table lookup (the autopilot has no air-data sensor)",
                                 assumption="known a priori from the mission (paper: reference speed 100 m/s)")
    trim_table: Optional[str] = spec(None, doc="path of the trim table JSON (tow-sil trim-table); none = trim deflections 0")
    stationkeeping: StationkeepingConfig = spec(default_factory=StationkeepingConfig)
    design: DesignConfig = spec(default_factory=DesignConfig)
    initial_mode: Literal["off", "scas", "maneuver", "stationkeep"] = spec("scas", doc="mode before the first mission item")
    mission: tuple[MissionItemConfig, ...] = spec(default_factory=tuple, doc="timed autopilot commands")

    def validate(self):
        last = -1.0
        for i, m in enumerate(self.mission):
            if m.t_s < last:
                raise ValueError(f"mission[{i}].t_s: mission items must be in time order ({m.t_s})")
            last = m.t_s
        if self.initial_mode in ("maneuver", "stationkeep"):
            raise ValueError(f"initial_mode: {self.initial_mode} needs a target; use a mission item at t_s=0 ({self.initial_mode})")
