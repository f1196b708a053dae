"""A result must be one the robot could have produced (issue 21): forged results refused with a 422 naming the
rule, a forgery that passes the rules flagged and held out of the model and the best cost, the operator's
exclusion and inclusion; genuine results scored as before."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from dogbo.client import ApiError
from dogbo.core.db import Database
from dogbo.studies.models import Study
from dogbo.trials import plausibility, queries
from dogbo.trials.models import Trial
from dogbo.trials.robot_logs import parse_robot_log, write_robot_log
from dogbo_sim.contract import JobSpec, evaluate, score_log
from dogbo_sim.gait import GaitLog
from dogbo_sim.variants import ModelVariant

DEFAULTS = [0.1, 0.3, 0.0, -1000.0, -150.0]  # raibert5d's hand-tuned defaults


def make_study(api, ready_study: dict, name: str, seconds: float = 6, profile: str = "0.4x10") -> int:
    return api.create_study({"name": name, "space": "raibert5d", "profile": profile, "seconds": seconds,
                             "grid_id": ready_study["grid_id"], "neighbourhood": 0, "trial_budget": 100,
                             "robot": {"kind": "stand-in", "perturbed_seed": 7}}).id


def running(api, study_id: int):
    t = api.add_manual_trial(study_id, DEFAULTS)
    return api.start(t.id, api.approve(t.id, t.version).version)


def refusal(call) -> dict:
    with pytest.raises(ApiError) as exc:
        call()
    assert exc.value.status == 422, exc.value
    return exc.value.body


def upload(server, trial, csv: bytes, token: str | None = None) -> httpx.Response:
    return httpx.post(f"{server.url}/api/v1/trials/{trial.id}/result/log", data={"version": str(trial.version)},
                      files={"file": ("log.csv", csv, "text/csv")}, timeout=60,
                      headers={"Authorization": f"Bearer {token or server.token}"})


def in_model(server, study_id: int) -> list[int]:
    """The trial numbers the optimizer learns from (what ``observations`` are built from)."""
    db = Database(f"sqlite:///{server.data_dir / 'dogbo.sqlite'}")
    try:
        with db.session(write=False) as s:
            return [t.number for t in queries.scored_trials(s, s.get(Study, study_id))]
    finally:
        db.dispose()


def runner_token(server) -> str:
    r = httpx.post(f"{server.url}/api/v1/tokens", json={"name": "plausibility robot", "role": "runner"},
                   headers={"Authorization": f"Bearer {server.token}"})
    assert r.status_code in (200, 201), r.text
    return r.json()["token"]


@pytest.fixture(scope="module")
def genuine():
    """The stand-in robot's run of the defaults (the study's robot: perturbed seed 7), as its runner uploads it."""
    spec = JobSpec(space="raibert5d", params=DEFAULTS, profile="0.4x10", seconds=6, keep_log=True,
                   variant=ModelVariant.perturbed(seed=7))
    run = evaluate(spec)
    csv = write_robot_log(run.log)
    log = parse_robot_log(csv)
    record, _, costs = score_log(log, spec)
    assert not record.fell and len(record.steps) == 10
    return {"spec": spec, "csv": csv, "log": log, "record": record, "cost": costs.hardware}


def at_target_speed(log: GaitLog, record) -> GaitLog:
    """The genuine log with com_x rewritten to move at exactly each step's target speed."""
    t = np.asarray(log.t)
    v = np.zeros_like(t)
    for s in record.steps:
        v[(t >= s.start) & (t < s.end)] = s.target_speed
    x = log.com_x[0] + np.concatenate([[0.0], np.cumsum(v[:-1] * np.diff(t))])
    return log.model_copy(update={"com_x": x.tolist()})


# ------------------------------------------------------------------------------------------- refused: 422

def test_a_log_whose_com_x_jumps_9000_m_before_a_fall_is_refused_naming_the_sample(server, ready_study, genuine):
    log = genuine["log"]
    x, z = np.asarray(log.com_x), np.asarray(log.com_z)
    assert len(x) == 3477  # 10 steps in 3.476 s: the profile's end
    x[2000:] += 9000.0  # one sample: 9 km
    z[3000:] = 0.3  # then it falls
    forged = write_robot_log(log.model_copy(update={"com_x": x.tolist(), "com_z": z.tolist()}))
    record, _, costs = score_log(parse_robot_log(forged), genuine["spec"])
    assert record.fell and costs.hardware == pytest.approx(100 - (x[3000] - x[0]), abs=1e-3)
    assert costs.hardware < -8899  # what it scored before
    with server.client() as api:
        t = running(api, make_study(api, ready_study, "plausible: a 9 km jump"))
        r = upload(server, t, forged)
        assert r.status_code == 422, r.text
        body = r.json()
        assert body["rule"] == "body_speed"
        assert body["error"].startswith("rule body_speed: the log's com_x moves +9000 m in 0.001 s from sample 1999 "
                                        "(t = 1.999 s) to sample 2000 (t = 2 s, line 2002): 9e+06 m/s, beyond the "
                                        "robot's top speed 5 m/s"), body
        assert api.trial(t.id).status == "running" and api.trial(t.id).cost is None


