"""Robot log CSV: the stand-in robot's upload scores exactly like the simulation it came from."""

from __future__ import annotations

import io

import pytest
from dogbo.client import ApiError
from dogbo.core.errors import ServiceError
from dogbo.trials.robot_logs import parse_robot_log, write_robot_log
from dogbo_sim.contract import JobSpec, evaluate, score_log


@pytest.fixture(scope="module")
def run():
    return evaluate(JobSpec(space="raibert5d", profile="0.4x10", seconds=6, keep_log=True))


def test_round_trip_scores_like_the_simulation(run):
    parsed = parse_robot_log(write_robot_log(run.log))
    assert len(parsed.t) == len(run.log.t)
    record, dog, costs = score_log(parsed, run.spec, fell=run.record.fell)
    assert len(record.steps) == len(run.record.steps)
    assert dog.phi == pytest.approx(run.dog.phi, abs=0.05)  # 5-decimal CSV rounding only
    assert costs.hardware == pytest.approx(run.costs.hardware, abs=1e-3)


def test_log_without_contact_columns_uses_foot_heights(run):
    text = write_robot_log(run.log).decode().splitlines()
    stripped = "\n".join(",".join(line.split(",")[:6]) for line in text).encode()
    parsed = parse_robot_log(stripped)
    assert parsed.contact is None
    record, _, _ = score_log(parsed, run.spec, fell=False)
    assert abs(len(record.steps) - len(run.record.steps)) <= 1


def test_columns_in_any_order(run):
    lines = write_robot_log(run.log).decode().splitlines()
    rows = [line.split(",") for line in lines]
    order = [5, 4, 3, 2, 1, 0, 6, 7]
    shuffled = "\n".join(",".join(r[i] for i in order) for r in rows).encode()
    assert parse_robot_log(shuffled).com_x == parse_robot_log(write_robot_log(run.log)).com_x


def test_a_byte_order_mark_from_excel_is_read_past(run):
    """Excel's "CSV UTF-8" starts the file with a UTF-8 byte order mark and ends lines with CRLF."""
    plain = write_robot_log(run.log)
    excel = b"\xef\xbb\xbf" + plain.replace(b"\n", b"\r\n")
    assert excel.startswith(b"\xef\xbb\xbft,")
    expected = parse_robot_log(plain)
    for upload in (excel, io.BytesIO(excel)):  # as bytes, and as the spooled file of an upload
        parsed = parse_robot_log(upload)
        assert parsed.t == expected.t and parsed.com_x == expected.com_x and parsed.contact == expected.contact


def test_nan_is_refused():
    data = b"t,com_x,com_z,pitch,foot_z_left,foot_z_right\n0,0,1,0,0,0\n0.001,nan,1,0,0,0\n"
    with pytest.raises(ServiceError, match="line 3, column com_x: 'nan' is not finite"):
        parse_robot_log(data)


def test_a_stale_upload_overwrites_nothing(server, ready_study, run):
    """A runner's retried upload with an old version is refused before any file is written."""
    from pathlib import Path

    with server.client() as api:
        (trial,) = api.propose(ready_study["study_id"])
        t = api.start(trial.id, api.approve(trial.id, trial.version).version)
        first = api.post_log(t.id, t.version, write_robot_log(run.log))
        stored = Path(server.data_dir) / "robot_logs" / f"trial_{t.id}_v{t.version}.csv"
        before = stored.read_bytes()
        other = write_robot_log(run.log).replace(b"\n", b"\r\n")  # same run, different bytes
        with pytest.raises(ApiError) as exc:
            api.post_log(t.id, t.version, other)  # the version it had before the first upload
        assert exc.value.status == 409 and f"version {first.version}" in str(exc.value)
        assert stored.read_bytes() == before
        assert api.trial(t.id).version == first.version


def test_a_chattering_robot_log_is_no_walk():
    """A runner's CSV of 0.9 s in which the stance foot switches every 20 ms while the CoM glides forward:
    under the old rule a 40-step profile was done in 0.8 s with a cost near 0. Now: no step, a fall."""
    import numpy as np
    from dogbo_sim.gait import GaitLog

    t = np.arange(901) / 1000.0
    stance = (np.floor(t / 0.02 + 1e-9).astype(int)) % 2
    log = GaitLog(t=t.tolist(), com_x=(0.5 * t).tolist(), com_z=[0.9] * 901, pitch=[0.0] * 901,
                  foot_z=([0.0] * 901, [0.0] * 901),
                  contact=((stance == 0).astype(int).tolist(), (stance == 1).astype(int).tolist()))
    parsed = parse_robot_log(write_robot_log(log))
    record, dog, costs = score_log(parsed, JobSpec(space="raibert9d", profile="0.4x40", seconds=30))
    assert record.steps == [] and record.fell is True and record.end_reason == "fewer than 3 steps"
    assert costs.hardware == pytest.approx(100 - 0.45, abs=1e-3)
    assert dog.phi == 0.0
