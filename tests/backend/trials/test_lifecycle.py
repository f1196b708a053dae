"""Every illegal move is a 409 naming the state; concurrent approvals: exactly one wins."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import pytest
from dogbo.client import ApiError

MOVES = {
    "approve": {},
    "reject": {"reason": "no"},
    "start": {},
    "abort": {"reason": "stop", "outcome": "abandoned"},
    "fail": {"reason": "sensor"},
    "retry": {},
    "result": {"fell": True, "x_fall": 1.0},
}
LEGAL = {
    "proposed": {"approve", "reject"},
    "approved": {"start", "abort"},
    "running": {"abort", "fail", "result"},
    "completed": {"result"},
    "rejected": set(),
    "aborted": set(),
    "failed": {"retry"},
}


def _make(api, study_id: int, status: str):
    t = api.add_manual_trial(study_id, [0.5, 0.3, 0.0, -1000, -150])
    path = {
        "proposed": [],
        "approved": ["approve"],
        "running": ["approve", "start"],
        "completed": ["approve", "start", "result"],
        "rejected": ["reject"],
        "aborted": ["approve", "abort"],
        "failed": ["approve", "start", "fail"],
    }[status]
    for move in path:
        t = api._act(t.id, move, version=t.version, **MOVES[move])
    assert t.status == status
    return t


@pytest.mark.parametrize("status", list(LEGAL))
def test_illegal_moves_are_409_naming_the_state(server, ready_study, status):
    with server.client() as api:
        trial = _make(api, ready_study["study_id"], status)
        for move, body in MOVES.items():
            if move in LEGAL[status]:
                continue
            with pytest.raises(ApiError) as err:
                api._act(trial.id, move, version=trial.version, **body)
            assert err.value.status == 409, (status, move)
            assert status in err.value.message
            assert err.value.body["status"] == status
        assert api.trial(trial.id).version == trial.version  # nothing changed


def test_stale_version_is_409(server, ready_study):
    with server.client() as api:
        trial = api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
        api.approve(trial.id, trial.version)
        with pytest.raises(ApiError) as err:
            api.start(trial.id, trial.version)  # the version before approval
        assert err.value.status == 409 and "version" in err.value.message


def test_two_concurrent_approvals_exactly_one_wins(server, ready_study):
    with server.client() as api:
        trials = [api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150]) for _ in range(5)]
    for trial in trials:
        clients = [server.client(), server.client()]

        def approve(c, t=trial):
            try:
                return c.approve(t.id, t.version).status
            except ApiError as exc:
                return exc.status

        with ThreadPoolExecutor(2) as pool:
            outcomes = sorted(map(str, pool.map(approve, clients)))
        for c in clients:
            c.close()
        assert outcomes == ["409", "approved"], outcomes


def test_hardware_trial_never_runs_unapproved(server, ready_study):
    with server.client() as api:
        trial = api.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
        with pytest.raises(ApiError) as err:
            api.start(trial.id, trial.version)
        assert err.value.status == 409 and "proposed" in err.value.message


def test_correcting_a_result_keeps_the_old_one_in_the_audit_log(server, ready_study):
    with server.client() as api:
        trial = _make(api, ready_study["study_id"], "completed")
        assert trial.fell is True and trial.cost == pytest.approx(99.0)
        fixed = api.post_result(trial.id, trial.version, fell=False, step_speeds=[0.4, 0.35, 0.45])
        assert fixed.fell is False and fixed.cost == pytest.approx((0.0**2 + 0.05**2 + 0.05**2) ** 0.5)
        last = api.audit("trial", trial.id)[0]
        assert last["action"] == "complete"
        assert last["before"]["fell"] is True and last["before"]["cost"] == pytest.approx(99.0)
        assert last["after"]["fell"] is False


def test_abort_scored_as_fall_or_abandoned(server, ready_study):
    with server.client() as api:
        t = _make(api, ready_study["study_id"], "running")
        fell = api.abort(t.id, t.version, "operator caught it", outcome="fall", x_fall=2.5)
        assert fell.status == "aborted" and fell.cost == pytest.approx(97.5) and fell.abort_outcome == "fall"
        t = _make(api, ready_study["study_id"], "approved")
        gone = api.abort(t.id, t.version, "cable snagged", outcome="abandoned")
        assert gone.status == "aborted" and gone.cost is None


def test_failed_trial_can_be_retried(server, ready_study):
    with server.client() as api:
        t = _make(api, ready_study["study_id"], "failed")
        again = api.retry(t.id, t.version)
        assert again.status == "approved"


def test_stale_note_edit_is_refused(server, ready_study):
    with server.client() as a, server.client() as b:
        t = a.add_manual_trial(ready_study["study_id"], [0.5, 0.3, 0.0, -1000, -150])
        a.update_notes(t.id, "first operator's note", t.notes_version)
        with pytest.raises(ApiError) as err:
            b.update_notes(t.id, "second operator's note", t.notes_version)
        assert err.value.status == 409
        assert err.value.body["notes"] == "first operator's note"
        assert a.trial(t.id).notes == "first operator's note"