def test_a_fall_farther_than_the_robot_goes_in_the_trial_is_refused(server, ready_study):
    with server.client() as api:
        sid = make_study(api, ready_study, "plausible: 30 s falls", seconds=30, profile="0.4x30")
        t = running(api, sid)
        body = refusal(lambda: api.post_result(t.id, t.version, fell=True, x_fall=1000))
        assert body["rule"] == "fall_reach"
        assert body["error"].startswith("rule fall_reach: x_fall = 1000 m is farther than the robot can go in this "
                                        "trial: at most 151 m either way (its top speed 5 m/s for the trial's 30 s, "
                                        "plus 1 m to fall over)"), body
        assert api.trial(t.id).cost is None
        done = api.post_result(t.id, t.version, fell=True, x_fall=1.8)  # a real fall, as before
        assert done.status == "completed" and done.cost == pytest.approx(98.2) and done.flags == []
        assert not done.excluded


def test_an_abort_scored_as_a_fall_beyond_reach_is_refused(server, ready_study):
    with server.client() as api:
        t = running(api, make_study(api, ready_study, "plausible: aborts"))
        body = refusal(lambda: api.abort(t.id, t.version, "caught it", outcome="fall", x_fall=1e300))
        assert body["rule"] == "fall_reach" and body["error"].startswith(
            "rule fall_reach: x_fall = 1e+300 m is farther than the robot can go in this trial: at most 31 m")
        # Backwards too (a summary's fall, here).
        body = refusal(lambda: api.post_result(t.id, t.version, fell=True, x_fall=-40))
        assert body["rule"] == "fall_reach" and body["error"].startswith("rule fall_reach: x_fall = -40 m is farther")
        assert refusal(lambda: api.abort(t.id, t.version, "caught it", outcome="fall", x_fall=-32))["rule"] == \
            "fall_reach"
        assert api.trial(t.id).status == "running"
        done = api.abort(t.id, t.version, "caught it", outcome="fall", x_fall=2.5)
        assert done.status == "aborted" and done.cost == 97.5 and done.flags == [] and not done.excluded


def test_a_walk_summary_must_cover_the_trial_and_be_possible(server, ready_study):
    with server.client() as api:
        t = running(api, make_study(api, ready_study, "plausible: walk summaries"))
        body = refusal(lambda: api.post_result(t.id, t.version, fell=False, step_speeds=[0.4]))
        assert body["rule"] == "covers_trial"
        assert body["error"] == ("rule covers_trial: a walk of 1 step (each at most 2 s: a longer one is a stall) "
                                 "covers 2 s of this trial's 6 s and shows no fall; a run that does not fall must "
                                 "cover at least 90% of the trial or its profile of 10 steps: send the whole run, or "
                                 "fell=true if the robot fell")
        body = refusal(lambda: api.post_result(t.id, t.version, fell=False, step_speeds=[0.4, 7.0, 0.4]))
        assert body["rule"] == "step_speed" and body["error"].startswith(
            "rule step_speed: step_speeds[1] = 7 m/s is faster than the robot's top speed 5 m/s")
        body = refusal(lambda: api.post_result(t.id, t.version, fell=False, step_speeds=[0.4] * 100))
        assert body["rule"] == "step_count" and "100 steps do not fit in this trial's 6 s" in body["error"]
        assert api.trial(t.id).cost is None
        # Three steps cover 6 s (each up to 2 s): accepted with the cost it had before (eq. 1).
        done = api.post_result(t.id, t.version, fell=False, step_speeds=[0.4, 0.35, 0.45])
        assert done.cost == pytest.approx(np.sqrt(0.05 ** 2 + 0.05 ** 2), abs=1e-12)
        assert done.flags == [] and not done.excluded


def test_a_two_step_walk_is_a_fall_by_the_step_rule():
    with pytest.raises(Exception, match="rule walk_steps: a walk of 2 steps: a walk takes at least 3 steps"):
        plausibility.check_summary(False, None, [0.4, 0.41], "0.4x10", 2.0)
    plausibility.check_summary(False, None, [0.4, 0.41], "0.4x2", 2.0)  # the whole profile


# --------------------------------------------------------------------------- flagged, held out, excluded

