"""Design exploration: requirement file, rules as margins, objectives, NSGA-II front, sweeps, CLI.

What is established here:
- the margins of :mod:`swingdrive.explore.rules` are positive exactly where ``Design`` validation
  passes (an independent computation of the same rules);
- the paper's drive is a feasible point of the paper's requirement (issue 12);
- every returned design validates and re-evaluates, from its written config, to the reported
  objectives (bit-for-bit: the config round-trips floats exactly and the evaluation is
  deterministic), the set is mutually non-dominated, and it contains a design at least as good as
  the paper's drive in every objective; the same seed gives the same front;
- an infeasible requirement stops with exit 2 and names the binding constraint;
- a sweep's validity boundary in the swing coefficient sits at the undercut limit of
  :func:`swingdrive.geometry.undercut_limit`.
Search runs are kept tiny (a few generations of a small population): the properties above hold for
any run length, because the front is the non-dominated set of an archive that contains the
reference design.
"""

import json
import math

import numpy as np
import pytest

from swingdrive.cli.main import main
from swingdrive.config import load_config
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError, DesignError
from swingdrive.explore import rules
from swingdrive.explore.objectives import (
    OBJECTIVES,
    evaluate,
    evaluate_design,
)
from swingdrive.explore.requirement import paper_requirement, requirement_from_dict
from swingdrive.explore.search import InfeasibleRequirement, non_dominated, optimize

KIN = ("outer_diameter", "min_transmission_angle", "undercut_margin")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _signed(ev, names):
    return np.array([ev.objectives[n] * (1 if OBJECTIVES[n].sense == "min" else -1) for n in names])


# --- requirement ---------------------------------------------------------------------------------

def test_paper_drive_is_feasible_for_the_paper_requirement():
    req = paper_requirement()
    assert (12, 2) in req.tooth_pairs and all(zk == 6 * zh for zk, zh in req.tooth_pairs)
    ev = evaluate(req.reference, req, KIN)
    assert ev.feasible, ev.margins
    # the figures quoted in the requirement module's docstring
    assert ev.objectives["outer_diameter"] == pytest.approx(128.5, abs=0.05)
    assert ev.objectives["min_transmission_angle"] == pytest.approx(21.9, abs=0.05)


@pytest.mark.parametrize("data, match", [
    ({"requirement": {"ratoi": 6}}, r"\[requirement\]: unknown key 'ratoi' \(did you mean 'ratio'\?\)"),
    ({"requirement": {"ratio": 0.5}}, r"\[requirement\].ratio=0.5: must exceed 1"),
    ({"requirement": {"ratio": 6.37}}, r"ratio=6.37: no tooth counts"),
    ({"requirement": {"max_outer_diameter": -3}}, r"max_outer_diameter=-3 mm: must be positive"),
    ({"requirement": {"yield": 1.5}}, r"\[requirement\].yield=1.5: must lie in \(0, 1\)"),
    ({"requirement": {"ratio": 6, "tooth_pairs": [[12, 2]]}}, r"either ratio or tooth_pairs"),
    ({"requirement": {"tooth_pairs": [[2, 3]]}}, r"tooth_pairs\[0\]=\[2, 3\]: must be \[ring_teeth, waves\]"),
    ({"bounds": {"rod_length": [20.0, 10.0]}}, r"\[bounds\].rod_length=\[20.0, 10.0\]: lo must not exceed hi"),
    ({"bounds": {"motion_law": ["sinus"]}}, r"\[bounds\].motion_law=\['sinus'\]: must be a list of motion laws"),
    ({"bounds": {"face_width": [5.0, 30.0]}}, r"face_width=\[5.0, 30.0\]: hi exceeds \[requirement\].max_face_width"),
    ({"reference": {"roller_radius": 30.0}}, r"\[reference\]: not a valid design \(roller_radius=30 mm"),
    ({"bounds": {"ring_teeth": [6.5, 20]}}, r"tooth counts must be integers"),
    ({"load": {"face_width": 12.0}}, r"\[load\].face_width: set it in \[requirement\] or \[bounds\]"),
])
def test_bad_requirement_names_key_value_rule(data, match):
    with pytest.raises(ConfigError, match=match):
        requirement_from_dict(data)


