"""The whole loop over a real server: SQLite file, LocalCluster with 2 worker processes, stand-in robot."""

from __future__ import annotations

import time

import httpx
import numpy as np
import pytest
from dogbo.client import ApiError
from dogbo.robot.stand_in import run_one
from dogbo_sim.grid_chunk import run_grid_chunk
from dogbo_sim.landscape import sobol_points
from openapi_spec_validator import validate


def test_openapi_document_is_valid(server):
    doc = httpx.get(f"{server.url}/openapi.json").json()
    validate(doc)
    assert "/api/v1/trials/{trial_id}/approve" in doc["paths"]
    assert "/api/v1/trials/{trial_id}/result/log" in doc["paths"]


def test_grid_values_match_the_simulator(server, ready_study):
    with server.client() as api:
        grid = api.grid(ready_study["grid_id"])
        assert grid.progress.points_done == 96 and grid.progress.chunks_done == 4
        pts = api.grid_points(grid.id, indices=[0, 50, 95])
    expected = run_grid_chunk("raibert5d", sobol_points("raibert5d", 96, 0)[[0, 50, 95]], "0.5", 2.0)
    assert np.allclose(pts.phi, expected["phi"])
    assert pts.fell == [bool(v) for v in expected["fell"]]


def test_propose_preview_approve_run_score(server):
    with server.client() as api:
        study = api.create_study({"name": "loop", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
                                  "grid": {"space": "raibert5d", "size": 48, "seconds": 2.0},
                                  "robot": {"kind": "stand-in", "perturbed_seed": 2}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        study_id = study.id
        (trial,) = api.propose(study_id)
        assert trial.status == "proposed" and trial.origin == "grid" and trial.grid_index is not None
        assert "phi_sim" in trial.proposal
        study = api.study(study_id)
        assert all(lo <= v <= hi for v, lo, hi in zip(trial.params, study.safe_lower, study.safe_upper, strict=True))
        trial = api.wait_for_preview(trial.id)
        assert trial.preview_status == "done"
        assert trial.preview["steps"] >= 1 and "phi" in trial.preview
        preview = api.preview(trial.id)
        assert len(preview["trajectory"]["frames"]) > 10
        approved = api.approve(trial.id, trial.version)
        assert approved.status == "approved" and approved.approved_by == "operator (scripts)"
        ran = run_one(api, study_id)
        assert ran == trial.id
        done = api.trial(trial.id)
        assert done.status == "completed" and done.result_source == "log"
        assert done.cost is not None and done.phi_hw is not None
        if done.fell:
            assert done.cost == 100 - done.x_fall
        # The robot's per-step speeds come from its log, scored by the simulator's own code.
        assert done.step_speeds
        actions = [a["action"] for a in api.audit("trial", trial.id)]
        assert actions[::-1][:4] == ["propose", "approve", "start", "complete"]
        # After the result, the next trial is proposed automatically: at once after a fall; after a cold study's
        # first walker, once the simulator's search around it is done.
        if not done.fell:
            (searched,) = api.wait_for_searches(study_id, timeout=300)
            assert searched.id == trial.id and searched.proposal["neighbourhood"]["status"] == "done"
        deadline = time.monotonic() + 60
        while (proposed := api.trials(study_id, status="proposed")).total == 0 and time.monotonic() < deadline:
            time.sleep(0.3)
        assert proposed.total == 1
        assert api.study(study_id).trial_counts == {"completed": 1, "proposed": 1}


def test_a_study_that_starts_from_the_defaults(server):
    """The defaults are trial #1: previewed (with their own grid row), run and scored before any proposal,
    and the optimizer's first observation. The robot's phi on the grid's window is the simulator's phi of
    its log cut to that window."""
    from dogbo.trials.robot_logs import parse_robot_log
    from dogbo_sim.contract import JobSpec, evaluate, window_phi
    from dogbo_sim.gait import segment
    from dogbo_sim.profiles import SpeedProfile

    defaults = [0.16, 0.3, 0.1, -1000.0, -150.0]
    with server.client() as api:
        study = api.create_study({"name": "from the defaults", "space": "raibert5d", "profile": "0.4x10",
                                  "seconds": 6, "grid": {"space": "raibert5d", "size": 48, "seconds": 2.0},
                                  "baselines": ["default"], "neighbourhood": 0,
                                  "robot": {"kind": "stand-in", "perturbed_seed": 2}})
        (base,) = api.trials(study.id).items
        assert (base.number, base.origin, base.status, base.params) == (1, "baseline", "proposed", defaults)
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        with pytest.raises(ApiError) as err:
            api.propose(study.id)
        assert err.value.status == 409 and "baseline trial #1 is proposed" in str(err.value)
        base = api.wait_for_preview(base.id)
        own = evaluate(JobSpec(space="raibert5d", params="default", profile="0.5", seconds=2.0))
        assert base.grid_row["phi"] == pytest.approx(own.dog.phi) and base.grid_row["steps"] == len(own.record.steps)
        assert base.proposal["phi_sim"] == base.grid_row["phi"]
        api.approve(base.id, base.version)
        assert run_one(api, study.id) == base.id
        done = api.trial(base.id)
        assert done.status == "completed" and done.cost is not None
        # phi_hw on the grid window: the stored log, cut to the grid's 2 s and scored as a 2 s run.
        stored = server.data_dir / "robot_logs" / f"trial_{done.id}_v{done.version - 1}.csv"
        log = parse_robot_log(stored.read_bytes())
        spec = JobSpec(space="raibert5d", params=defaults, profile="0.4x10", seconds=6)
        record = segment(log, SpeedProfile.parse("0.4x10"), 6.0)
        assert done.phi_hw_comparable == pytest.approx(window_phi(log, spec, 2.0, record))
        assert done.phi_hw_comparable != pytest.approx(done.phi_hw)
        (nxt,) = api.trials(study.id, status="proposed").items
        assert nxt.number == 2 and nxt.origin == "bo"
        assert nxt.proposal["observations"] == 1 and nxt.proposal["best_cost"] == pytest.approx(done.cost)


def test_the_simulators_search_around_a_known_controller(server):
    """A baseline starts a neighbourhood search on the worker pool; no proposal is made until it is done;
    then the next trial is the neighbour the model expects to gain most on the robot (its simulation plus
    the robot's offset at the baseline), off the grid with its own grid row."""
    from dogbo.proposers.base import GridTable, Observation
    from dogbo.proposers.neighbourhood import Neighbourhood, local_proposal

    # A mediocre known controller (foot placement gain k too high), so that its neighbours can do better.
    known = [0.3, 0.3, 0.1, -1000.0, -150.0]
    with server.client() as api:
        study = api.create_study({"name": "search around k 0.3", "space": "raibert5d", "profile": "0.4x10",
                                  "seconds": 6, "grid": {"space": "raibert5d", "size": 48, "seconds": 2.0},
                                  "baselines": [known], "neighbourhood": 10, "cost_kind": "simulation",
                                  "robot": {"kind": "stand-in", "perturbed_seed": 3}})
        (base,) = api.trials(study.id).items
        assert base.proposal["neighbourhood"] == {"status": "pending", "simulations": 10}
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        api.approve(base.id, api.wait_for_preview(base.id).version)
        assert run_one(api, study.id) == base.id
        (searched,) = api.wait_for_searches(study.id, timeout=300)
        summary = searched.proposal["neighbourhood"]
        assert summary["status"] == "done" and summary["simulations"] == 10
        rows = __import__("json").loads((server.data_dir / "neighbourhoods" / f"trial_{base.id}.json").read_text())
        assert len(rows) == 10 and rows[0]["params"] == known
        assert summary["centre_sim_cost"] == rows[0]["sim_cost"]
        # The next trial, proposed automatically once both the score and the search were in.
        deadline = time.monotonic() + 60
        while not api.trials(study.id, status="proposed").items:
            assert time.monotonic() < deadline, "no automatic proposal after the search"
            time.sleep(0.3)
        (nxt,) = api.trials(study.id, status="proposed").items
        done = api.trial(base.id)
        s = api.study(study.id)
        box = GridTable(points=np.zeros((1, 5)), phi=np.zeros(1), metrics=np.zeros((1, 4)),
                        lower=np.array(s.safe_lower), upper=np.array(s.safe_upper))
        expected = local_proposal(box, Neighbourhood.from_rows(rows, [known]),
                                  [Observation(None, known, done.cost, done.phi_hw_comparable)])
        assert expected is not None, "the search found no neighbour worth a trial (the test needs one)"
        assert nxt.origin == "neighbourhood" and nxt.grid_index is None and nxt.params == expected.params
        row = next(r for r in rows if r["params"] == nxt.params)
        assert nxt.grid_row == row["grid_row"] and nxt.proposal["sim_cost"] == row["sim_cost"]
        assert row["sim_cost"] < rows[0]["sim_cost"]


def test_a_cold_study_searches_around_its_first_walker_before_its_next_proposal(server):
    """No baseline: the trials are jumps on the grid until one walks on the robot; then the simulator searches around
    that one (a proposal asked for meanwhile is a 409 that says so), and its neighbours join the proposals."""
    with server.client() as api:
        study = api.create_study({"name": "cold, search around the first walker", "space": "raibert5d",
                                  "profile": "0.4x10", "seconds": 6, "neighbourhood": 10, "cost_kind": "simulation",
                                  "grid": {"space": "raibert5d", "size": 48, "seconds": 2.0},
                                  "robot": {"kind": "stand-in", "perturbed_seed": 3}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        for _ in range(6):  # until a trial walks on the robot
            assert not [t for t in api.trials(study.id).items if "neighbourhood" in t.proposal]
            (t,) = api.trials(study.id, status="proposed").items or api.propose(study.id)
            api.approve(t.id, api.wait_for_preview(t.id).version)
            assert run_one(api, study.id) == t.id
            walker = api.trial(t.id)
            if not walker.fell:
                break
        assert walker.fell is False, "no walker in 6 trials (the test needs one)"
        assert walker.proposal["neighbourhood"]["simulations"] == 10
        assert not api.trials(study.id, status="proposed").items  # the proposal waits for the search
        if walker.proposal["neighbourhood"]["status"] == "pending":
            with pytest.raises(ApiError) as err:
                api.propose(study.id)
            assert err.value.status == 409 and f"searching around {walker.origin} trial #{walker.number}" in str(
                err.value)
        (searched,) = api.wait_for_searches(study.id, timeout=300)
        assert searched.id == walker.id and searched.proposal["neighbourhood"]["status"] == "done"
        rows = __import__("json").loads((server.data_dir / "neighbourhoods" / f"trial_{walker.id}.json").read_text())
        assert len(rows) == 10 and rows[0]["params"] == walker.params
        deadline = time.monotonic() + 60
        while not api.trials(study.id, status="proposed").items:
            assert time.monotonic() < deadline, "no automatic proposal after the search"
            time.sleep(0.3)
        audit = api.audit("trial", walker.id)
        assert any(a["action"] == "neighbourhood search" and a["actor"] == "server" for a in audit)
        # One search a study: the next walker starts none.
        (nxt,) = api.trials(study.id, status="proposed").items
        api.approve(nxt.id, api.wait_for_preview(nxt.id).version)
        run_one(api, study.id)
        assert len([t for t in api.trials(study.id).items if "neighbourhood" in t.proposal]) == 1


def test_a_rejected_baseline_neither_blocks_nor_lends_its_neighbours(server):
    with server.client() as api:
        study = api.create_study({"name": "rejected baseline", "space": "raibert5d", "profile": "0.4x10",
                                  "seconds": 6, "grid": {"space": "raibert5d", "size": 24, "seconds": 1.0},
                                  "baselines": ["default"], "neighbourhood": 40,
                                  "robot": {"kind": "stand-in", "perturbed_seed": 4}})
        (base,) = api.trials(study.id).items
        assert base.proposal["neighbourhood"]["status"] == "pending"
        api.reject(base.id, base.version, "not on this robot")
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        (trial,) = api.propose(study.id)  # no 409: the search of a rejected baseline is not waited for
        assert trial.origin == "grid" and trial.grid_index is not None


def test_bad_baselines_are_refused_with_what_to_fix(server):
    with server.client() as api:
        for baselines, message in (([[0.1, 0.3]], "takes 5 parameters"),
                                   ([[0.16, 0.3, 0.1, -1000.0, 10.0]], "outside its bounds [-200.0, -50.0]"),
                                   (["default"], "outside the safe box")):
            body = {"name": f"bad baselines {message}", "space": "raibert5d", "baselines": baselines,
                    "safe_upper": [0.1, 0.7, 0.1, -200, -50]}
            with pytest.raises(ApiError) as err:
                api.create_study(body)
            assert err.value.status == 422 and message in str(err.value)
        assert not [s for s in api.studies() if s.name.startswith("bad baselines")]


def test_batch_proposals_never_repeat_a_point(server, ready_study):
    study_id = ready_study["study_id"]
    with server.client() as api:
        batch = api.propose(study_id, count=5)
        seen = [t.grid_index for t in api.trials(study_id, limit=1000).items if t.grid_index is not None]
        assert len(batch) == 5
        assert len(seen) == len(set(seen))
        rejected = api.reject(batch[0].id, batch[0].version, "too aggressive")
        assert rejected.status == "rejected"
        more = api.propose(study_id, count=5)
        assert batch[0].grid_index not in [t.grid_index for t in more]


def test_proposals_stay_in_the_safe_box(server):
    lower, upper = [0.2, 0.2, 0.0, -1000, -200], [0.8, 0.5, 0.1, -200, -50]
    with server.client() as api:
        study = api.create_study({"name": "narrow safe box", "space": "raibert5d", "safe_lower": lower,
                                  "safe_upper": upper, "grid": {"space": "raibert5d", "size": 400, "seconds": 0.5}})
        api.wait_for_grid(study.grid_id, timeout=300)
        trials = api.propose(study.id, count=10)
    for t in trials:
        assert all(lo <= v <= hi for v, lo, hi in zip(t.params, lower, upper, strict=True)), t.params


def test_five_bo_trials_through_the_api(server):
    """DoG-BO as a lab script drives it: two random trials, then five proposed by the adjusted DoG kernel
    (the stand-in robot's logs give it robot scores), each approved, run, scored and its record kept."""
    with server.client() as api:
        study = api.create_study({"name": "bo loop", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
                                  "kernel": "dog_adjusted", "initial_random": 2, "trial_budget": 7, "seed": 3,
                                  "grid": {"space": "raibert5d", "size": 256, "seconds": 2.0}, "neighbourhood": 0,
                                  "robot": {"kind": "stand-in", "perturbed_seed": 4}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        api.propose(study.id)
        for _ in range(7):
            (trial,) = api.trials(study.id, status="proposed").items
            api.approve(trial.id, trial.version)
            assert run_one(api, study.id) == trial.id  # completing it proposes the next (until the budget)
        trials = sorted(api.trials(study.id, limit=100).items, key=lambda t: t.number)
        grid = api.grid_points(study.grid_id, indices=[t.grid_index for t in trials])
    assert [t.status for t in trials] == ["completed"] * 7
    assert [t.origin for t in trials] == ["random"] * 2 + ["bo"] * 5
    assert len({t.grid_index for t in trials}) == 7
    for n, (t, phi) in enumerate(zip(trials, grid.phi, strict=True)):
        assert t.cost is not None and t.phi_hw is not None
        assert t.proposal["kernel"] == "dog_adjusted" and t.proposal["phi_sim"] == pytest.approx(phi)
        if t.origin == "bo":
            # What the proposer saw: every earlier trial scored, with the robot's scores in the mismatch map.
            assert t.proposal["observations"] == n and t.proposal["mismatch_points"] == n
            assert {"value", "mean", "std", "hypers", "g_star", "feature"} <= set(t.proposal)


def test_export_and_revision(server, ready_study):
    study_id = ready_study["study_id"]
    headers = {"Authorization": f"Bearer {server.token}"}
    with server.client() as api:
        before = httpx.get(f"{server.url}/api/v1/studies/{study_id}/revision", headers=headers).json()["revision"]
        (trial,) = api.propose(study_id)
        after = httpx.get(f"{server.url}/api/v1/studies/{study_id}/revision", headers=headers).json()["revision"]
        assert after != before  # browsers polling the revision reload
        api.wait_for_preview(trial.id)  # the preview finishing is a change of this study too
        after = httpx.get(f"{server.url}/api/v1/studies/{study_id}/revision", headers=headers).json()["revision"]
        api.create_study({"name": "unrelated", "space": "raibert5d"})  # another study's change
        still = httpx.get(f"{server.url}/api/v1/studies/{study_id}/revision", headers=headers).json()["revision"]
        assert still == after
        total = api.trials(study_id, limit=1000).total
    csv_text = httpx.get(f"{server.url}/api/v1/studies/{study_id}/export?format=csv", headers=headers).text
    lines = csv_text.strip().splitlines()
    assert lines[0].startswith("number,status,origin,grid_index,k,T,C,K_pt,K_dt,cost,")
    assert len(lines) == 1 + total
    row = next(r for r in lines[1:] if r.startswith(f"{trial.number},"))
    assert float(row.split(",")[4]) == trial.params[0]
    data = httpx.get(f"{server.url}/api/v1/studies/{study_id}/export?format=json", headers=headers).json()
    assert len(data) == total and {t["number"] for t in data} >= {trial.number}
    bad = httpx.get(f"{server.url}/api/v1/studies/{study_id}/export?format=xls", headers=headers)
    assert bad.status_code == 422 and "format" in bad.json()["error"]


def test_a_result_stands_when_no_next_proposal_can_be_made(server):
    """Every grid point taken: scoring the last trial cannot propose another, and must not lose the result."""
    with server.client() as api:
        study = api.create_study({"name": "grid used up", "space": "raibert5d", "profile": "0.4x10", "seconds": 6,
                                  "grid": {"space": "raibert5d", "size": 4, "seconds": 0.5}})
        api.wait_for_grid(study.grid_id, timeout=300)
        trials = api.propose(study.id, count=4)
        for t in trials[2:]:
            api.reject(t.id, t.version, "not today")
        t = api.start(trials[1].id, api.approve(trials[1].id, trials[1].version).version)
        aborted = api.abort(t.id, t.version, reason="caught it", outcome="fall", x_fall=0.5)
        assert aborted.status == "aborted" and aborted.cost == 99.5
        t = api.start(trials[0].id, api.approve(trials[0].id, trials[0].version).version)
        done = api.post_result(t.id, t.version, fell=True, x_fall=1.5)
        assert done.status == "completed" and done.cost == 100 - 1.5
        assert api.trial(trials[0].id).status == "completed"
        study = api.study(study.id)
        assert study.best_cost == 98.5 and study.trial_counts == {"completed": 1, "aborted": 1, "rejected": 2}
        failed = [a for a in api.audit("study", study.id) if a["action"] == "auto-propose failed"]
    assert len(failed) == 1 and "grid points remain" in failed[0]["after"]["error"]


def test_the_demo_of_dogbo_serve(tmp_path):
    """What `make serve` shows: the demo study on the stand-in robot, its first proposal waiting once the
    grid is built; approving it is all the operator does, the stand-in runs it and the next is proposed."""
    from dogbo.service.demo import DEMO_STUDY
    from dogbo.testing import start_server

    srv = start_server(tmp_path / "data", workers=2, chunk_size=16, demo=True,
                       extra_env={"DOGBO_DEMO_GRID_SIZE": "32"})
    try:
        with srv.client() as api:
            for _ in range(600):
                studies = [s for s in api.studies() if s.name == DEMO_STUDY]
                if studies and api.trials(studies[0].id, status="proposed").total:
                    break
                time.sleep(0.2)
            study = studies[0]
            assert study.kernel == "dog_cost" and study.robot["kind"] == "stand-in"
            (first,) = api.trials(study.id, status="proposed").items
            api.approve(first.id, first.version)
            for _ in range(600):
                if api.trial(first.id).status == "completed":
                    break
                time.sleep(0.2)
            assert api.trial(first.id).status == "completed"
            if not api.trial(first.id).fell:  # the demo's first walker: the simulator searches around it first
                api.wait_for_searches(study.id, timeout=600)
            for _ in range(600):
                if api.trials(study.id, status="proposed").total:
                    break
                time.sleep(0.2)
            assert api.trials(study.id, status="proposed").total == 1
    finally:
        srv.stop()
