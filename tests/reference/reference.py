"""Accurate reference integration of the coupled half-car + driver system.

Independent of the core's numerics: the road is evaluated analytically (no
sampling), car and driver are integrated together as one ODE by scipy's
DOP853 with tight tolerances, and the integration restarts at every kink of
the input (hump edges, trapezoid corners) so that no step straddles one.  It
shares only the model definitions (the half-car right-hand side and the
driver matrices) with the core: it checks the integrators, not the model.
It is slow (seconds per run); that is its job.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from humps_sim.core import driver as driver_model
from humps_sim.core import halfcar, road
from humps_sim.core.params import DriverParams, HumpDesign, RunOptions, VehicleParams


def reference_run(design: HumpDesign, speed_mps: float, vehicle: VehicleParams | None = None,
                  driver: DriverParams | None = None, options: RunOptions | None = None,
                  rtol: float = 1e-10, atol: float = 1e-12) -> dict:
    vehicle = vehicle or VehicleParams()
    driver = driver or DriverParams()
    options = options or RunOptions()
    packed = halfcar.pack_parameters(vehicle)
    matrices = driver_model.assemble(driver, options.seat_dof, options.head_gravity,
                                     vehicle.gravity_mps2)
    n = matrices.n_dof
    mass_inv = np.linalg.inv(matrices.mass)
    levers = np.array([vehicle.thigh_point_behind_cg_m, vehicle.pelvis_point_behind_cg_m,
                       vehicle.back_point_behind_cg_m])
    wheelbase = vehicle.wheelbase_m

    def contact_points(car):
        zb, vb, th, om = car[0], car[1], car[2], car[3]
        s, c = np.sin(th), np.cos(th)
        u = np.concatenate([zb + levers * s, levers * (1.0 - c)])
        udot = np.concatenate([vb + levers * om * c, levers * om * s])
        return u, udot

    def rhs(t, y):
        car = y[:8]
        q, qdot = y[8:8 + n], y[8 + n:]
        inputs = [float(x) for x in road.wheel_inputs(design, speed_mps, t, wheelbase)]
        dcar, _ = halfcar.derivative(vehicle, car, inputs, options.unilateral_tyre, packed)
        u, udot = contact_points(car)
        force = (matrices.input_stiffness @ u + matrices.input_damping @ udot
                 - matrices.stiffness @ q - matrices.damping @ qdot)
        return np.concatenate([dcar, qdot, mass_inv @ force])

    t_eval = np.arange(options.samples) * options.sample_period_s
    t_end = t_eval[-1]
    kinks = [k for k in road.kink_times(design, speed_mps, wheelbase) if 0.0 < k < t_end]
    bounds = [0.0] + kinks + [t_end]
    y = np.zeros(8 + 2 * n)
    states = np.zeros((t_eval.size, y.size))
    for start, stop in zip(bounds[:-1], bounds[1:]):
        inside = (t_eval >= start) & (t_eval <= stop)
        # Always end the piece's output on its boundary, to restart from it.
        times = np.unique(np.concatenate([t_eval[inside], [stop]]))
        sol = solve_ivp(rhs, (start, stop), y, method="DOP853", rtol=rtol, atol=atol,
                        t_eval=times)
        if not sol.success:
            raise RuntimeError(sol.message)
        states[inside] = sol.y.T[np.isin(times, t_eval[inside])]
        y = sol.y[:, -1]
    # The driver's accelerations at the samples: rhs's last n rows, for all
    # samples at once (they depend on the states only, not on the road).
    zb, vb, th, om = (states[:, i:i + 1] for i in range(4))
    s, c = np.sin(th), np.cos(th)
    u = np.hstack([zb + levers * s, levers * (1.0 - c)])
    udot = np.hstack([vb + levers * om * c, levers * om * s])
    q, qdot = states[:, 8:8 + n], states[:, 8 + n:]
    force = (u @ matrices.input_stiffness.T + udot @ matrices.input_damping.T
             - q @ matrices.stiffness.T - qdot @ matrices.damping.T)
    accelerations = force @ mass_inv.T
    lh = driver.head_lever_m
    head_az = accelerations[:, 8]
    head_ax = lh * accelerations[:, 9]
    return {
        "time_s": t_eval,
        "states": states,
        "head_vertical": head_az,
        "head_horizontal": head_ax,
        "rms_az_head": float(np.sqrt(np.mean(head_az ** 2))),
        "rms_ax_head": float(np.sqrt(np.mean(head_ax ** 2))),
    }
