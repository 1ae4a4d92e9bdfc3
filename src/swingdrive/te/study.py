"""The paper's study (Wei 2020, sect. 5) and the model check (linear vs exact, paper vs exact).

``paper_study`` recomputes Wei 2020, Fig. 6a-g under the paper's conditions: the paper's drive, each of the
six error types alone at 0.006 mm and phase pi/3, then all six together, one tooth followed over a
ring revolution (the paper draws single-tooth curves, ring angle on the x axis). It measures from
the curves the facts the paper states (max |TE|, ranking, period ratio, peaks per ring revolution,
repeats per WG revolution) and sets them beside the paper's values.

``verify`` checks the models against the exact contact solution: the first-order ``linear`` model
must approach ``exact`` as the square of the error size (log-log slope 2), while the ``paper``
model's differences from ``exact`` do not vanish relative to the TE itself: that is where the
printed superposition disagrees with the true geometry.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swingdrive.constants import MC_STEP_DEG, MODELS, PAPER_STUDY_STEP_DEG
from swingdrive.te.api import ring_revolution, transmission_error
from swingdrive.te.errors import ERROR_GROUPS, PAPER_ERROR_MM, PAPER_PHASE_DEG, ErrorSet, paper_errors
from swingdrive.te.layout import ERROR_TYPE, PAPER_ORDER

GROUP_LABELS = {**{key: ERROR_TYPE[key].label for key in PAPER_ORDER}, "combined": "comprehensive error (Fig. 6g)"}
PAPER_CLAIMS = {
    "max_rod_length_deg": 0.037,
    "max_wg_eccentricity_deg": 0.018,
    "most_influential": "rod_length",
    "eccentric_ranking": ["wg_eccentricity", "rod_eccentricity", "ring_eccentricity"],
    "least_influential": "ring_eccentricity",
    "profile_ranking": ["rod_length", "wg_profile", "ring_profile"],
    "period_ratio_wg_vs_ring_eccentric": 6,
    "ring_profile_peaks_per_ring_rev": 12,
    "combined_repeats_per_ring_rev": 1,
    "combined_identical_changes_per_wg_rev": 2,
}
PERIOD_RTOL = 1e-6  # a shift is a period when the curve matches itself within 1e-6 of its peak-to-peak


def repeats_per_revolution(values, valid) -> int:
    """How many times a curve sampled over one revolution repeats exactly (its largest ``d`` such that
    shifting by ``N/d`` samples maps the curve onto itself within :data:`PERIOD_RTOL`)."""
    values = np.asarray(values, dtype=float)
    n = values.size
    scale = np.ptp(values[valid]) if valid.any() else 0.0
    if scale == 0.0:
        return 0
    for d in sorted((k for k in range(1, n + 1) if n % k == 0), reverse=True):
        shift = n // d
        both = valid & np.roll(valid, -shift)
        if both.any() and np.abs(np.roll(values, -shift) - values)[both].max() <= PERIOD_RTOL * scale:
            return d
    return 1


def count_peaks(values, valid) -> int:
    """Local maxima of the valid segments (strict, cyclic), each counted once."""
    v = np.where(valid, values, -np.inf)
    left, right = np.roll(v, 1), np.roll(v, -1)
    return int(np.sum(valid & np.roll(valid, 1) & np.roll(valid, -1) & (v > left) & (v >= right)))


@dataclass
class PaperStudy:
    """The paper's study (Wei 2020, sect. 5) recomputed: TE curves per error group and model, the summary rows
    (peak-to-peak and max |TE| [deg]) against the paper's stated values, the ranking and the loaded panel."""

    curves: dict  # (group, model) -> TEResult
    models: tuple
    combine: str
    rows: list = field(default_factory=list)
    facts: dict = field(default_factory=dict)
    ranking: dict = field(default_factory=dict)
    loaded_curves: dict = field(default_factory=dict)  # model -> TEResult: all errors, every tooth, rig load
    loaded_torque_Nm: float | None = None

    def plot(self, path_prefix) -> list:
        """Write Wei 2020, Fig. 6a-g recomputed: one PNG per error type (every model overlaid, TE [deg]
        against the ring angle [deg]), the overview and the loaded panel, named after ``path_prefix``
        and the panel; returns the files (:func:`swingdrive.plot.te_plots.plot_paper_study`)."""
        from swingdrive.plot.te_plots import plot_paper_study

        return plot_paper_study(self, path_prefix)

    def to_dict(self) -> dict:
        """Plain values: the conditions (errors [mm], phases [deg], load [N·m]), summary rows, ranking, facts, claims."""
        return {
            "conditions": {"error_mm": PAPER_ERROR_MM, "phase_deg": PAPER_PHASE_DEG, "combine": self.combine, "design": "paper (Wei 2020, sect. 5)",
                           "loaded_torque_Nm": self.loaded_torque_Nm},
            "summary": self.rows,
            "ranking": self.ranking,
            "facts": self.facts,
            "paper_claims": PAPER_CLAIMS,
        }