def test_tooth_pairs_and_bounds():
    req = requirement_from_dict({"requirement": {"tooth_pairs": [[18, 3], [12, 2]]},
                                 "bounds": {"motion_law": "cycloidal"}})
    assert req.tooth_pairs == ((12, 2), (18, 3)) and req.ratio is None and req.motion_laws == ("cycloidal",)


# --- rules as margins ------------------------------------------------------------------------------

def test_geometric_margins_agree_with_design_validation():
    """Margins all positive <=> Design(...) builds; a few hundred seeded candidates across the bounds,
    about half of them valid."""
    rng = np.random.default_rng(3)
    agree = valid = 0
    n = 300
    for _ in range(n):
        p = dict(ring_teeth=int(rng.choice([6, 12, 18, 24])), distribution_radius=rng.uniform(30, 70),
                 rod_length=rng.uniform(6, 20), swing_coefficient=rng.uniform(0.05, 0.4),
                 motion_law=str(rng.choice(["harmonic", "cycloidal", "quintic"])))
        p["waves"] = p["ring_teeth"] // 6
        # roller radius and base radius placed so that r0 + r mostly fits (else the test is trivial)
        rb = rng.uniform(abs(p["distribution_radius"] - p["rod_length"]) - 3, p["distribution_radius"] + p["rod_length"] + 3)
        p["roller_radius"] = rng.uniform(3, 10)
        p["base_radius"] = max(rb - p["roller_radius"], 1.0)
        m = rules.geometric_margins(p)
        try:
            Design(**p)
            ok = True
        except DesignError:
            ok = False
        agree += ok == (min(m.values()) > 0)
        valid += ok
    assert agree == n
    assert 0.2 * n < valid < 0.9 * n


def test_transmission_angle_is_bounded_by_the_single_tooth_best():
    """At the worst WG angle the best driving tooth cannot beat the best ring transmission angle any
    tooth reaches over its lift (design_summary, tooth 0 stands for all), and the grid is converged:
    doubling the samples moves the figure by less than the 0.05 deg the module states."""
    from swingdrive.kinematics import design_summary

    for d in (Design(), Design(motion_law="cycloidal"), Design(swing_coefficient=0.12)):
        g = rules.min_transmission_angle(d)
        assert 0 < g <= design_summary(d)["ring_max_transmission_angle_deg"] + 1e-9
        g2 = rules.min_transmission_angle(d, rules.mesh_period_state(d, 2 * rules.TRANSMISSION_SAMPLES))
        assert abs(g2 - g) < 0.05


def test_coverage_of_the_paper_drive():
    """10 movable teeth, each half its cycle in lift: 4 or 5 in lift (and in return) at any WG angle,
    the dwell teeth excepted."""
    fwd, rev = rules.coverage(Design())
    assert (fwd, rev) == (4, 4)


# --- search --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_front():
    req = paper_requirement()
    return req, optimize(req, KIN, generations=4, population=12, seed=5)


def test_front_validates_reevaluates_and_is_non_dominated(small_front, tmp_path):
    from swingdrive.explore.output import write_front

    req, res = small_front
    paths = write_front(res, req, tmp_path, plot=False)
    assert len(paths["configs"]) == len(res.designs) >= 1
    for path, ev in zip(paths["configs"], res.designs):
        cfg = load_config(path)  # validates [design] and every other section
        again = evaluate_design(cfg.design, ev.params["face_width"], req, KIN)
        assert again.feasible
        assert again.objectives == ev.objectives  # deterministic and exact: floats round-trip through TOML
    F = np.array([_signed(ev, KIN) for ev in res.designs])
    assert len(non_dominated(F)) == len(F)


def test_outer_diameter_through_swingdrive_design(small_front, tmp_path, capsys):
    from swingdrive.explore.output import write_front

    req, res = small_front
    paths = write_front(res, req, tmp_path, plot=False)
    code, out, _ = run(capsys, "design", paths["configs"][0], "--json")
    assert code == 0
    summary = json.loads(out)
    od = 2 * (summary["ring_profile_radius_max_mm"] + req.ring_wall)
    assert res.designs[0].objectives["outer_diameter"] == pytest.approx(od, rel=1e-12)
    margin = min(summary["ring_undercut_margin_mm"], summary["wg_undercut_margin_mm"])
    assert res.designs[0].objectives["undercut_margin"] == pytest.approx(margin, rel=1e-12)


