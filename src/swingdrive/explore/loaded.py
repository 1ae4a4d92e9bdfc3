"""Objectives from the loaded drive (MODEL.md sect. 9, :mod:`swingdrive.load`): capacity, rigidity, lost motion.

- ``torque_capacity`` [N·m] and ``rigidity`` [N·m/arcmin] are figures of the error-free drive: the
  datasheet values a maker quotes for the design (:func:`swingdrive.load.datasheet`).
- ``lost_motion_p99`` [arcmin] is the ``yield`` percentile of lost motion over drives *built* to the
  tolerances. Lost motion is where errors matter: an error-free drive has only the elastic part,
  while a built drive has clearance (or preload) from its errors. Each of ``lost_motion_samples``
  assemblies (the first ones of the requirement's seeded streams, the same assemblies as the TE
  Monte Carlo: :func:`swingdrive.analysis.tolerance.draw_assemblies`) is solved with the loaded
  model on the datasheet positions, each tooth's kinematic TE from the first-order (``linear``)
  model. The percentile is the empirical one (``numpy.quantile``, linear interpolation) of that
  small sample; with the default 16 assemblies it is, for a 99 % yield, close to the sample's
  maximum, and it moves between repeated seeds by the spread given in docs/design.md. It is a
  deterministic function of the design for a fixed seed and sample count, which is what the
  search needs; quote a large-sample figure from ``swingdrive tolerance`` for a chosen design.
"""

from __future__ import annotations

import time

import numpy as np

LOST_MOTION_MODEL = "linear"  # per-tooth kinematic TE of a sampled assembly: first order (the errors are
# micrometres on a 12 mm rod; the linear model is within ~1e-3 relative of exact there, `swingdrive verify`)
N_TORQUE = 3  # torque levels of the datasheet curve: only the +-3 %, 50 % and 100 % points are used here


def load_spec(requirement, face_width):
    """The loaded-drive spec of a candidate: the requirement's ``[load]`` plus its face width [mm],
    rated torque [N·m] and allowable pressure [MPa]."""
    from swingdrive.config import load_spec_from_table

    table = dict(requirement.load)
    table.update(face_width=float(face_width), rated_torque=float(requirement.rated_torque),
                 allowable_pressure=float(requirement.allowable_pressure))
    return load_spec_from_table(table)


def _datasheet(design, spec, errors=None):
    from swingdrive.load import datasheet

    return datasheet(design, spec, errors, model=LOST_MOTION_MODEL, n_torque=N_TORQUE, te_wg_angle=[0.0])


def sample_errors(design, requirement):
    """The first ``lost_motion_samples`` seeded assemblies built to the tolerances, as ErrorSets."""
    from swingdrive.analysis.tolerance import draw_assemblies
    from swingdrive.config import tolerances_from_table
    from swingdrive.te.errors import ErrorSet

    spec = tolerances_from_table(requirement.tolerances or None, design)
    z = draw_assemblies(spec, requirement.seed, 0, requirement.lost_motion_samples) * spec.scale()
    return [ErrorSet.from_vector(design, row, spec.wg_orders) for row in z]


def lost_motion_sample(design, requirement, spec=None) -> np.ndarray:
    """Lost motion [arcmin] of each sampled assembly (:func:`sample_errors`), as
    :func:`swingdrive.load.datasheet` defines it with the ``linear`` per-tooth model, all assemblies
    solved in one call.

    The datasheet's lost motion of one assembly is the largest, over the datasheet positions, of
    ``dtheta(-3 % T_R) - dtheta(+3 % T_R)``. The equilibrium at each WG position is an independent
    1-D root, and the geometry, compliances and arms do not depend on the errors, only the gaps do
    (MODEL.md sect. 9: ``g_j = OT_j e_j``, from the first-order model :func:`swingdrive.load.linear_gap`,
    linear in the errors). So the error-free tooth set is built once, the gaps of all assemblies are
    stacked along the position axis, and one solve gives every assembly's wind-up at the two torques.
    A test checks this against :func:`swingdrive.load.datasheet` assembly by assembly.
    """
    from dataclasses import replace

    from swingdrive.kinematics import mesh_state
    from swingdrive.load import datasheet_positions, linear_gap, tooth_set
    from swingdrive.load.datasheet import LOST_MOTION_FRACTION, RAD_PER_ARCMIN
    from swingdrive.load.solver import solve_tooth_set

    spec = load_spec(requirement, requirement.reference["face_width"]) if spec is None else spec
    errors = sample_errors(design, requirement)
    phi = datasheet_positions(design)
    ts = tooth_set(design, spec, phi)
    state = mesh_state(design, phi, ts.teeth)
    gap = np.concatenate([linear_gap(design, e, state) for e in errors])
    n = len(errors)
    arm = np.tile(ts.arm, (n, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        e = np.where(np.abs(arm) > 0.0, gap / np.where(arm != 0.0, arm, 1.0), 0.0)
    tile = lambda a: np.tile(a, (n, 1))
    stacked = replace(ts, wg_angle=np.tile(phi, n), arm=arm, arm_wg=tile(ts.arm_wg), rho=tile(ts.rho), gap=gap,
                      compliance=tile(ts.compliance), radius_wg=tile(ts.radius_wg), radius_ring=tile(ts.radius_ring),
                      kinematic_te=e)
    t_r = float(spec.rated_torque)
    d = solve_tooth_set(stacked, spec, [-LOST_MOTION_FRACTION * t_r, LOST_MOTION_FRACTION * t_r]).dtheta
    lost = (d[:, 0] - d[:, 1]) / RAD_PER_ARCMIN
    return lost.reshape(n, len(phi)).max(axis=1)


def lost_motion_sample_datasheet(design, requirement, spec=None) -> np.ndarray:
    """:func:`lost_motion_sample` the slow way, one :func:`swingdrive.load.datasheet` per assembly (for tests)."""
    spec = load_spec(requirement, requirement.reference["face_width"]) if spec is None else spec
    return np.array([_datasheet(design, spec, e).lost_motion_arcmin for e in sample_errors(design, requirement)])


def load_objectives(design, face_width, requirement, objectives, timings: dict) -> dict:
    """``torque_capacity`` [N·m], ``rigidity`` [N·m/arcmin] and (asked for or budgeted) ``lost_motion_p99`` [arcmin].

    ``face_width`` is the rollers' contact length [mm]; ``timings`` accumulates seconds per stage.
    """
    t0 = time.perf_counter()
    spec = load_spec(requirement, face_width)
    ds = _datasheet(design, spec)
    out = {"torque_capacity": float(ds.torque_capacity_Nm), "rigidity": float(ds.rigidity_Nm_per_arcmin)}
    t1 = time.perf_counter()
    timings["load"] = timings.get("load", 0.0) + t1 - t0
    if "lost_motion_p99" in objectives or requirement.lost_motion_budget_arcmin is not None:
        lm = lost_motion_sample(design, requirement, spec)
        out["lost_motion_p99"] = float(np.quantile(lm, requirement.yield_))
        timings["load_monte_carlo"] = timings.get("load_monte_carlo", 0.0) + time.perf_counter() - t1
    return out
