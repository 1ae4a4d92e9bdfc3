"""The drive's basic endpoints: version, the form's defaults, design summary, TE curves, drawing, profile files.

* ``GET /api/version``, ``GET /api/defaults`` (the paper's drive and study conditions, to fill the form);
* ``POST /api/design``: :func:`swingdrive.kinematics.design_summary` of the form's drive;
* ``POST /api/te``: the TE of each error group alone and of all together
  (:func:`swingdrive.report.data.te_by_group`), ring angle [deg] and TE [arcsec];
* ``POST /api/drawing``: both actual profiles [mm] and the mesh state of every tooth over one WG
  revolution (the page animates the drive from it);
* ``POST /api/profile.dxf`` / ``.csv`` / ``.svg``: :func:`swingdrive.io.export.export_profiles`.

:func:`make_router` builds the router of one app (its work folder and uploaded tables).
"""

from __future__ import annotations

import uuid
from typing import Any

import numpy as np
from fastapi import APIRouter, Body

from swingdrive import __version__
from swingdrive.design import Design
from swingdrive.report import data as D
from swingdrive.web.common import (
    DRAWING_FRAMES,
    MAX_FRAMES,
    PROFILE_POINTS_PER_CYCLE,
    WebContext,
    attachment,
    choice,
    curve,
    errors_of,
    float_option,
    group_label,
    int_option,
    ok_json,
    options_of,
    te_options,
)

PROFILE_MEDIA = {"dxf": "application/dxf", "csv": "text/csv", "svg": "image/svg+xml"}


def _motion_laws():
    from swingdrive.motion import MOTION_LAWS

    return MOTION_LAWS


def make_router(ctx: WebContext) -> APIRouter:
    """The drive's endpoints of the app whose state is ``ctx``."""
    router = APIRouter()

    @router.get("/api/version")
    def version():
        return {"swingdrive": __version__}

    @router.get("/api/defaults")
    def defaults():
        """The paper's drive and study conditions, to fill the form."""
        from swingdrive.config import default_tolerance_table
        from swingdrive.config import paper_error_table

        return ok_json({
            "design": Design().to_dict(),
            "errors": paper_error_table(),
            "tolerances": default_tolerance_table(),
            "choices": {"motion_law": list(_motion_laws()), "ring_rotation": ["same", "opposite"]},
            "features": {"study": True, "rig": True},  # every part of the library is always there (the page's API keeps the field)
        })

    @router.post("/api/design")
    def design(body: Any = Body(None)):
        from swingdrive.kinematics import design_summary

        cfg = ctx.config_of(body)
        return ok_json({"summary": design_summary(cfg.design)})

    @router.post("/api/te")
    def te(body: Any = Body(None)):
        cfg = ctx.config_of(body)
        o = te_options(options_of(body))
        errors = errors_of(cfg)
        results = D.te_by_group(cfg.design, errors, **o)
        curves = [curve(r, name, group_label(name)) for name, r in results.items()]
        return ok_json({"options": o, "curves": curves, "table": D.te_table(results),
                        "message": "" if curves else "every error is zero: the drive has no transmission error"})

    @router.post("/api/drawing")
    def drawing(body: Any = Body(None)):
        cfg = ctx.config_of(body)
        n = int_option(options_of(body), "frames", DRAWING_FRAMES, 1, MAX_FRAMES)
        return ok_json(drawing_json(cfg.design, n))

    def _profile(fmt):
        def handler(body: Any = Body(None)):
            from swingdrive.io.export import export_profiles

            cfg = ctx.config_of(body)
            opts = options_of(body)
            member = choice("member", opts.get("member", "both"), ("wg", "ring", "both"))
            tol = float_option(opts, "chord_tol", 1e-3, 1e-6, 1.0, "mm")
            path = ctx.work / f"profile-{uuid.uuid4().hex[:8]}.{fmt}"
            export_profiles(cfg.design, path, fmt=fmt, member=member, chord_tol=tol)
            data = path.read_bytes()
            path.unlink(missing_ok=True)
            return attachment(data, PROFILE_MEDIA[fmt], f"swingdrive_profiles.{fmt}")

        return handler

    for fmt in ("dxf", "csv", "svg"):
        router.post(f"/api/profile.{fmt}")(_profile(fmt))
    return router


def drawing_json(d, n: int) -> dict:
    """Profiles [mm] of both members and the mesh state of every tooth at ``n`` WG angles over a revolution."""
    from swingdrive.geometry import actual_profile
    from swingdrive.kinematics import mesh_state

    u_wg = np.linspace(0.0, 2 * np.pi * d.waves, PROFILE_POINTS_PER_CYCLE * d.waves, endpoint=False)
    u_ring = np.linspace(0.0, 2 * np.pi * d.ring_teeth, PROFILE_POINTS_PER_CYCLE * d.ring_teeth, endpoint=False)
    phi = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    st = mesh_state(d, phi)
    r3 = lambda a: np.round(a, 3)  # noqa: E731  (1 um on screen is plenty)
    return {
        "movable_teeth": d.movable_teeth, "roller_radius": d.roller_radius, "distribution_radius": d.distribution_radius,
        "signed_ratio": d.signed_ratio,
        "wg_profile": r3(actual_profile(d, u_wg, "wg")), "ring_profile": r3(actual_profile(d, u_ring, "ring")),
        "frames": {
            "wg_angle_deg": np.degrees(phi), "ring_angle_deg": np.degrees(phi / d.signed_ratio),
            "O1": r3(st.O1), "O2": r3(st.O2), "M": r3(st.M), "N": r3(st.N), "lift": st.lift,
        },
    }
