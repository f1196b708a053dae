"""The 3-D view: viser serves the robot scene, and a replayed frame poses every joint as simulated."""

from __future__ import annotations

import httpx
import numpy as np
import pytest
from dogbo.testing import free_port
from dogbo.viewer import ReplayViewer
from dogbo_sim.contract import JobSpec, evaluate

# Each URDF joint: (origin, axis, prismatic?) as dogbo_sim.robot_model writes them.
JOINTS = {
    "slider_x": ((0, 0, 0), (1, 0, 0), True), "slider_z": ((0, 0, 0), (0, 0, 1), True),
    "pitch": ((0, 0, 0), (0, 1, 0), False), "hip_0": ((0, 0.09, 0), (0, -1, 0), False),
    "knee_0": ((0, 0, -0.5), (0, -1, 0), False), "hip_1": ((0, -0.09, 0), (0, -1, 0), False),
    "knee_1": ((0, 0, -0.5), (0, -1, 0), False),
}
COLUMN = {"slider_x": "x", "slider_z": "z", "pitch": "pitch", "hip_0": "hip_0", "knee_0": "knee_0",
          "hip_1": "hip_1", "knee_1": "knee_1"}


@pytest.fixture(scope="module")
def viewer():
    v = ReplayViewer(port=free_port())
    yield v
    v.close()


def test_viser_serves_the_robot_scene(viewer):
    r = httpx.get(f"http://127.0.0.1:{viewer.port}/", timeout=10)
    assert r.status_code == 200 and "<html" in r.text.lower()
    assert viewer.joint_names == list(JOINTS)


def test_replayed_frames_match_the_stored_trajectory(viewer):
    spec = JobSpec(space="raibert5d", params="default", profile="0.5", seconds=2.0, trajectory_hz=50)
    traj = evaluate(spec).trajectory
    viewer.load("test preview", traj)
    assert viewer.frame.max == len(traj.frames) - 1
    for i in (0, 17, len(traj.frames) - 1):
        viewer.show_frame(i)
        shown = viewer.joint_transforms()
        frame = dict(zip(traj.columns, traj.frames[i], strict=True))
        for name, (origin, axis, prismatic) in JOINTS.items():
            q = frame[COLUMN[name]]
            position, wxyz = shown[name]
            if prismatic:
                assert np.allclose(position, np.add(origin, np.multiply(axis, q)), atol=1e-9), name
                assert np.allclose(np.abs(wxyz), [1, 0, 0, 0], atol=1e-9), name
            else:
                assert np.allclose(position, origin, atol=1e-9), name
                expected = np.array([np.cos(q / 2), *(np.sin(q / 2) * np.asarray(axis))])
                assert np.allclose(wxyz, expected, atol=1e-9) or np.allclose(wxyz, -expected, atol=1e-9), name
    # Scrubbing the slider poses the robot too.
    viewer.frame.value = 5
    assert viewer.shown == 5


def test_the_service_opens_a_trials_preview_in_the_view(server, ready_study):
    with server.client() as api:
        (trial,) = api.propose(ready_study["study_id"])
        early = httpx.post(f"{server.url}/api/v1/trials/{trial.id}/viewer",
                           headers={"Authorization": f"Bearer {server.token}"})
        api.wait_for_preview(trial.id)
        r = httpx.post(f"{server.url}/api/v1/trials/{trial.id}/viewer",
                       headers={"Authorization": f"Bearer {server.token}"})
    if early.status_code != 200:  # asked before the preview finished: refused with the reason
        assert early.status_code == 409 and "no finished preview" in early.json()["error"]
    assert r.status_code == 200, r.text
    url = r.json()["url"]
    assert url.startswith("http://127.0.0.1:")
    assert httpx.get(url, timeout=10).status_code == 200


def test_a_stand_in_run_replays_in_the_view(server, ready_study):
    """The stand-in robot uploads its run's replay frames with the log; the view shows that run."""
    from dogbo.robot.stand_in import run_one

    headers = {"Authorization": f"Bearer {server.token}"}
    with server.client() as api:
        (trial,) = api.propose(ready_study["study_id"])
        refused = httpx.post(f"{server.url}/api/v1/trials/{trial.id}/viewer?source=robot", headers=headers)
        assert refused.status_code == 409 and "no replay frames" in refused.json()["error"]
        api.approve(trial.id, trial.version)
        while (ran := run_one(api, ready_study["study_id"])) not in (trial.id, None):
            pass  # earlier tests may have left approved trials: run them first
        assert ran == trial.id
        done = api.trial(trial.id)
        assert done.status == "completed" and done.has_replay
        r = httpx.post(f"{server.url}/api/v1/trials/{trial.id}/viewer?source=robot", headers=headers)
    assert r.status_code == 200, r.text
    assert httpx.get(r.json()["url"], timeout=10).status_code == 200


def test_a_vnmc_replay_shows_the_switch(viewer):
    spec = JobSpec(space="vnmc50", params=[1.0] * 50, profile="0.5", seconds=1.0, trajectory_hz=50)
    traj = evaluate(spec).trajectory
    assert traj.switch_time is not None and traj.frames[-1][0] > traj.switch_time
    viewer.load("vnmc preview", traj)
    switch = viewer.switch_frame
    assert 0 < switch < len(traj.frames) and traj.frames[switch][0] >= traj.switch_time > traj.frames[switch - 1][0]
    assert f"VNMC at {traj.switch_time:.2f} s" in viewer.title.content
    viewer.show_frame(switch - 1)
    assert "reactive start-up" in viewer.phase.content
    viewer.show_frame(switch)
    assert "VNMC" in viewer.phase.content
    # a reactive run has no switch
    viewer.load("5-D", evaluate(JobSpec(space="raibert5d", profile="0.5", seconds=1.0, trajectory_hz=50)).trajectory)
    assert viewer.switch_frame is None and viewer.phase.content == ""