def test_front_contains_a_design_as_good_as_the_paper_drive(small_front):
    req, res = small_front
    assert res.paper.feasible and res.info["reference_seeded"]
    paper = _signed(res.paper, KIN)
    assert any(np.all(_signed(ev, KIN) <= paper) for ev in res.designs)


def test_same_seed_same_front(small_front):
    req, res = small_front
    again = optimize(req, KIN, generations=4, population=12, seed=5)
    assert [ev.params for ev in again.designs] == [ev.params for ev in res.designs]
    assert [ev.objectives for ev in again.designs] == [ev.objectives for ev in res.designs]


def test_infeasible_requirement_names_the_binding_constraint():
    req = requirement_from_dict({"requirement": {"max_outer_diameter": 40.0}})
    with pytest.raises(InfeasibleRequirement, match=r"binding constraints.*outer diameter <= max_outer_diameter = 40 mm"):
        optimize(req, KIN, generations=2, population=8, seed=1)


def test_te_objective_is_deterministic_and_matches_the_monte_carlo():
    """te_p99 is the 99th percentile of the seeded Monte Carlo of `swingdrive tolerance` (same assemblies)."""
    from swingdrive.analysis.tolerance import monte_carlo

    req = requirement_from_dict({"requirement": {"te_samples": 512}})
    a = evaluate(req.reference, req, ("outer_diameter", "te_p99")).objectives["te_p99"]
    mc = monte_carlo(Design(), None, samples=512, seed=req.seed)
    assert a == pytest.approx(np.quantile(mc.metric("peak_to_peak"), 0.99) * 180 / math.pi * 3600, rel=1e-12)


# --- CLI -----------------------------------------------------------------------------------------

def test_cli_optimize_json_shape_files_and_no_overwrite(tmp_path, capsys):
    out = tmp_path / "front"
    argv = ["optimize", "--objectives", "outer_diameter,min_transmission_angle", "--generations", 3,
            "--population", 10, "--seed", 2, "--out", out, "--json", "--quiet"]
    code, text, err = run(capsys, *argv)
    assert code == 0, err
    doc = json.loads(text)
    assert doc["senses"] == {"outer_diameter": "min", "min_transmission_angle": "max"}
    assert set(doc["paper"]["objectives"]) == set(doc["senses"])
    for d in doc["designs"]:
        assert set(d) >= {"config", "objectives", "margins"} and set(d["objectives"]) == set(doc["senses"])
        assert all(v >= 0 for v in d["margins"].values())
        assert load_config(d["config"]).design.ring_teeth / load_config(d["config"]).design.waves == 6
    assert (out / "front.csv").read_text().count("\n") == len(doc["designs"]) + 1
    assert (out / "pareto.png").stat().st_size > 10_000
    before = (out / "design_001.toml").read_bytes()
    code, _, err = run(capsys, *argv)
    assert code == 2 and "would overwrite" in err and "--overwrite" in err and err.count("\n") == 1
    assert (out / "design_001.toml").read_bytes() == before
    code, _, err = run(capsys, *argv, "--overwrite")
    assert code == 0, err
    if len(doc["designs"]) > 1:  # a smaller front over an earlier one: the leftover files are named, not deleted
        code, _, err = run(capsys, *argv, "--overwrite", "--max-designs", 1)
        assert code == 0 and "of an earlier run remain (design_002.toml" in err
        assert (out / "design_002.toml").exists()


def test_cli_optimize_infeasible_exit_2(tmp_path, capsys):
    req = tmp_path / "req.toml"
    req.write_text("[requirement]\nmax_outer_diameter = 40.0\n")
    code, out, err = run(capsys, "optimize", req, "--objectives", "outer_diameter,undercut_margin",
                         "--generations", 2, "--population", 8, "--out", tmp_path / "o", "--quiet")
    assert code == 2 and out == ""
    assert err.startswith("swingdrive: error: no feasible design") and "max_outer_diameter = 40 mm" in err
    assert err.count("\n") == 1