def test_a_log_at_exactly_the_target_speed_is_flagged_held_out_and_the_operator_decides(server, ready_study,
                                                                                       genuine):
    forged_log = at_target_speed(genuine["log"], genuine["record"])
    forged = write_robot_log(forged_log)
    _, _, forged_costs = score_log(parse_robot_log(forged), genuine["spec"])
    assert forged_costs.hardware < 1e-12  # what it scored before: against the genuine 0.57
    runner = runner_token(server)
    with server.client() as api:
        me = httpx.get(f"{server.url}/api/v1/me", headers={"Authorization": f"Bearer {server.token}"}).json()["name"]
        sid = make_study(api, ready_study, "plausible: a forged log")
        real = running(api, sid)
        r = upload(server, real, genuine["csv"], token=runner)
        assert r.status_code == 200, r.text
        real = api.trial(real.id)
        assert real.cost == pytest.approx(genuine["cost"], rel=1e-12) and real.cost == pytest.approx(0.5709, abs=1e-4)
        assert real.flags == [] and not real.excluded

        fake = running(api, sid)
        r = upload(server, fake, forged, token=runner)
        assert r.status_code == 200, r.text
        fake = api.trial(fake.id)
        assert fake.status == "completed" and fake.cost == pytest.approx(forged_costs.hardware, abs=1e-15)
        rules = [f.rule for f in fake.flags]
        assert rules == ["steady_com_speed", "speed_tracking", "identical_step_speeds"]
        assert fake.flags[1].message.startswith(f"the {len(fake.step_speeds)} steps track the target speed within ")
        assert fake.excluded and fake.exclusion_by is None
        assert fake.exclusion_reason == ("held out: the result is flagged (steady_com_speed, speed_tracking, "
                                         "identical_step_speeds); an operator includes it in the model once the run "
                                         "is checked")
        # Neither the model's observation nor the best cost.
        assert in_model(server, sid) == [real.number]
        assert api.study(sid).best_cost == pytest.approx(real.cost, rel=1e-12)
        # The list (built from the rows) says the same as the trial's own record, byte for byte.
        listed = httpx.get(f"{server.url}/api/v1/studies/{sid}/trials", params={"ids": str(fake.id)},
                           headers={"Authorization": f"Bearer {server.token}"}).json()["items"]
        own = httpx.get(f"{server.url}/api/v1/trials/{fake.id}", headers={"Authorization": f"Bearer {server.token}"})
        assert [i for i in listed if i["id"] == fake.id] == [own.json()]
        # Recorded in the audit log with the result.
        (done,) = [e for e in api.audit("trial", fake.id) if e["action"] == "complete"]
        assert [f["rule"] for f in done["after"]["flags"]] == rules and done["after"]["excluded"] is True

        # A runner may not decide; a stale version is refused; the operator includes it: it counts, and is best.
        r = httpx.post(f"{server.url}/api/v1/trials/{fake.id}/exclusion", headers={"Authorization": f"Bearer {runner}"},
                       json={"version": fake.version, "excluded": False, "reason": "mine"})
        assert r.status_code == 403, r.text
        with pytest.raises(ApiError) as stale:
            api.set_exclusion(fake.id, fake.version - 1, False, "checked")
        assert stale.value.status == 409
        included = api.set_exclusion(fake.id, fake.version, False, "checked the video")
        assert not included.excluded and included.exclusion_by == me and included.version == fake.version + 1
        assert included.exclusion_reason == "checked the video" and [f.rule for f in included.flags] == rules
        assert in_model(server, sid) == [real.number, fake.number]
        assert api.study(sid).best_cost == pytest.approx(fake.cost, abs=1e-15)
        # ... and excludes it again: out of the model, the best cost the genuine one's.
        excluded = api.set_exclusion(fake.id, included.version, True, "a forged log")
        assert excluded.excluded and excluded.exclusion_by == me and excluded.exclusion_reason == "a forged log"
        assert in_model(server, sid) == [real.number]
        assert api.study(sid).best_cost == pytest.approx(real.cost, rel=1e-12)
        actions = [(e["action"], e["after"]["excluded"]) for e in reversed(api.audit("trial", fake.id))
                   if e["action"] in ("include", "exclude")]
        assert actions == [("include", False), ("exclude", True)]
        # A trial without a score has nothing to exclude.
        pending = api.add_manual_trial(sid, DEFAULTS)
        with pytest.raises(ApiError) as unscored:
            api.set_exclusion(pending.id, pending.version, True, "no")
        assert unscored.value.status == 409 and "is proposed without a score" in str(unscored.value)


def test_a_summary_at_exactly_the_target_speed_is_flagged_and_held_out(server, ready_study):
    with server.client() as api:
        sid = make_study(api, ready_study, "plausible: a perfect summary")
        t = running(api, sid)
        done = api.post_result(t.id, t.version, fell=False, step_speeds=[0.4] * 10)
        assert done.cost == 0.0
        assert [f.rule for f in done.flags] == ["speed_tracking", "identical_step_speeds"]
        assert done.excluded and api.study(sid).best_cost is None and in_model(server, sid) == []
        # Corrected with a plausible result: the server's hold is lifted.
        fixed = api.post_result(t.id, done.version, fell=False, step_speeds=[0.31, 0.38, 0.42, 0.4, 0.37])
        assert fixed.flags == [] and not fixed.excluded and fixed.exclusion_reason is None
        assert in_model(server, sid) == [fixed.number]