LOADED_ROW = "combined_loaded"
LOADED_LABEL = "comprehensive error, assembled drive loaded by the rig's torque (Wei 2020 sect. 6)"


def paper_study(design=None, *, models=MODELS, combine: str = "single", step_deg: float = PAPER_STUDY_STEP_DEG,
                tooth: int = 0, loaded_torque_Nm: float | None = 20.0) -> PaperStudy:
    """Reproduce Wei 2020, Fig. 6a-g, and measure the stated facts (see module docstring).

    With ``loaded_torque_Nm`` [N·m] (default 20, the paper's rig load, Wei 2020, sect. 6) the
    combined error set is also solved for the assembled drive under that torque (every tooth, the
    elastic equilibrium of MODEL.md sect. 9, Hertz contacts, steel): one more row and panel.
    """
    from swingdrive.design import PAPER_DESIGN

    design = PAPER_DESIGN if design is None else design
    phi = ring_revolution(design, step_deg)
    groups = list(ERROR_GROUPS) + ["combined"]
    curves = {}
    for g in groups:
        err = paper_errors(design, None if g == "combined" else g)
        for m in models:
            curves[(g, m)] = transmission_error(design, err, phi, model=m, combine=combine, tooth=tooth)
    study = PaperStudy(curves, tuple(models), combine)
    # first sample at mid-lift of the tooth followed (u = pi/2): away from the dwell masks, where a
    # first-order TE does not depend on how close to the dwell one looks
    mid = int(np.argmin(np.abs(np.mod(design.waves * (phi - design.pivot_angles[tooth]), 2 * np.pi) - np.pi / 2)))
    for g in groups:
        row = {"error": g, "label": GROUP_LABELS[g]}
        for m in models:
            res = curves[(g, m)]
            row[f"{m}_max_abs_deg"] = res.max_abs() * 180 / math.pi
            row[f"{m}_peak_to_peak_deg"] = res.peak_to_peak() * 180 / math.pi
            row[f"{m}_mid_lift_deg"] = float(np.degrees(res.te[mid])) if res.valid[mid] else None
        study.rows.append(row)
    if loaded_torque_Nm is not None:
        from swingdrive.load import LoadSpec

        load = LoadSpec(torque=float(loaded_torque_Nm))
        study.loaded_torque_Nm = float(loaded_torque_Nm)
        row = {"error": LOADED_ROW, "label": f"{LOADED_LABEL}: {loaded_torque_Nm:g} N·m"}
        for m in models:
            res = transmission_error(design, paper_errors(design), phi, model=m, combine="loaded", load=load)
            study.loaded_curves[m] = res
            row[f"{m}_max_abs_deg"] = res.max_abs() * 180 / math.pi
            row[f"{m}_peak_to_peak_deg"] = res.peak_to_peak() * 180 / math.pi
            row[f"{m}_mid_lift_deg"] = float(np.degrees(res.te[mid])) if res.valid[mid] else None
            row[f"{m}_mean_deg"] = float(np.degrees(res.te[res.valid].mean())) if res.valid.any() else None
        study.rows.append(row)
    for m in models:
        by = {g: curves[(g, m)].max_abs() for g in ERROR_GROUPS}
        order = sorted(by, key=by.get, reverse=True)
        study.ranking[m] = {
            "by_max_abs": order,
            "eccentric": [g for g in order if ERROR_TYPE[g].kind == "polar"],  # the paper's "eccentric errors"
            "profile": [g for g in order if ERROR_TYPE[g].kind == "scalar"],  # its profile and length errors
        }
    for m in models:
        wg, ring = curves[("wg_eccentricity", m)], curves[("ring_eccentricity", m)]
        comb, prof = curves[("combined", m)], curves[("ring_profile", m)]
        rw, rr = repeats_per_revolution(wg.te, wg.valid), repeats_per_revolution(ring.te, ring.valid)
        half = len(phi) // int(round(2 * design.ratio))  # samples in half a WG revolution
        wg_rev = 2 * half
        a, b = comb.te[:half], comb.te[half:wg_rev]
        ok = comb.valid[:half] & comb.valid[half:wg_rev]
        p2p = np.ptp(comb.te[comb.valid]) if comb.valid.any() else 0.0
        study.facts[m] = {
            "wg_eccentric_repeats_per_ring_rev": rw,
            "ring_eccentric_repeats_per_ring_rev": rr,
            "period_ratio_wg_vs_ring_eccentric": (rw / rr) if rr else None,
            "ring_profile_repeats_per_ring_rev": repeats_per_revolution(prof.te, prof.valid),
            "ring_profile_local_maxima_per_ring_rev": count_peaks(prof.te, prof.valid),
            "combined_repeats_per_ring_rev": repeats_per_revolution(comb.te, comb.valid),
            "combined_half_wg_rev_max_difference_rel": float(np.abs(a - b)[ok].max() / p2p) if ok.any() and p2p else None,
            "combined_half_wg_rev_correlation": float(np.corrcoef(a[ok], b[ok])[0, 1]) if ok.sum() > 2 else None,
        }
    return study