@pytest.mark.parametrize("argv, match", [
    (["--objectives", "outer_diameter,foo"], "unknown objective 'foo'"),
    (["--objectives", "outer_diameter"], "at least 2 objectives"),
    (["--generations", "0"], "--generations"),
])
def test_cli_optimize_bad_options(tmp_path, capsys, argv, match):
    try:
        code, _, err = run(capsys, "optimize", *argv, "--out", tmp_path / "o")
    except SystemExit as exc:  # argparse rejects the option itself
        code, err = exc.code, capsys.readouterr().err
    assert code == 2 and match in err and err.count("\n") == 1


def test_cli_sweep_1d_boundary_at_undercut_limit(tmp_path, capsys):
    from swingdrive.geometry import undercut_limit

    plot = tmp_path / "s.png"
    code, text, err = run(capsys, "sweep", "--param", "swing_coefficient=0.1:0.3:41", "--metric",
                          "outer_diameter,undercut_margin", "--plot", plot, "--json", "--quiet")
    assert code == 0, err
    doc = json.loads(text)
    a = np.array(doc["params"][0]["values"])
    valid = np.array(doc["valid"])
    limit = undercut_limit(Design(), "ring")
    assert np.all(valid == (a < limit))  # the grid steps 0.005 rad; the limit is not on a grid point
    assert (~valid).any() and valid.any() and plot.stat().st_size > 10_000
    m = np.array(doc["metrics"]["undercut_margin"]["values"], float)
    assert np.all(np.diff(m) < 0)  # a larger swing sharpens the ring tooth: the margin falls monotonically


def test_cli_sweep_2d_heat_map(tmp_path, capsys):
    plot = tmp_path / "map.png"
    code, text, err = run(capsys, "sweep", "--param", "swing_coefficient=0.1:0.3:9", "--param",
                          "roller_radius=4:8:5", "--metric", "min_transmission_angle", "--plot", plot, "--json",
                          "--quiet")
    assert code == 0, err
    doc = json.loads(text)
    assert np.array(doc["valid"]).shape == (9, 5)
    assert plot.stat().st_size > 10_000


@pytest.mark.parametrize("param, match", [
    ("swing=0.1:0.2:3", "unknown parameter 'swing'"),
    ("swing_coefficient=0.2:0.1:3", "LO < HI"),
    ("swing_coefficient=0.1:0.2", "must be NAME=LO:HI:N"),
])
def test_cli_sweep_bad_param(capsys, param, match):
    code, _, err = run(capsys, "sweep", "--param", param)
    assert code == 2 and match in err and err.count("\n") == 1


def test_loaded_objectives_front():
    req = paper_requirement()
    names = ("outer_diameter", "torque_capacity", "lost_motion_p99")
    res = optimize(req, names, generations=2, population=8, seed=1)
    paper = _signed(res.paper, names)
    assert res.paper.feasible
    assert any(np.all(_signed(ev, names) <= paper) for ev in res.designs)
    for ev in res.designs[:2]:
        again = evaluate(ev.params, req, names)
        assert again.objectives == ev.objectives


def test_stacked_lost_motion_equals_the_datasheet_per_assembly():
    """The one-solve lost-motion sample is, assembly by assembly, swingdrive.load.datasheet's lost motion
    (linear per-tooth model): the stacking is exact, so only round-off may differ (1e-12 arcmin on ~1 arcmin)."""
    from dataclasses import replace

    from swingdrive.explore import loaded

    req = replace(paper_requirement(), lost_motion_samples=6)
    for d in (Design(), Design(motion_law="cycloidal", swing_coefficient=0.15)):
        fast = loaded.lost_motion_sample(d, req)
        slow = loaded.lost_motion_sample_datasheet(d, req)
        assert np.max(np.abs(fast - slow)) < 1e-12
        assert np.all(fast > 0)  # the elastic part alone is positive


def test_dask_scheduler_gives_the_same_front(small_front):
    """Evaluations on a Dask LocalCluster: the same front as in-process for the same seed."""
    import distributed
    req, res = small_front
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            again = optimize(req, KIN, generations=4, population=12, seed=5, scheduler=client)
    assert [ev.params for ev in again.designs] == [ev.params for ev in res.designs]
    assert [ev.objectives for ev in again.designs] == [ev.objectives for ev in res.designs]


