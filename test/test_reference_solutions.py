"""The reference solutions earn full marks: qualify 1 and 2, lite and advanced.

- fast: the sweep harness (bench/reference_sweep.py: sim core -> filter chains -> scenario
  runner, no ROS) on a couple of generated tracks per challenge;
- slow (``-m slow``): the real ROS stack (``rob1a run``, in-process) on every shipped
  track, each with its own sim seed, and the harness reproducing those runs.
"""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _load_sweep():
    spec = importlib.util.spec_from_file_location("reference_sweep", REPO / "bench" / "reference_sweep.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("reference_sweep", module)
    spec.loader.exec_module(module)
    return module


sweep = _load_sweep()

SHIPPED = [(challenge.name, scene) for challenge in sweep.CHALLENGES.values() for scene in challenge.shipped]


@pytest.mark.parametrize("challenge", list(sweep.CHALLENGES))
def test_reference_scenario_gets_full_marks_on_generated_tracks(challenge):
    records = sweep.sweep(challenge, seeds=(100, 101), shipped_seeds=())
    assert len(records) == 2
    for r in records:
        assert r.result == "succeeded", f"{r.track} seed {r.seed}: {r.reason}"
        assert r.full_marks and r.score == pytest.approx(r.points), \
            f"{r.track} seed {r.seed}: marks {r.marks} ({r.reason})"
        assert r.collisions == 0
        assert r.longest_still_s < 5.0


def test_sweep_settings_follow_the_run_descriptions():
    from rob1a_filters.node import PARAMETERS

    DEFAULTS = {spec.name: spec.default for spec in PARAMETERS}

    assert sweep.FILTER_DEFAULTS == {k: DEFAULTS[k] for k in sweep.FILTER_DEFAULTS}
    lab = sweep.stack_settings("lab")
    assert (lab.sonar_chain, lab.heading_chain, lab.sonar_reset_gap) == (("median:3", "iir:0.6"), ("iir:0.6",), 1)
    assert lab.filtered_sonars == ("front", "back", "left", "right")
    advanced = sweep.stack_settings("advanced")
    assert advanced.sonar_chain[0].startswith("median:") and advanced.sonar_chain != lab.sonar_chain
    over = sweep.stack_settings("lab", {"filters": {"sonar_chain": ["ma:2"]}, "control": {"period": 0.1}})
    assert over.sonar_chain == ("ma:2",) and over.period == 0.1
    # the run the grader picks for a challenge: config/runs/<challenge>.yaml if there is one, else lab
    for challenge in sweep.CHALLENGES.values():
        expected = challenge.name if (REPO / "src" / "rob1a_config" / "runs" / f"{challenge.name}.yaml").exists() else "lab"
        assert challenge.run == expected


def test_sweep_table_reports_marks_and_the_share_of_full_marks():
    records = sweep.sweep("qualify1", seeds=(100,), shipped_seeds=(2,))
    text = sweep.format_table(records)
    assert "qualify1 " in text and "qualify1_seed100" in text
    assert "full marks: 2/2 (100 %)" in text


@pytest.mark.slow
@pytest.mark.ros
@pytest.mark.parametrize("index, challenge, scene", [(i, c, s) for i, (c, s) in enumerate(SHIPPED)],
                         ids=[s for _, s in SHIPPED])
def test_reference_scenario_gets_full_marks_through_the_ros_stack(tmp_path, index, challenge, scene):
    from rob1a_bringup.cli import main
    from rob1a_interfaces.config import resolve_config
    from rob1a_sim import load_scene

    ref = sweep.CHALLENGES[challenge]
    seed = 11 + index                           # a different battery level and compass bias per track
    out = tmp_path / "run"
    code = main(["run", "--scene", scene, "--scenario", ref.scenario, "--run", ref.run, "--seed", str(seed),
                 "--quiet", "-o", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 0, summary["reason"]
    assert summary["marks_final"]
    assert summary["score"] == pytest.approx(summary["points"]), summary["marks"]
    assert all(m == 1.0 for m in summary["marks"].values())
    assert summary["collisions"] == 0
    # The sweep harness reproduces the run: same end, same time, same marks.
    record = sweep.run_once(load_scene(scene), resolve_config("scenarios", ref.scenario), seed,
                            sweep.stack_settings(ref.run))
    end = summary["bag"]["end"]
    assert math.hypot(end["x"] - record.end_pose[0], end["y"] - record.end_pose[1]) < 1e-5
    assert record.sim_time == pytest.approx(summary["sim_time_s"], abs=1e-6)
    assert record.score == pytest.approx(summary["score"], abs=1e-4)
