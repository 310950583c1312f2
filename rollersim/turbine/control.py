"""The NREL 5 MW baseline controller (Jonkman et al. 2009, ch. 7) as discrete CasADi updates.

Generator-torque law on the filtered generator speed ω_f (HSS, rad/s), as the baseline ``DISCON.f90``:
region 1 (T = 0) up to VS_CtInSp; region 1½, a line to region 2 at VS_Rgn2Sp; region 2, T = K ω_f² with
K = 2.332287 N m/(rad/s)² = 0.0255764 N m/rpm²; region 2½, the 10 %-slip induction-machine line from the
speed where it meets K ω² up to VS_RtGnSp; region 3, constant power T = VS_RtPwr/ω_f, used also whenever
the last pitch command is ≥ VS_Rgn3MP = 1°. Then the 47 402.91 N m maximum and the 15 kN m/s rate limit.

Collective pitch: PI on e = ω_f − PC_RefSpd with the gain schedule GK(θ) = 1/(1 + θ/θ_K) on the last
command, θ_K = 6.302336°; the speed-error integral is clamped to [θ_min, θ_max]/(GK K_I) (anti-windup, as
DISCON), the command to [0, 90°], then rate-limited to 8°/s against the last command (DISCON's PitRate and
PitCom lines; DISCON limits against the measured pitch, which equals the last command when the actuator is
ideal, as here by default). GK and the region-3 switch of the torque law read that rate-limited command, as
DISCON's PitCom(1). The generator-speed low-pass is the exact zero-order-hold discretisation of
τ ẏ + y = x with corner 0.25 Hz: y ← (1 − α) x + α y, α = exp(−ω_c Δt) (DISCON's own form).

Pitch actuator: by default ideal, pitch = command, as in OpenFAST, where ElastoDyn takes ServoDyn's
BlPitchCom as the blade pitch (``y%BlPitch = u%BlPitchCom``: no actuator dynamics) and the baseline DISCON
controller commands pitch angles (avrSWAP(10) = 0). Optionally (`actuator_time_constant` τ_a > 0, ServoDyn's pitch
actuator,
the seed paper's "first-order filter for actuator delay") a first-order lag τ_a θ̇ + θ = θ_c, discretised
exactly for a constant command over the step, then clamped to the rate limit:
θ ← θ + clamp((θ_c − θ)(1 − e^(−Δt/τ_a)), ±8°/s·Δt).

Units: the controller works on the high-speed shaft (HSS) as DISCON; the gains are per HSS rad/s. On the
low-speed shaft (LSS) with a rigid gearbox, ω_g = N Ω and T_LSS = N T_g (`hss_speed`, `lss_torque`), so
K_P,LSS = N K_P and K_I,LSS = N K_I (a pitfall: unscaled gains on Ω make the loop 97× weak).

State layout of `Baseline.step` (discrete, one update per time step Δt, evaluated inside the compiled time
loop): ``xc = [omega_f, z, theta_cmd, torque]``: filtered generator speed (rad/s, HSS), integral of the
speed error (rad, HSS), last collective pitch command (rad), last generator torque (N m, HSS). The
actuator has its own state, the three blade pitch angles (rad), advanced by `Baseline.actuator_step`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from rollersim.core.validation import InputError, check_range
from rollersim.turbine.bem import TRIM_MAXITER, ConvergenceError

#: Controller state names, in order.
STATE_NAMES = ("omega_f", "z", "theta_cmd", "torque")
STATE_UNITS = ("rad/s", "rad", "rad", "N m")


@dataclass(frozen=True)
class Baseline:
    """Constants of the NREL 5 MW baseline controller (``DISCON.f90``; Jonkman et al. 2009, Table 7-1).

    Attributes
    ----------
    gear_ratio : float
        Gearbox ratio N (-).
    filter_corner : float
        Generator-speed low-pass corner frequency (rad/s), 0.25 Hz.
    ref_speed : float
        PC_RefSpd, rated generator speed (rad/s, HSS).
    kp : float
        PC_KP, proportional gain at zero pitch (s): rad of pitch per rad/s of HSS speed error.
    ki : float
        PC_KI, integral gain at zero pitch (-): rad of pitch per rad of integrated HSS speed error.
    theta_k : float
        PC_KK (rad): pitch at which the pitch sensitivity has doubled.
    pitch_min, pitch_max : float
        Pitch limits (rad).
    pitch_rate_max : float
        Pitch rate limit (rad/s).
    region3_min_pitch : float
        VS_Rgn3MP (rad): at or above this pitch command the torque is region 3's.
    cut_in_speed : float
        VS_CtInSp (rad/s): end of region 1.
    region2_start : float
        VS_Rgn2Sp (rad/s): start of region 2.
    k_region2 : float
        VS_Rgn2K (N m s²/rad²).
    rated_gen_speed : float
        VS_RtGnSp (rad/s): start of region 3 by speed.
    rated_power : float
        VS_RtPwr (W): mechanical power of region 3 (5 MW / 0.944).
    slip_percent : float
        VS_SlPc (%): slip of the region-2½ induction-machine line.
    max_torque : float
        VS_MaxTq (N m).
    max_torque_rate : float
        VS_MaxRat (N m/s).
    actuator_time_constant : float
        τ_a of the pitch actuator (s), ≥ 0; 0 (default) is OpenFAST's ideal actuator (module docstring).
    generator_efficiency : float
        Electrical over mechanical power (-), ServoDyn's GenEff; 5 MW electrical at `rated_power`.
    """

    gear_ratio: float = 97.0
    filter_corner: float = 1.570796
    ref_speed: float = 122.9096
    kp: float = 0.01882681
    ki: float = 0.008068634
    theta_k: float = 0.1099965
    pitch_min: float = 0.0
    pitch_max: float = 1.570796
    pitch_rate_max: float = 0.1396263
    region3_min_pitch: float = 0.01745329
    cut_in_speed: float = 70.16224
    region2_start: float = 91.21091
    k_region2: float = 2.332287
    rated_gen_speed: float = 121.6805
    rated_power: float = 5296610.0
    slip_percent: float = 10.0
    max_torque: float = 47402.91
    max_torque_rate: float = 15000.0
    actuator_time_constant: float = 0.0
    generator_efficiency: float = 0.944

    def __post_init__(self) -> None:
        positive = {"lo": 0.0, "lo_open": True}
        for f in fields(self):
            if f.name not in ("pitch_min", "region3_min_pitch", "actuator_time_constant"):
                check_range(f"controller.{f.name}", getattr(self, f.name), **positive)
        check_range("controller.actuator_time_constant", self.actuator_time_constant, 0, unit="s")
        check_range("controller.generator_efficiency", self.generator_efficiency, 0, 1, lo_open=True)
        check_range("controller.pitch_min", self.pitch_min, -math.pi / 2, self.pitch_max, hi_open=True, unit="rad")
        check_range("controller.region2_start", self.region2_start, self.cut_in_speed, lo_open=True, unit="rad/s")
        check_range("controller.rated_gen_speed", self.rated_gen_speed, self.region2_start, lo_open=True, unit="rad/s")

    # --- derived constants of the torque law (DISCON's initialisation) -------------------------------

    @property
    def sync_speed(self) -> float:
        """Synchronous speed of the region-2½ induction-machine line (rad/s)."""
        return self.rated_gen_speed / (1 + 0.01 * self.slip_percent)

    @property
    def slope15(self) -> float:
        """Slope of region 1½ (N m s/rad), meeting K ω² at the start of region 2."""
        return self.k_region2 * self.region2_start**2 / (self.region2_start - self.cut_in_speed)

    @property
    def slope25(self) -> float:
        """Slope of region 2½ (N m s/rad), reaching rated torque at `rated_gen_speed`."""
        return self.rated_power / self.rated_gen_speed / (self.rated_gen_speed - self.sync_speed)

    @property
    def transition_speed(self) -> float:
        """Region 2 → 2½ speed (rad/s): the lower intersection of K ω² with the 2½ line."""
        s25 = self.slope25
        return (s25 - math.sqrt(s25 * (s25 - 4 * self.k_region2 * self.sync_speed))) / (2 * self.k_region2)

    @property
    def rated_torque(self) -> float:
        """Generator torque at rated speed and power (N m, HSS)."""
        return self.rated_power / self.ref_speed

    # --- laws as CasADi expressions ------------------------------------------------------------------

    def torque_law(self, omega_f, theta_cmd):
        """Generator torque demand before the rate limit (N m, HSS), clamped to the maximum.

        Parameters
        ----------
        omega_f : casadi.SX/MX or float
            Filtered generator speed (rad/s, HSS).
        theta_cmd : casadi.SX/MX or float
            Last collective pitch command (rad); ≥ `region3_min_pitch` selects region 3.
        """
        w = omega_f
        region3 = self.rated_power / ca.fmax(w, 1e-6)
        t = ca.if_else(
            w <= self.cut_in_speed,
            0,
            ca.if_else(
                w < self.region2_start,
                self.slope15 * (w - self.cut_in_speed),
                ca.if_else(
                    w < self.transition_speed,
                    self.k_region2 * w * w,
                    self.slope25 * (w - self.sync_speed),
                ),
            ),
        )
        t = ca.if_else(ca.logic_or(w >= self.rated_gen_speed, theta_cmd >= self.region3_min_pitch), region3, t)
        return ca.fmin(t, self.max_torque)

    def gain_schedule(self, theta):
        """GK(θ) = 1/(1 + θ/θ_K) (-), on the last pitch command θ (rad)."""
        return 1 / (1 + theta / self.theta_k)

    def step_expressions(self, xc, omega_gen, dt) -> tuple:
        """One controller update (DISCON order: filter, torque, pitch) as CasADi expressions.

        Parameters
        ----------
        xc : casadi.SX/MX, shape (4,)
            Controller state ``[omega_f, z, theta_cmd, torque]`` (see module docstring).
        omega_gen : casadi.SX/MX
            Measured generator speed (rad/s, HSS).
        dt : casadi.SX/MX or float
            Controller time step (s), > 0.

        Returns
        -------
        xc_next, torque, theta_cmd
            Next state (4,), the generator torque to apply over the step (N m, HSS) and the collective pitch
            command (rad).
        """
        omega_f, z, theta_last, torque_last = (xc[i] for i in range(4))
        alpha = ca.exp(-dt * self.filter_corner)
        wf = (1 - alpha) * omega_gen + alpha * omega_f
        demand = self.torque_law(wf, theta_last)
        rate = ca.fmin(ca.fmax((demand - torque_last) / dt, -self.max_torque_rate), self.max_torque_rate)
        torque = torque_last + rate * dt
        gk = self.gain_schedule(theta_last)
        err = wf - self.ref_speed
        # DISCON: IntSpdErr += SpdErr ElapTime, clamped to PC_MinPit/(GK PC_KI) … PC_MaxPit/(GK PC_KI).
        z_new = ca.fmin(ca.fmax(z + err * dt, self.pitch_min / (gk * self.ki)), self.pitch_max / (gk * self.ki))
        # DISCON: PitComT = GK (PC_KP SpdErr + PC_KI IntSpdErr), clamped to [PC_MinPit, PC_MaxPit].
        total = ca.fmin(ca.fmax(gk * (self.kp * err + self.ki * z_new), self.pitch_min), self.pitch_max)
        # DISCON: PitRate = (PitComT − BlPitch)/ElapTime clamped to ±PC_MaxRat; PitCom = BlPitch + PitRate ElapTime.
        limit = self.pitch_rate_max * dt
        theta_cmd = theta_last + ca.fmin(ca.fmax(total - theta_last, -limit), limit)
        return ca.vertcat(wf, z_new, theta_cmd, torque), torque, theta_cmd

    def actuator_expressions(self, pitch, theta_cmd, dt):
        """Pitch actuator update (rad): ideal (τ_a = 0: the command), or the exact first-order lag, rate-clamped."""
        if self.actuator_time_constant == 0:  # OpenFAST: ElastoDyn's BlPitch = ServoDyn's BlPitchCom
            return ca.repmat(theta_cmd, pitch.shape[0], 1)
        decay = 1 - ca.exp(-dt / self.actuator_time_constant)
        limit = self.pitch_rate_max * dt
        return pitch + ca.fmin(ca.fmax((theta_cmd - pitch) * decay, -limit), limit)

    def step_function(self) -> ca.Function:
        """``control_step(xc[4], omega_gen, dt) -> (xc_next[4], torque, theta_cmd)`` (SX, codegen-able)."""
        xc = ca.SX.sym("xc", 4)
        w = ca.SX.sym("omega_gen")
        dt = ca.SX.sym("dt")
        nxt, torque, cmd = self.step_expressions(xc, w, dt)
        return ca.Function(
            "control_step",
            [xc, w, dt],
            [nxt, torque, cmd],
            ["xc", "omega_gen", "dt"],
            ["xc_next", "torque", "theta_cmd"],
        )

    def actuator_function(self, n_blades: int = 3) -> ca.Function:
        """``pitch_actuator(pitch[B], theta_cmd, dt) -> pitch_next[B]`` (SX, codegen-able)."""
        pitch = ca.SX.sym("pitch", n_blades)
        cmd = ca.SX.sym("theta_cmd")
        dt = ca.SX.sym("dt")
        return ca.Function(
            "pitch_actuator",
            [pitch, cmd, dt],
            [self.actuator_expressions(pitch, cmd, dt)],
            ["pitch", "theta_cmd", "dt"],
            ["pitch_next"],
        )

    # --- initialisation ------------------------------------------------------------------------------

    def initial_state(self, omega_gen: float, pitch: float) -> np.ndarray:
        """Controller state in steady operation at generator speed `omega_gen` and trim `pitch` (the trimmed start).

        The integral is DISCON's start-up value IntSpdErr = PitCom/(GK K_I), so that the PI reproduces
        `pitch` at zero speed error; the torque is the law's value there.
        """
        z = pitch / (float(self.gain_schedule(pitch)) * self.ki)
        torque = float(self.torque_law(ca.DM(omega_gen), ca.DM(pitch)))
        return np.array([omega_gen, z, pitch, torque])


def hss_speed(rotor_speed, gear_ratio: float = 97.0):
    """Generator (HSS) speed of a rigid drivetrain (rad/s): ω_g = N Ω."""
    return gear_ratio * rotor_speed


def lss_torque(generator_torque, gear_ratio: float = 97.0):
    """Generator torque referred to the rotor (LSS) shaft (N m): T_LSS = N T_g (lossless gearbox)."""
    return gear_ratio * generator_torque


def steady_operating_point(
    bem, wind_speed: float, controller: Baseline | None = None, *, cone: float = 0.0, tilt: float = 0.0
) -> dict:
    """Steady operating point of the rigid rotor under the baseline controller (for the 3–25 m/s curve).

    Below rated, the pitch is 0 and the rotor speed balances aerodynamic and generator torque,
    Q_aero(V, Ω, 0) = N T_g(N Ω) on the torque law (regions 1½, 2, 2½ and constant power up to PC_RefSpd).
    When even PC_RefSpd cannot be held at zero pitch, the rotor runs at PC_RefSpd/N and the pitch is trimmed
    to the rated torque (region 3, `BEM.trim_pitch`). Rigid drivetrain and rotor, steady BEM with the given
    precone and shaft tilt (azimuth-averaged, `BEM.steady`).

    Parameters
    ----------
    bem : rollersim.turbine.bem.BEM
        The rotor aerodynamics.
    wind_speed : float
        Hub-height wind speed (m/s), > 0.
    controller : Baseline, optional
        Controller constants; the NREL 5 MW baseline by default.
    cone, tilt : float
        Precone and shaft tilt (rad); the NREL 5 MW's are 2.5° and 5°.

    Returns
    -------
    dict
        ``wind_speed`` (m/s), ``rotor_speed`` (rad/s), ``pitch`` (rad), ``gen_torque`` (N m, HSS),
        ``power_mech``, ``power_elec`` (W), ``thrust`` (N), ``aero_torque`` (N m, LSS), ``cp``, ``ct`` (-).
    """
    c = controller or Baseline()
    check_range("wind_speed", wind_speed, 0, lo_open=True, unit="m/s")
    N = c.gear_ratio

    def gen_torque(omega_rotor: float, pitch: float) -> float:
        return float(c.torque_law(ca.DM(N * omega_rotor), ca.DM(pitch)))

    def excess(omega_rotor: float) -> float:
        aero = bem.steady(wind_speed, omega_rotor, 0.0, cone=cone, tilt=tilt).torque
        return float(aero) - N * gen_torque(omega_rotor, 0.0)

    lo, hi = c.cut_in_speed / N, c.ref_speed / N
    if excess(hi) <= 0:
        short = excess(lo)  # the generator torque is 0 at the cut-in speed: this is the aerodynamic torque
        if short < 0:
            raise InputError(
                f"wind_speed = {wind_speed:g} m/s: the rotor does not start, its steady aerodynamic torque at the "
                f"cut-in rotor speed {lo:.4g} rad/s and zero pitch is {short:.4g} N m, not positive; the wind is below "
                "cut-in (about 3 m/s for the NREL 5 MW), or the rotor gives no driving torque (check its polars and "
                "twist)"
            )
        try:
            # Brent's method on a bracket of about 0.5 rad/s to 1e-12 rad/s: about 40 bisections at worst.
            omega, pitch = brentq(excess, lo, hi, xtol=1e-12, maxiter=TRIM_MAXITER), 0.0
        except ConvergenceError:  # from BEM.steady, naming its station
            raise
        except RuntimeError:  # brentq's own "failed to converge"
            raise ConvergenceError(
                f"trim: the rotor speed at which the aerodynamic torque meets the generator's at wind speed "
                f"{wind_speed:g} m/s did not converge in {TRIM_MAXITER} iterations"
            ) from None
    else:
        omega = hi
        pitch = bem.trim_pitch(wind_speed, omega, N * c.rated_power / c.ref_speed, cone=cone, tilt=tilt)
    state = bem.steady(wind_speed, omega, pitch, cone=cone, tilt=tilt)
    torque = gen_torque(omega, pitch)
    return {
        "wind_speed": float(wind_speed),
        "rotor_speed": float(omega),
        "pitch": float(pitch),
        "gen_torque": torque,
        "power_mech": torque * N * omega,
        "power_elec": c.generator_efficiency * torque * N * omega,
        "thrust": float(state.thrust),
        "aero_torque": float(state.torque),
        "cp": float(state.cp),
        "ct": float(state.ct),
    }