def test_a_plausible_fall_farther_than_any_simulated_run_is_flagged(server, ready_study):
    with server.client() as api:
        sid = make_study(api, ready_study, "plausible: a far fall", seconds=30, profile="0.4x30")
        t = running(api, sid)
        done = api.post_result(t.id, t.version, fell=True, x_fall=99.0)  # possible (3.3 m/s), never simulated
        assert done.cost == pytest.approx(1.0)
        assert [f.rule for f in done.flags] == ["far_fall"] and done.excluded
        assert done.flags[0].message.startswith("the fall at 99 m lies farther than simulated runs get on this trial "
                                                "(at most 53 m")
        assert api.study(sid).best_cost is None


# ----------------------------------------------------------------------------- the rules on their own

@pytest.mark.parametrize(("space", "profile", "seconds", "seed"), [
    ("raibert5d", "0.4x10", 6.0, None), ("raibert9d", "0.4x10", 6.0, 3), ("raibert9d", "speed-up-down", 30.0, None),
    ("raibert5d", "0x10", 6.0, None),
])
def test_simulated_runs_pass_the_rules_unflagged(space, profile, seconds, seed):
    spec = JobSpec(space=space, profile=profile, seconds=seconds, keep_log=True,
                   variant=ModelVariant.perturbed(seed=seed) if seed is not None else ModelVariant())
    run = evaluate(spec)
    log = parse_robot_log(write_robot_log(run.log))
    record, _, _ = score_log(log, spec, fell=run.record.fell)
    plausibility.check_log(log, record, profile, seconds)
    assert plausibility.log_flags(log, record, profile, seconds) == []
    speeds = [s.speed for s in record.steps]
    plausibility.check_summary(record.fell, record.x_fall, speeds, profile, seconds)
    assert plausibility.summary_flags(record.fell, record.x_fall, speeds, profile, seconds) == []


def test_the_body_speed_bound_holds_between_any_two_samples():
    t = np.arange(1001) / 1000.0
    ok = GaitLog(t=t.tolist(), com_x=(4.9 * t).tolist(), com_z=[0.9] * 1001, pitch=[0.0] * 1001,
                 foot_z=([0.0] * 1001, [0.0] * 1001))
    plausibility.check_body_speed(ok)  # 4.9 m/s for a second
    # 10 mm a sample more than the top speed allows, for 3 samples: each jump is under the tolerance, all together not.
    x = 4.9 * t
    x[500:] += 0.015
    x[501:] += 0.015
    with pytest.raises(Exception, match=r"rule body_speed: the log's com_x moves \+0.0398 m in 0.002 s from sample "
                                        r"499 \(t = 0.499 s\) to sample 501 \(t = 0.501 s, line 503\)"):
        plausibility.check_body_speed(ok.model_copy(update={"com_x": x.tolist()}))
    back = 5.1 * t[::-1]  # backwards, a little too fast over the second
    with pytest.raises(Exception, match=r"rule body_speed: the log's com_x moves -1.02\d* m in 0.20\d* s from sample 0 "
                                        r"\(t = 0 s\)"):
        plausibility.check_body_speed(ok.model_copy(update={"com_x": back.tolist()}))


def trial_with(**fields) -> Trial:
    return Trial(**{"excluded": False, "exclusion_by": None, "exclusion_reason": None, "flags": [], **fields})


def test_what_a_new_result_does_to_the_exclusion():
    flags = [{"rule": "speed_tracking", "message": "too good"}]
    held = plausibility.flag_values(trial_with(), flags)
    assert held["excluded"] is True and held["exclusion_by"] is None
    # An operator's inclusion was of the result it saw: a flagged correction is held out again.
    again = plausibility.flag_values(trial_with(excluded=False, exclusion_by="ops", exclusion_reason="ok"), flags)
    assert again["excluded"] is True and again["exclusion_by"] is None
    # An operator's exclusion stands, flagged or not.
    mine = trial_with(excluded=True, exclusion_by="ops", exclusion_reason="cable")
    assert plausibility.flag_values(mine, flags) == {"flags": flags}
    assert plausibility.flag_values(mine, []) == {"flags": []}
    # An unflagged correction lifts the server's hold.
    server_hold = trial_with(excluded=True, exclusion_by=None, exclusion_reason="held out", flags=flags)
    assert plausibility.flag_values(server_hold, []) == {"flags": [], "excluded": False, "exclusion_reason": None}
