"""What a report or the web app shows, gathered from the library as plain results (no drawing).

The presentation layer computes nothing of the model itself: every number here comes from a
library call (:mod:`swingdrive.kinematics`, :mod:`swingdrive.te`, :mod:`swingdrive.analysis`,
:mod:`swingdrive.rig`). What this module adds is the choice of *what* to show.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from swingdrive.config import Config, load_config
from swingdrive.constants import MODELS
from swingdrive.te import ERROR_GROUPS, paper_errors, transmission_error
from swingdrive.te.api import DEFAULT_STEP_DEG  # the library default (ReportOptions reads it from here)

COMPARED_MODELS = MODELS  # the three models of MODEL.md sect. 6, overlaid on the combined curve


def as_config(config) -> Config:
    """A :class:`Config`, a path to a TOML file, or ``None`` (the paper's drive)."""
    if isinstance(config, Config):
        return config
    return load_config(None if config is None else Path(config))


def config_errors(cfg: Config, fallback: bool = True):
    """The :class:`ErrorSet` of a config, and whether it came from the file (``False``: paper conditions).

    A config without an ``[errors]`` table gets the paper's study conditions (Wei 2020, sect. 5:
    0.006 mm and pi/3 for every error), so that a report of a bare design still shows how each
    error type acts on it.
    """
    if cfg.errors or not fallback:
        return cfg.error_set(), True
    return paper_errors(cfg.design), False


def active_groups(errors) -> list[str]:
    """The error groups (:data:`swingdrive.te.ERROR_GROUPS`) in which ``errors`` is not zero."""
    return [g for g in ERROR_GROUPS if not errors.only(g).is_zero]


def te_by_group(design, errors, *, model="linear", combine="loaded", tooth=0, step_deg=DEFAULT_STEP_DEG):
    """TE of each active error group alone and of all of them together (``"combined"``).

    Returns ``{group: TEResult}``; ``combined`` is present whenever any group is active.
    """
    out = {}
    groups = active_groups(errors)
    for g in groups:
        out[g] = transmission_error(design, errors.only(g), model=model, combine=combine, tooth=tooth, step_deg=step_deg)
    if groups:
        out["combined"] = transmission_error(design, errors, model=model, combine=combine, tooth=tooth, step_deg=step_deg)
    return out


def te_models(design, errors, *, combine="loaded", tooth=0, step_deg=DEFAULT_STEP_DEG, models=COMPARED_MODELS):
    """The combined TE under each model: ``{model: TEResult}``."""
    return {m: transmission_error(design, errors, model=m, combine=combine, tooth=tooth, step_deg=step_deg) for m in models}


def te_table(results: dict) -> list[dict]:
    """Rows ``{name, max_abs_arcsec, peak_to_peak_arcsec, valid_fraction}`` from ``{name: TEResult}``."""
    rows = []
    for name, res in results.items():
        rows.append({
            "name": name,
            "max_abs_arcsec": float(np.degrees(res.max_abs()) * 3600.0),
            "peak_to_peak_arcsec": float(np.degrees(res.peak_to_peak()) * 3600.0),
            "valid_fraction": float(np.mean(res.valid)),
        })
    return rows