def test_a_requirement_the_paper_drive_cannot_meet(capsys, tmp_path):
    """Ratio 8: the paper's drive (ratio 6) is outside the space; it is not seeded, is reported
    infeasible through its tooth counts, and every front design has ratio 8."""
    req = requirement_from_dict({"requirement": {"ratio": 8.0}})
    res = optimize(req, KIN, generations=3, population=10, seed=1)
    assert not res.info["reference_seeded"] and not res.paper.feasible and res.paper.margins["ratio"] < 0
    assert all(ev.params["ring_teeth"] == 8 * ev.params["waves"] for ev in res.designs)


def test_sweep_uses_the_config_load_table(tmp_path, capsys):
    """A sweep of a config with [load] face_width = 14 mm reports the library's torque capacity of that
    loaded drive at each grid point (same model, same positions: equal to round-off)."""
    from swingdrive.config import load_spec_from_table
    from swingdrive.load import torque_capacity

    cfg = tmp_path / "c.toml"
    cfg.write_text("[design]\nswing_coefficient = 0.15\n[load]\nface_width = 14.0\nallowable_pressure = 1400.0\n")
    code, text, err = run(capsys, "sweep", cfg, "--param", "rod_length=11:13:3", "--metric", "torque_capacity",
                          "--json", "--quiet")
    assert code == 0, err
    doc = json.loads(text)
    spec = load_spec_from_table({"face_width": 14.0, "allowable_pressure": 1400.0, "rated_torque": 20.0})
    for l, cap in zip(doc["params"][0]["values"], doc["metrics"]["torque_capacity"]["values"]):
        assert cap == pytest.approx(torque_capacity(Design(swing_coefficient=0.15, rod_length=l), spec), rel=1e-9)


def test_infeasibility_message_when_constraints_conflict():
    """Each limit met by one design, never both: the message names what the closest design breaks."""
    from swingdrive.explore.objectives import Evaluation
    from swingdrive.explore.search import infeasibility_message

    req = paper_requirement()
    small = Evaluation({}, margins={"outer_diameter": 5.0, "transmission_angle": -3.0})
    steep = Evaluation({}, margins={"outer_diameter": -0.5, "transmission_angle": 2.0})
    msg = infeasibility_message([small, steep], req)
    assert "never all together" in msg
    # the closest design is `steep` (violation 0.5 mm / 10 mm scale < 3 deg / 5 deg scale): 140.5 mm
    assert "outer diameter <= max_outer_diameter = 140 mm (that design: 140.5 mm)" in msg
    assert "transmission angle" not in msg


def test_lost_motion_sample_equals_the_loaded_tolerance_monte_carlo():
    """Two implementations of the same figure: the objective's stacked solve and issue 9's loaded Monte
    Carlo (analysis.load_tolerance) on the same assemblies and the 36 datasheet positions agree to round-off."""
    from dataclasses import replace

    from swingdrive.analysis import load_tolerance as la
    from swingdrive.config import tolerances_from_table
    from swingdrive.explore import loaded

    req = replace(paper_requirement(), lost_motion_samples=16)
    d = Design(swing_coefficient=0.16)
    spec = loaded.load_spec(req, 10.0)
    mc = la.load_monte_carlo(d, tolerances_from_table(None, d), samples=16, seed=req.seed, load=spec, positions=36)
    assert np.max(np.abs(loaded.lost_motion_sample(d, req, spec) - mc.lost_motion_arcmin)) < 1e-12


@pytest.mark.parametrize("content, message", [
    (b"# " + b"a" * (11 * 2**20), r"requirement='.*': \d+ bytes, larger than the 10 MiB a requirement may have"),
    (b"\xff\xfe[requirement]", r"requirement='.*': not a TOML text file \(it is not UTF-8 text"),
    (b"[requirement\n", r"requirement='.*': not valid TOML"),
    (b"a = " + b"[" * 40 + b"]" * 40, r"requirement='.*': arrays or tables nested 40 deep"),
])
def test_a_requirement_file_goes_through_the_checks_of_a_config_file(tmp_path, content, message):
    # the same reader as a config (config.core.read_toml_file): a data file given by mistake, binary
    # data or a hostile nesting is one line naming the file, never a traceback or a 10 MiB parse
    from swingdrive.explore.requirement import load_requirement

    path = tmp_path / "req.toml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message):
        load_requirement(path)
    with pytest.raises(ConfigError, match=r"requirement='.*': is a directory, expected a TOML file"):
        load_requirement(tmp_path)
