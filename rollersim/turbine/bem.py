"""Blade-element momentum aerodynamics: a steady converged solver and compiled in-loop CasADi Functions.

Element equations (AeroDyn's theory; Ning, "A simple solution method to the blade element momentum equations with
guaranteed convergence", Wind Energy 17 (2014) 1327–1345, the method of CCBlade and of AeroDyn 15's BEMT):
σ' = B c/(2π r), c_n = c_l cos φ + c_d sin φ, c_t = c_l sin φ − c_d cos φ, Prandtl tip and hub loss
F = F_tip F_hub, k = σ' c_n/(4 F sin²φ), k' = σ' c_t/(4 F sin φ cos φ); momentum a = k/(1 + k) for k ≤ 2/3
(a ≤ 0.4), Buhl's empirical high-thrust (Glauert) correction above; a' = k'/(1 − k'); and the residual in the
inflow angle alone, R(φ) = sin φ/(1 − a) − cos φ (1 − k')/λ_r, λ_r = V_y/V_x (propeller-brake form
sin φ (1 − k) − … for φ < 0).

* **Steady** (`BEM.steady`): R(φ) is bracketed per element, first on (0, π/2], then the propeller-brake
  (−π/4, 0) and the (π/2, π) branches as Ning does, and solved by scipy's vectorised bracketed solver
  (`scipy.optimize.elementwise.find_root`, Chandrupatla): it always converges. Rotor thrust, torque, power,
  Cp, Ct, Cq come from the trapezoidal integral of the nodal loads, zero at the root and tip nodes.
* **In the time loop** (README, 'Aerodynamics'): the induction (a, a') follows from the wind and
  the rigid rotation only, and the structural velocities enter the relative inflow of the load evaluation:
  W_n = (V·e_n − v_n) − a V_x0, W_t = (v_t − V·e_t) + a' V_y0, φ = atan2(W_n, W_t), α = φ − twist − pitch,
  p_N = ½ ρ c W (c_l W_t + c_d W_n), p_T = ½ ρ c W (c_l W_n − c_d W_t). The inflow angle of the induction
  solve is a state φ0, advanced once per time step by a fixed number of safeguarded Newton steps on R from
  the previous step's value (`BEM.induction_function`); the loads (`BEM.loads_function`) are cheap and can be
  evaluated at every Runge–Kutta stage. At a fixed point the Newton update returns the steady root exactly,
  so a run in steady wind converges to the steady solution; in changing wind it tracks the root with one
  step of lag (tested). Both are CasADi SX Functions whose polars are 'linear' CasADi interpolants, so they
  generate C and compile through `rollersim.core.artefacts.compile_library`.

Cost and update rate: an induction update is about 11 000 CasADi instructions for 3 × 17 elements (one Newton
step: residual and derivative, with two Prandtl factors, sin, cos and a polar lookup each), a load evaluation
about 1 800. The induction stands for the wake, whose time scale is R/V ≈ 3–20 s, so the coupled loop may
update it every k-th step (k = 5 is 20 Hz at dt = 0.01 s) for 1/k of its cost; the loads carry the
structural velocities (aerodynamic damping) and belong in every Runge–Kutta stage. `BEM.coupled_function`
composes the loads with the turbine model's station kinematics and the virtual work into one Function.

Stations are the AeroDyn blade nodes strictly inside (hub, tip) (a node within `END_TOL` of the root or
tip carries no load: F → 0 there; CCBlade's convention). The virtual-work weights are
the trapezoidal weights over all nodes, so Q = Σ w_i (J_n,iᵀ p_N,i + J_t,iᵀ p_T,i).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import brentq
from scipy.optimize.elementwise import find_root

from rollersim.core.validation import InputError, UserError, check_finite, check_range
from rollersim.turbine.airfoils import AeroBlade

#: A node closer than this to the blade root or tip carries no load (m).
END_TOL = 1e-3
#: Bracket ends kept away from φ = 0 and π, where sin φ = 0 makes k and F singular (rad).
_PHI_EPS = 1e-6
#: The in-loop Newton step is limited to this size (rad), so that a poor derivative cannot throw φ0 far.
_MAX_STEP = 0.1
#: Upper end of the default pitch bracket of `BEM.trim_pitch` (rad): above 45° the NREL 5 MW is beyond cut-out.
_TRIM_PITCH_MAX = math.radians(45)
#: Below this tangential inflow (m/s) λ_r is floored in the in-loop residual (parked rotor: φ0 → π/2).
_MIN_VY = 1e-3
#: Lower limit of Ning's k in the in-loop induction update (-): a = k/(1+k) ≥ −1, clear of its pole at k = −1.
_MIN_K = -0.5
#: Iteration cap of the steady inflow-angle solve. Chandrupatla's method converges superlinearly, and even plain
#: bisection needs only log2((π/2)/1e-12) ≈ 41 halvings for the 1e-12 rad tolerance: reaching 100 means a
#: residual that is not continuous in its bracket (an overflowing polar), which is reported, not returned.
STEADY_MAXITER = 100
#: Iteration cap of the trim-pitch solve (Brent's method on a bracket of 45°, to 1e-10 rad: about 40 bisections
#: at worst), for the same reason.
TRIM_MAXITER = 100


class ConvergenceError(UserError, RuntimeError):
    """A solver found no solution within its bracket or its iteration cap.

    The message names what failed to converge, where (the station, its radius and airfoil), at which wind
    speed, rotor speed and pitch, and what the user can check (usually a polar).
    """


@dataclass(frozen=True)
class BEMOptions:
    """Switches of the element equations.

    Attributes
    ----------
    tip_loss, hub_loss : bool
        Prandtl tip and hub loss factors.
    tangential_induction : bool
        Solve for a' (False: a' = 0), AeroDyn's TanInd.
    drag_in_induction : bool
        Keep c_d in c_n and c_t of the momentum balance (Ning/CCBlade default). AeroDyn's AIDrag/TIDrag
        = False drops it there (the loads always include drag).
    """

    tip_loss: bool = True
    hub_loss: bool = True
    tangential_induction: bool = True
    drag_in_induction: bool = True


@dataclass(frozen=True)
class RotorState:
    """A steady BEM solution; arrays broadcast over the operating points, stations last.

    Attributes
    ----------
    phi, a, ap, alpha : numpy.ndarray
        Inflow angle (rad), axial and tangential induction (-), angle of attack (rad) per station.
    p_n, p_t : numpy.ndarray
        Loads per unit length along e_n (downwind) and e_t (direction of rotation), N/m.
    thrust, torque, power : numpy.ndarray
        Rotor thrust (N), aerodynamic torque (N m), power (W).
    cp, ct, cq : numpy.ndarray
        Power, thrust and torque coefficients (-), on the disc area π R_tip² and R_tip.
    """

    phi: np.ndarray
    a: np.ndarray
    ap: np.ndarray
    alpha: np.ndarray
    p_n: np.ndarray
    p_t: np.ndarray
    thrust: np.ndarray
    torque: np.ndarray
    power: np.ndarray
    cp: np.ndarray
    ct: np.ndarray
    cq: np.ndarray


def _wrap(angle):
    """Angle mapped to [−π, π) with floor (cheaper than atan2(sin, cos) in generated C)."""
    return angle - 2 * math.pi * ca.floor((angle + math.pi) / (2 * math.pi))


class BEM:
    """BEM on the AeroDyn nodes of an `AeroBlade`.

    Parameters
    ----------
    blade : AeroBlade
        Planform, polars and rotor constants.
    options : BEMOptions, optional
        Switches of the element equations.

    Attributes
    ----------
    r, chord, twist : numpy.ndarray
        Station radius from the rotation axis (m), chord (m) and twist (rad).
    weights : numpy.ndarray
        Trapezoidal quadrature weights of the stations (m).
    n : int
        Number of stations per blade.
    """

    def __init__(self, blade: AeroBlade, options: BEMOptions | None = None):
        self.blade = blade
        self.options = options or BEMOptions()
        r_all = blade.r
        inner = (r_all > blade.hub_radius + END_TOL) & (r_all < blade.tip_radius - END_TOL)
        # Trapezoid over the nodes plus the tip (if the last node stops short of it), zero load at both ends.
        nodes = r_all if blade.tip_radius - r_all[-1] <= END_TOL else np.append(r_all, blade.tip_radius)
        w = np.zeros(nodes.size)
        w[1:-1] = (nodes[2:] - nodes[:-2]) / 2
        self.r = r_all[inner]
        self.chord = blade.chord[inner]
        self.twist = blade.twist[inner]
        self.airfoil = blade.airfoil_id[inner] - 1
        self.weights = w[: r_all.size][inner]
        self.n = int(self.r.size)
        if self.n == 0:
            raise InputError(
                f"aero_blade.span has no node more than {END_TOL:g} m inside the blade root and tip; BEM needs at "
                "least one loaded station between them"
            )
        self._lookup = [
            ca.interpolant(f"polar_{p.name}", "linear", [p.alpha], np.column_stack([p.cl, p.cd]).ravel())
            for p in blade.polars
        ]
        self._element_fns = [self._element_function(k) for k in range(len(blade.polars))]

    # --- element equations (CasADi expressions) ------------------------------------------------------

    def _element(self, phi, vx, vy, r, chord, theta, k: int, windmill_only: bool = False) -> dict:
        """Ning's element equations at inflow angle `phi` for a station with airfoil `k` (SX expressions).

        `windmill_only` drops the propeller-brake branch (φ < 0), for the in-loop update that keeps φ > 0.
        """
        opt, blade = self.options, self.blade
        B, R, Rh = blade.n_blades, blade.tip_radius, blade.hub_radius
        cl_cd = self._lookup[k](_wrap(phi - theta))
        cl, cd = cl_cd[0], cl_cd[1]
        s, c = ca.sin(phi), ca.cos(phi)
        cd_m = cd if opt.drag_in_induction else 0
        cn = cl * c + cd_m * s
        ct = cl * s - cd_m * c
        sigma = B * chord / (2 * math.pi * r)
        F = 1
        if opt.tip_loss:  # Prandtl (AeroDyn's theory)
            F = F * 2 / math.pi * ca.acos(ca.exp(-B / 2 * (R - r) / (r * ca.fabs(s))))
        if opt.hub_loss:
            F = F * 2 / math.pi * ca.acos(ca.exp(-B / 2 * (r - Rh) / (Rh * ca.fabs(s))))
        kk = sigma * cn / (4 * F * s * s)
        if windmill_only:
            # In reverse or near-zero axial flow (gusts of I = 0.35 reach V < 0 at some stations) φ sits at the
            # bracket's lower end, where cn < 0 makes k large and negative and a = k/(1+k) crosses its pole at
            # k = −1: the update then returns inf and the turbine diverges. Momentum theory holds nothing there;
            # k ≥ −1/2 (a ≥ −1) keeps a finite and leaves every windmill state (k > 0) unchanged.
            kk = ca.fmax(kk, _MIN_K)
        kp = sigma * ct / (4 * F * s * c) if opt.tangential_induction else 0
        # Buhl's correction for k > 2/3 (a > 0.4), continuous with momentum theory there for F = 1.
        g1 = 2 * F * kk - (10 / 9 - F)
        g2 = 2 * F * kk - F * (4 / 3 - F)
        g3 = 2 * F * kk - (25 / 9 - 2 * F)
        g2p = ca.fmax(g2, 0)
        buhl = ca.if_else(ca.fabs(g3) < 1e-6, 1 - 1 / (2 * ca.sqrt(g2p)), (g1 - ca.sqrt(g2p)) / g3)
        a = ca.if_else(kk <= 2 / 3, kk / (1 + kk), buhl)
        ap = kp / (1 - kp)
        if windmill_only:
            return {"residual": s / (1 - a) - c * (1 - kp) * vx / vy, "a": a, "ap": ap}
        a_brake = ca.if_else(kk > 1, kk / (kk - 1), 0)
        a = ca.if_else(phi > 0, a, a_brake)
        res = ca.if_else(phi > 0, s / (1 - a), s * (1 - kk)) - c * (1 - kp) * vx / vy
        return {"residual": res, "a": a, "ap": ap}

    def _element_function(self, k: int) -> ca.Function:
        x = ca.SX.sym("x", 6)
        e = self._element(*ca.vertsplit(x), k)
        return ca.Function(f"bem_element_{k}", ca.vertsplit(x), [e["residual"], e["a"], e["ap"]])

    # --- steady solution --------------------------------------------------------------------------

    def _eval(self, phi, station, vx, vy, pitch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Residual, a and a' at elementwise (phi, station, vx, vy, pitch) (numpy arrays of one shape)."""
        out = [np.empty(phi.shape) for _ in range(3)]
        station = station.astype(int)
        for k in np.unique(self.airfoil[station]):
            m = self.airfoil[station] == k
            i = station[m]
            args = [phi[m], vx[m], vy[m], self.r[i], self.chord[i], self.twist[i] + pitch[m]]
            vals = self._element_fns[k](*(v[None, :] for v in args))
            for o, v in zip(out, vals, strict=True):
                o[m] = np.asarray(v).ravel()
        return out[0], out[1], out[2]

    def steady(self, wind_speed, rotor_speed, pitch, *, cone: float = 0.0, tilt: float = 0.0) -> RotorState:
        """Steady, fully converged BEM of the rotor in uniform wind along X1; inputs broadcast together.

        Precone and shaft tilt are treated azimuth-averaged, to first order: the elements see the axial wind
        V cos(tilt) cos(cone) and the rotation Ω r cos(cone); thrust is taken along the shaft (p_N cos(cone)),
        torque about it (arm r cos(cone)), and the coefficients on the swept disc π (R_tip cos(cone))². The
        1P in-plane wind V sin(tilt) sin ψ of a tilted rotor is neglected (its effect on mean power is of
        second order). With cone = tilt = 0 the rotor is in pure axial flow.

        Parameters
        ----------
        wind_speed : float or array_like
            Free-stream wind speed normal to the rotor (m/s), > 0.
        rotor_speed : float or array_like
            Rotor speed Ω (rad/s), ≥ 0.
        pitch : float or array_like
            Collective blade pitch (rad), positive towards feather.
        cone, tilt : float
            Precone (rad, blades tilted upwind) and shaft tilt (rad); NREL 5 MW: 2.5° and 5°.

        Returns
        -------
        RotorState
        """
        V, Om, th = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (wind_speed, rotor_speed, pitch)))
        for name, v in (("wind_speed", V), ("rotor_speed", Om), ("pitch", th)):
            check_finite(name, v)
        if np.any(V <= 0):
            raise InputError(f"wind_speed = {float(V.min()):g} m/s is outside the allowed range (0, inf) m/s")
        if np.any(Om < 0):
            raise InputError(f"rotor_speed = {float(Om.min()):g} rad/s is outside the allowed range [0, inf) rad/s")
        shape = (*V.shape, self.n)
        st = np.broadcast_to(np.arange(self.n, dtype=float), shape).ravel()
        cc = math.cos(check_range("cone", cone, -math.pi / 4, math.pi / 4, unit="rad"))
        ct = math.cos(check_range("tilt", tilt, -math.pi / 4, math.pi / 4, unit="rad"))
        vx = np.broadcast_to(V[..., None] * ct * cc, shape).ravel()
        vy = np.broadcast_to(Om[..., None] * self.r * cc, shape).ravel()
        pit = np.broadcast_to(th[..., None], shape).ravel()
        # λ_r = 0 (parked) divides by zero in R; a 1e-6 m/s floor keeps R finite and puts the root at φ ≈ π/2.
        vy = np.maximum(vy, _MIN_VY * 1e-3)

        def residual(phi, st, vx, vy, pit):
            return self._eval(phi, st, vx, vy, pit)[0]

        # Ning's bracket sequence: windmill (0, π/2], then propeller brake (−π/4, 0), then (π/2, π).
        lo = np.full(vx.shape, _PHI_EPS)
        hi = np.full(vx.shape, math.pi / 2)
        args = (st, vx, vy, pit)
        # Signs, not the product: residuals of a polar with a huge Cd overflow a product to inf or nan. A NaN
        # residual brackets nothing.
        bad = ~(np.sign(residual(lo, *args)) * np.sign(residual(hi, *args)) <= 0)
        for a, b in ((-math.pi / 4, -_PHI_EPS), (math.pi / 2, math.pi - _PHI_EPS)):
            if not np.any(bad):
                break
            lo2, hi2 = np.where(bad, a, lo), np.where(bad, b, hi)
            ok = np.sign(residual(lo2, *args)) * np.sign(residual(hi2, *args)) <= 0
            take = bad & ok
            lo, hi = np.where(take, lo2, lo), np.where(take, hi2, hi)
            bad &= ~ok
        if np.any(bad):  # Ning's proof excludes it for finite polars; an overflowing one can still get here
            raise ConvergenceError(
                f"BEM: no inflow angle balances momentum and blade element at {self._where(bad, shape, V, Om, th)}: "
                "the residual changes sign in none of Ning's brackets (-45, 0), (0, 90], (90, 180) deg; check that "
                "polar's Cl and Cd"
            )
        sol = find_root(
            residual, (lo, hi), args=args, tolerances={"xatol": 1e-12, "xrtol": 1e-14}, maxiter=STEADY_MAXITER
        )
        if not np.all(sol.success):
            raise ConvergenceError(
                f"BEM: the inflow angle did not converge in {STEADY_MAXITER} iterations at "
                f"{self._where(~sol.success, shape, V, Om, th)} (the residual is not continuous there); check that "
                "polar's Cl and Cd"
            )
        phi = sol.x
        _, a, ap = self._eval(phi, *args)
        p_n, p_t, alpha = self._loads_numeric(phi, st.astype(int), vx, vy, pit, a, ap)
        finite = np.isfinite(a) & np.isfinite(ap) & np.isfinite(p_n) & np.isfinite(p_t)
        if not np.all(finite):
            raise ConvergenceError(
                f"BEM: the induction or the loads are not finite at {self._where(~finite, shape, V, Om, th)}; check "
                "that polar's Cl and Cd"
            )
        phi, a, ap, alpha, p_n, p_t = (v.reshape(shape) for v in (phi, a, ap, alpha, p_n, p_t))
        B, rho, R = self.blade.n_blades, self.blade.air_density, self.blade.tip_radius
        thrust = B * cc * np.sum(self.weights * p_n, axis=-1)
        torque = B * cc * np.sum(self.weights * self.r * p_t, axis=-1)
        power = torque * Om
        q_area = 0.5 * rho * math.pi * (R * cc) ** 2 * V**2
        return RotorState(
            phi=phi,
            a=a,
            ap=ap,
            alpha=alpha,
            p_n=p_n,
            p_t=p_t,
            thrust=thrust,
            torque=torque,
            power=power,
            cp=power / (q_area * V),
            ct=thrust / q_area,
            cq=torque / (q_area * R * cc),
        )

    def _where(self, failed: np.ndarray, shape: tuple, V: np.ndarray, Om: np.ndarray, th: np.ndarray) -> str:
        """The first failed element of a flat (operating points × stations) mask, for a message."""
        k = int(np.flatnonzero(failed)[0])
        *point, i = np.unravel_index(k, shape)
        point = tuple(point)
        return (
            f"station {i + 1} of {self.n} (r = {self.r[i]:.4g} m, airfoil {self.blade.polars[self.airfoil[i]].name}), "
            f"wind speed {V[point]:g} m/s, rotor speed {Om[point]:.4g} rad/s, pitch {math.degrees(th[point]):.4g} deg"
        )

    def _loads_numeric(self, phi, station, vx, vy, pitch, a, ap):
        """Loads of the converged elements (rigid rotor): W from the induction, then c_l, c_d at α."""
        wn, wt = vx * (1 - a), vy * (1 + ap)
        alpha = np.angle(np.exp(1j * (phi - self.twist[station] - pitch)))
        cl = np.empty(phi.shape)
        cd = np.empty(phi.shape)
        for k, polar in enumerate(self.blade.polars):
            m = self.airfoil[station] == k
            cl[m] = np.interp(alpha[m], polar.alpha, polar.cl)
            cd[m] = np.interp(alpha[m], polar.alpha, polar.cd)
        w = np.hypot(wn, wt)
        q = 0.5 * self.blade.air_density * self.chord[station] * w
        return q * (cl * wt + cd * wn), q * (cl * wn - cd * wt), alpha

    def trim_pitch(
        self,
        wind_speed: float,
        rotor_speed: float,
        torque: float,
        bounds=(0.0, _TRIM_PITCH_MAX),
        *,
        cone: float = 0.0,
        tilt: float = 0.0,
    ) -> float:
        """Collective pitch (rad) at which the steady aerodynamic torque equals `torque` (the trimmed start).

        Parameters
        ----------
        wind_speed : float
            Wind speed (m/s).
        rotor_speed : float
            Rotor speed (rad/s).
        torque : float
            Target aerodynamic torque on the LSS (N m), e.g. N · rated generator torque.
        bounds : tuple of float
            Pitch bracket (rad); the torque falls with pitch above rated, so the root is unique there.
        cone, tilt : float
            Precone and shaft tilt (rad), as in `steady`.

        Raises
        ------
        InputError
            The target torque is not reached inside `bounds` (e.g. below rated wind: pitch 0 gives less).
        """
        check_range("wind_speed", wind_speed, 0, lo_open=True, unit="m/s")

        def excess(th: float) -> float:
            return float(self.steady(wind_speed, rotor_speed, th, cone=cone, tilt=tilt).torque) - torque

        lo, hi = excess(bounds[0]), excess(bounds[1])
        if lo * hi > 0:
            raise InputError(
                f"torque = {torque:g} N m is not reached with pitch in [{math.degrees(bounds[0]):g}, "
                f"{math.degrees(bounds[1]):g}] deg at wind_speed = {wind_speed:g} m/s (aero torque "
                f"{lo + torque:g} to {hi + torque:g} N m)"
            )
        try:
            return brentq(excess, *bounds, xtol=1e-10, maxiter=TRIM_MAXITER)
        except ConvergenceError:  # from `steady`, already naming its station
            raise
        except RuntimeError:  # brentq's own "failed to converge"
            raise ConvergenceError(
                f"trim: the pitch giving aerodynamic torque {torque:g} N m at wind speed {wind_speed:g} m/s and rotor "
                f"speed {rotor_speed:.4g} rad/s did not converge in {TRIM_MAXITER} iterations"
            ) from None

    # --- in-loop Functions -------------------------------------------------------------------------

    def _stations(self, n_blades: int):
        """Per-element constants of n_blades identical blades, blade-major (element = blade·n + station)."""
        tile = lambda v: np.tile(v, n_blades)  # noqa: E731
        return tile(self.r), tile(self.chord), tile(self.twist), tile(self.airfoil), n_blades * self.n

    def induction_function(self, n_blades: int | None = None, iterations: int = 1) -> ca.Function:
        """Compiled-friendly update of the induction state, once per time step (README, 'Aerodynamics').

        ``bem_induction(phi0[m], vx0[m], vy0[m], pitch[B]) -> (phi0_next[m], a[m], ap[m])``, m = B·n elements,
        blade-major. vx0 = V_wind·e_n (m/s), vy0 = Ω r cos(cone) (m/s, rigid rotation only), pitch per blade
        (rad). φ0 takes `iterations` Newton steps on Ning's residual, each limited to ±0.1 rad (a step by the
        sign of R where R' ≤ 0) and kept in [1e-6, π/2], the windmill bracket, where normal operation lives:
        from any start in the bracket φ0 reaches the root. a, a' are those of the incoming φ0 (the best
        estimate at the start of the step: no extra evaluation). Start φ0 from `steady`.
        """
        B = n_blades or self.blade.n_blades
        r, chord, twist, af, m = self._stations(B)
        phi = ca.SX.sym("phi0", m)
        vx = ca.SX.sym("vx0", m)
        vy = ca.SX.sym("vy0", m)
        pitch = ca.SX.sym("pitch", B)
        out_phi, out_a, out_ap = [], [], []
        for i in range(m):
            theta = twist[i] + pitch[i // self.n]
            vyi = ca.fmax(vy[i], _MIN_VY)
            p = phi[i]
            for it in range(iterations):
                sym = ca.SX.sym("p")
                e = self._element(sym, vx[i], vyi, r[i], chord[i], theta, int(af[i]), windmill_only=True)
                res = e["residual"]
                dres = ca.jacobian(res, sym)
                sub = ca.substitute([res, dres, e["a"], e["ap"]], [sym], [p])
                if it == 0:
                    out_a.append(sub[2])
                    out_ap.append(sub[3])
                newton = ca.fmin(ca.fmax(-sub[0] / sub[1], -_MAX_STEP), _MAX_STEP)
                # R(0+) < 0 < R(π/2) and R rises through the root (Ning); where a polar kink flattens it,
                # step towards the root by the sign of R instead, as bisection would.
                step = ca.if_else(sub[1] > 0, newton, -ca.sign(sub[0]) * _MAX_STEP / 2)
                p = ca.fmin(ca.fmax(p + step, _PHI_EPS), math.pi / 2)
            out_phi.append(p)
        return ca.Function(
            "bem_induction",
            [phi, vx, vy, pitch],
            [ca.vertcat(*out_phi), ca.vertcat(*out_a), ca.vertcat(*out_ap)],
            ["phi0", "vx0", "vy0", "pitch"],
            ["phi0_next", "a", "ap"],
            {"cse": True},  # the derivative rebuilds sin φ, cos φ, …: common subexpressions merged once
        )

    def loads_function(self, n_blades: int | None = None) -> ca.Function:
        """Element loads with the structural velocities in the inflow (README, 'Aerodynamics').

        ``bem_loads(a[m], ap[m], vx0[m], vy0[m], wn[m], wt[m], pitch[B]) -> (p_n[m], p_t[m], alpha[m])`` with
        wn = V_wind·e_n − v_n and wt = v_t − V_wind·e_t the relative inflow from the wind and the absolute
        point velocity (the turbine interface's ``station`` outputs v_n, v_t), vx0, vy0 as in
        `induction_function`; p_n along +e_n, p_t along +e_t (N/m).
        """
        B = n_blades or self.blade.n_blades
        _, chord, twist, af, m = self._stations(B)
        names = ["a", "ap", "vx0", "vy0", "wn", "wt"]
        a, ap, vx0, vy0, wn, wt = (ca.SX.sym(s, m) for s in names)
        pitch = ca.SX.sym("pitch", B)
        Wn = wn - a * vx0
        Wt = wt + ap * vy0
        W = ca.sqrt(Wn * Wn + Wt * Wt)
        pn, pt, al = [], [], []
        for i in range(m):
            alpha = _wrap(ca.atan2(Wn[i], Wt[i]) - twist[i] - pitch[i // self.n])
            cl_cd = self._lookup[int(af[i])](alpha)
            q = 0.5 * self.blade.air_density * chord[i] * W[i]
            pn.append(q * (cl_cd[0] * Wt[i] + cl_cd[1] * Wn[i]))
            pt.append(q * (cl_cd[0] * Wn[i] - cl_cd[1] * Wt[i]))
            al.append(alpha)
        return ca.Function(
            "bem_loads",
            [a, ap, vx0, vy0, wn, wt, pitch],
            [ca.vertcat(*pn), ca.vertcat(*pt), ca.vertcat(*al)],
            [*names, "pitch"],
            ["p_n", "p_t", "alpha"],
        )

    def coupled_function(self, station: ca.Function, rotor: ca.Function, modes, param_names) -> ca.Function:
        """Loads and generalised forces of the whole rotor from the turbine model's kinematics (SX, compiles).

        Built on the interface of ``derive/turbine.py`` (``/tmp/coord/turbine_interface.md`` v1):
        ``station(x, t, p, s) -> (v_n, v_t, J_n, J_t, pos)`` with s = [blade, r, Φ_f, Φ_e, w_f, w_e], and
        ``rotor(x, t, p) -> (psi, Omega, omega_gen, e_n, e_t)``.

        ``turbine_aero(x, t, p, a[m], ap[m], u[m], pitch[B]) -> (Q[ndof], p_n[m], p_t[m], vx0[m], vy0[m], pos[3, m])``:
        u is the wind speed along X1 at each element (m/s; uniform V0, or turbulence sampled at the previous
        `pos`), a, ap the induction state of `induction_function`. vx0 = u e_n·X1 and vy0 = Ω r cos(cone) are
        the rigid-rotor inflow that `induction_function` takes; wn = u e_n·X1 − v_n, wt = v_t − u e_t·X1 the
        relative inflow with the structural velocities (option A); Q = Σ w (J_nᵀ p_n + J_tᵀ p_t).

        The station kinematics are inlined for the constant station data and common subexpressions merged, so
        each blade's frame (azimuth, tilt, cone, tower-top rotations) is computed once, not once per station:
        for the NREL 5 MW and the 13-DOF kinematics this is 2.5× cheaper than mapping ``station``.

        Parameters
        ----------
        station, rotor : casadi.Function
            The model's ``{model}_station`` and ``{model}_rotor``.
        modes : array_like, shape (n, 4)
            Φ_f, Φ_e, w_f (1/m), w_e (1/m) at the stations `r` (identical blades; w may be 0).
        param_names : sequence of str
            The model's parameter order, to find ``cone`` (rad; 0 if the model has none).
        """
        modes = np.asarray(modes, dtype=float)
        if modes.shape != (self.n, 4):
            raise InputError(f"modes has shape {modes.shape}; it must be ({self.n}, 4): Φ_f, Φ_e, w_f, w_e per station")
        B = self.blade.n_blades
        m = B * self.n
        blade = np.repeat(np.arange(B, dtype=float), self.n)
        S = np.column_stack([blade, np.tile(self.r, B), np.tile(modes, (B, 1))])
        x = ca.SX.sym("x", station.size1_in(0))
        t = ca.SX.sym("t")
        p = ca.SX.sym("p", station.size1_in(2))
        a, ap, u = (ca.SX.sym(name, m) for name in ("a", "ap", "u"))
        pitch = ca.SX.sym("pitch", B)
        points = [station(x, t, p, ca.DM(row)) for row in S]
        v_n, v_t = ca.vertcat(*(o[0] for o in points)), ca.vertcat(*(o[1] for o in points))
        J_n, J_t = ca.vertcat(*(o[2] for o in points)), ca.vertcat(*(o[3] for o in points))
        pos = ca.horzcat(*(o[4] for o in points))
        _, Omega, _, e_n, e_t = rotor(x, t, p)
        names = list(param_names)
        cone = p[names.index("cone")] if "cone" in names else 0
        n_x = ca.repmat(e_n[0, :], self.n, 1)  # blade j's e_n·X1, one row per station: column j
        t_x = ca.repmat(e_t[0, :], self.n, 1)
        en_x, et_x = ca.vec(n_x), ca.vec(t_x)  # blade-major, as the elements
        vx0 = u * en_x
        vy0 = Omega * ca.cos(cone) * np.tile(self.r, B)
        p_n, p_t, _ = self.loads_function(B)(a, ap, vx0, vy0, vx0 - v_n, v_t - u * et_x, pitch)
        Q = self.generalized_forces(p_n, p_t, J_n, J_t)
        return ca.Function(
            "turbine_aero",
            [x, t, p, a, ap, u, pitch],
            [Q, p_n, p_t, vx0, vy0, pos],
            ["x", "t", "p", "a", "ap", "u", "pitch"],
            ["Q", "p_n", "p_t", "vx0", "vy0", "pos"],
            {"cse": True},
        )

    def generalized_forces(self, p_n, p_t, J_n, J_t):
        """Generalised aerodynamic forces by virtual work: Σ_i w_i (J_n,iᵀ p_N,i + J_t,iᵀ p_T,i).

        Parameters
        ----------
        p_n, p_t : casadi.SX/MX or numpy.ndarray, shape (m,)
            Element loads along e_n and e_t (N/m), blade-major.
        J_n, J_t : casadi.SX/MX or numpy.ndarray, shape (m, ndof)
            e_n·∂ṙ/∂q̇ and e_t·∂ṙ/∂q̇ of each element (the interface's ``station`` outputs, stacked).

        Returns
        -------
        Q, shape (ndof,): N for translational and modal DOFs, N m for rotations.
        """
        w = np.tile(self.weights, J_n.shape[0] // self.n)
        if isinstance(p_n, np.ndarray) and isinstance(J_n, np.ndarray):
            return J_n.T @ (w * p_n) + J_t.T @ (w * p_t)
        return ca.mtimes(J_n.T, w * p_n) + ca.mtimes(J_t.T, w * p_t)


@dataclass(frozen=True)
class PerformanceTable:
    """A rotor performance table on a (tip-speed ratio × pitch) grid, as the ROSCO toolbox writes it.

    Attributes
    ----------
    tsr : numpy.ndarray
        Tip-speed ratios Ω R/V (-), rows.
    pitch_deg : numpy.ndarray
        Pitch angles (deg), columns.
    cp, ct, cq : numpy.ndarray
        Power, thrust and torque coefficients (-), shape (tsr, pitch).
    wind_speed : float
        Wind speed of the table (m/s).
    """

    tsr: np.ndarray
    pitch_deg: np.ndarray
    cp: np.ndarray
    ct: np.ndarray
    cq: np.ndarray
    wind_speed: float


def read_performance_table(path) -> PerformanceTable:
    """Read a ROSCO ``Cp_Ct_Cq.*.txt`` table (own reader: the ROSCO toolbox is not a dependency).

    The file has '#'-comment lines announcing the pitch vector, the TSR vector, the wind speed, then the
    Cp, Ct and Cq matrices (one TSR per line). The announced entry counts are not trusted (the NREL 5 MW
    file announces 36 pitch angles and lists 30); the vectors are read as written.
    """
    lines = Path(path).read_text().splitlines()

    def after(marker: str) -> int:
        hits = [i for i, line in enumerate(lines) if line.startswith("#") and marker in line]
        if len(hits) != 1:
            raise InputError(f"{path}: expected one comment line containing {marker!r}, found {len(hits)}")
        return hits[0]

    def vector(marker: str) -> np.ndarray:
        return np.array(lines[after(marker) + 1].split(), dtype=float)

    pitch, tsr, wind = vector("Pitch angle vector"), vector("TSR vector"), vector("Wind speed vector")

    def matrix(marker: str) -> np.ndarray:
        start = after(marker) + 1
        rows = [line.split() for line in lines[start:] if line.strip() and not line.startswith("#")][: tsr.size]
        table = np.array(rows, dtype=float)
        if table.shape != (tsr.size, pitch.size):
            raise InputError(f"{path}: {marker} table has shape {table.shape}; expected ({tsr.size}, {pitch.size})")
        return table

    return PerformanceTable(
        tsr=tsr,
        pitch_deg=pitch,
        cp=matrix("Power coefficient"),
        ct=matrix("Thrust coefficient"),
        cq=matrix("Torque coefficient"),
        wind_speed=float(wind[0]),
    )


def compare_with_table(
    bem: BEM,
    table: PerformanceTable,
    *,
    tsr_range: tuple[float, float] = (4.0, 12.0),
    pitch_range_deg: tuple[float, float] = (0.0, 10.0),
    cone: float = 0.0,
    tilt: float = 0.0,
) -> dict:
    """Steady BEM Cp and Ct on the table's grid points inside the given ranges, and the differences.

    Ω = λ V/R_tip at the table's wind speed. Returns a dict with the grid (``tsr``, ``pitch_deg``, 2-D), ours
    and the table's ``cp``, ``ct``, ``table_cp``, ``table_ct``, the differences ``d_cp``, ``d_ct`` (ours −
    table), and ``max_d_cp``, ``max_d_ct``, ``cp_max``, ``table_cp_max`` as (value, tsr, pitch_deg).
    """
    rows = (table.tsr >= tsr_range[0]) & (table.tsr <= tsr_range[1])
    cols = (table.pitch_deg >= pitch_range_deg[0]) & (table.pitch_deg <= pitch_range_deg[1])
    tsr, pitch = np.meshgrid(table.tsr[rows], table.pitch_deg[cols], indexing="ij")
    V = table.wind_speed
    state = bem.steady(V, tsr * V / bem.blade.tip_radius, np.radians(pitch), cone=cone, tilt=tilt)
    ref_cp, ref_ct = table.cp[np.ix_(rows, cols)], table.ct[np.ix_(rows, cols)]
    d_cp, d_ct = state.cp - ref_cp, state.ct - ref_ct

    def at(values: np.ndarray, i: int) -> tuple[float, float, float]:
        return float(values.flat[i]), float(tsr.flat[i]), float(pitch.flat[i])

    return {
        "tsr": tsr,
        "pitch_deg": pitch,
        "cp": state.cp,
        "ct": state.ct,
        "table_cp": ref_cp,
        "table_ct": ref_ct,
        "d_cp": d_cp,
        "d_ct": d_ct,
        "max_d_cp": at(d_cp, int(np.argmax(np.abs(d_cp)))),
        "max_d_ct": at(d_ct, int(np.argmax(np.abs(d_ct)))),
        "cp_max": at(state.cp, int(np.argmax(state.cp))),
        "table_cp_max": at(ref_cp, int(np.argmax(ref_cp))),
    }