@dataclass
class Verification:
    """Convergence of the linear model to the exact solver: max |linear - exact| [rad] per error size [mm]
    and group, its log-log slope (2 for a first-order model), and the printed model against the exact."""

    sizes_mm: np.ndarray
    linear_vs_exact: dict  # group -> max |linear - exact| [rad] per size
    slopes: dict  # group -> log-log slope
    paper_vs_exact: dict  # group -> dict of comparison numbers at the reference size

    def to_dict(self) -> dict:
        """Plain values: sizes [mm], max |linear - exact| [deg] per size and group, slopes, paper-vs-exact numbers."""
        return {
            "sizes_mm": self.sizes_mm.tolist(),
            "linear_vs_exact_max_abs_deg": {g: (np.degrees(v)).tolist() for g, v in self.linear_vs_exact.items()},
            "linear_vs_exact_loglog_slope": self.slopes,
            "paper_vs_exact": self.paper_vs_exact,
        }


def largest_parameter(err: ErrorSet) -> float:
    """Largest |parameter| [mm] of an error set; a measured WG table (no finite parameter set) counts as 1."""
    return float(np.abs(err.to_vector(err.wg_orders())).max()) if err.wg_profile.table_angle is None else 1.0


def _normalised(err: ErrorSet, size: float) -> ErrorSet:
    scale = largest_parameter(err)
    return err.scaled(size / scale) if scale > 0 else err


def verify(design, errors: ErrorSet | None = None, *, sizes_mm=None, step_deg: float = MC_STEP_DEG, combine: str = "loaded",
           reference_mm: float = PAPER_ERROR_MM) -> Verification:
    """Linear vs exact as the error size grows; paper vs exact per error type.

    Each error group of ``errors`` (default: the paper's conditions) is scaled so that its largest
    parameter equals each size in ``sizes_mm`` [mm] (default 1e-4 ... 1e-1 mm).
    """
    errors = paper_errors(design) if errors is None else errors
    sizes = np.logspace(-4, -1, 7) if sizes_mm is None else np.asarray(sizes_mm, dtype=float)
    phi = ring_revolution(design, step_deg)
    lin_exact, slopes, paper_exact = {}, {}, {}
    for g in ERROR_GROUPS:
        base = errors.only(g)
        if largest_parameter(base) == 0.0:  # this group is absent from the error set
            continue
        diffs = []
        for size in sizes:
            e = _normalised(base, size)
            lin = transmission_error(design, e, phi, model="linear", combine=combine)
            ex = transmission_error(design, e, phi, model="exact", combine=combine)
            both = lin.valid & ex.valid
            diffs.append(float(np.abs(lin.te - ex.te)[both].max()) if both.any() else float("nan"))
        diffs = np.array(diffs)
        lin_exact[g] = diffs
        good = np.isfinite(diffs) & (diffs > 1e-13)  # below ~1e-13 rad the solver's round-off floor rules
        slopes[g] = float(np.polyfit(np.log(sizes[good]), np.log(diffs[good]), 1)[0]) if good.sum() >= 2 else None
        e = _normalised(base, reference_mm)
        pap = transmission_error(design, e, phi, model="paper", combine=combine)
        ex = transmission_error(design, e, phi, model="exact", combine=combine)
        both = pap.valid & ex.valid
        d = (pap.te - ex.te)[both]
        scale = np.ptp(ex.te[both]) if both.any() else 0.0
        corr = float(np.corrcoef(pap.te[both], ex.te[both])[0, 1]) if both.sum() > 2 and np.std(pap.te[both]) > 0 and np.std(ex.te[both]) > 0 else None
        paper_exact[g] = {
            "size_mm": reference_mm,
            "valid_points": int(both.sum()),  # 0: no point where both models hold (dwell, no contact): no result
            "exact_peak_to_peak_deg": float(np.degrees(scale)) if both.any() else None,
            "paper_peak_to_peak_deg": float(np.degrees(np.ptp(pap.te[both]))) if both.any() else None,
            "max_abs_difference_deg": float(np.degrees(np.abs(d).max())) if d.size else None,
            "difference_relative_to_exact_p2p": float(np.abs(d).max() / scale) if scale > 0 else None,
            "correlation": corr,
            "sign_agreement": float(np.mean(np.sign(pap.te[both]) == np.sign(ex.te[both]))) if both.any() else None,
        }
    return Verification(sizes, lin_exact, slopes, paper_exact)
