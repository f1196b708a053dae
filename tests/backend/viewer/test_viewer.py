"""The 3-D view: a replayed frame poses every joint as simulated; the view is served through the service's own
port behind its sign-in, its websocket relayed to the loopback scene server."""

from __future__ import annotations

import asyncio

import httpx
import numpy as np
import pytest
import viser
import websockets
from dogbo.testing import free_port, in_thread
from dogbo.viewer.replay_scene import ReplayScene
from dogbo.viewer.routes import RECHECK_S, REFUSED
from dogbo_sim.contract import JobSpec, evaluate
from websockets.asyncio.client import connect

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
    """A scene drawn on a whole viser server (in the service, each browser's client gets its own)."""
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield ReplayScene(server)
    server.stop()


def test_the_scene_holds_the_robots_joints(viewer):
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


def test_playback_keeps_the_replays_time_when_its_clock_ticks_slower_than_the_frames(viewer):
    """At 2x of 50 Hz a frame is due every 10 ms; a clock that ticks every 40 ms (a busy machine) skips frames to
    keep the replay's time, and one that stalls goes on from the next frame rather than racing to catch up."""
    traj = evaluate(JobSpec(space="raibert5d", params="default", profile="0.5", seconds=4.0, trajectory_hz=50)
                    ).trajectory
    viewer.load("clock test", traj)
    viewer.speed.value = "2"
    viewer.playing.value = True
    try:
        viewer.advance(100.0)  # playback starts: one frame
        assert viewer.shown == 1
        for tick in range(1, 26):  # a second of ticks, 40 ms apart: 100 frames of the replay's time
            viewer.advance(100.0 + 0.04 * tick)
        assert viewer.shown == 101
        viewer.advance(100.0 + 0.04 * 25 + 5.0)  # a 5 s stall
        assert viewer.shown == 102
        viewer.advance(100.0 + 0.04 * 25 + 5.005)  # not due yet: the same frame
        assert viewer.shown == 102
        viewer.playing.value = False
        viewer.advance(106.2)
        assert viewer.shown == 102  # paused
        viewer.playing.value = True  # played on 0.2 s later: the next frame, not the 0.2 s it was paused for
        viewer.advance(106.4)
        assert viewer.shown == 103
    finally:
        viewer.playing.value = False


def test_the_service_opens_a_trials_preview_in_the_view(server, ready_study):
    headers = {"Authorization": f"Bearer {server.token}"}
    with server.client() as api:
        (trial,) = api.propose(ready_study["study_id"])
        early = httpx.post(f"{server.url}/api/v1/trials/{trial.id}/viewer", headers=headers)
        api.wait_for_preview(trial.id)
        r = httpx.post(f"{server.url}/api/v1/trials/{trial.id}/viewer", headers=headers)
    if early.status_code != 200:  # asked before the preview finished: refused with the reason
        assert early.status_code == 409 and "no finished preview" in early.json()["error"]
    assert r.status_code == 200, r.text
    body = r.json()
    path = f"/viewer/trials/{trial.id}/preview"
    assert body == {"path": path, "url": f"{server.url}{path}"}
    page = httpx.get(body["url"], headers=headers, timeout=10)
    assert page.status_code == 200 and "<html" in page.text.lower() and "viser" in page.text.lower()
    # Without a sign-in the page says how to sign in, and shows no scene.
    anonymous = httpx.get(body["url"], timeout=10)
    assert anonymous.status_code == 401 and "Sign in first" in anonymous.text and "viser" not in anonymous.text.lower()
    # A trial without a replay: the page says why.
    missing = httpx.get(f"{server.url}/viewer/trials/{trial.id}/robot", headers=headers, timeout=10)
    assert missing.status_code == 409 and "no replay frames" in missing.text


async def _first_message(url: str, **kwargs) -> bytes:
    async with connect(url, subprotocols=[f"viser-v{viser.__version__}"], open_timeout=30, **kwargs) as ws:
        assert ws.subprotocol == f"viser-v{viser.__version__}"
        return await asyncio.wait_for(ws.recv(), timeout=30)


def test_the_views_websocket_needs_a_sign_in_and_this_servers_origin(server, ready_study):
    with server.client() as api:
        (trial,) = api.propose(ready_study["study_id"])
        api.wait_for_preview(trial.id)
    ws_url = f"ws://127.0.0.1:{server.port}/viewer/trials/{trial.id}/preview"
    # With a token, the relay hands viser's messages on (msgpack frames of the scene).
    first = in_thread(_first_message(ws_url, additional_headers={"Authorization": f"Bearer {server.token}"}))
    assert isinstance(first, bytes) and len(first) > 0
    with pytest.raises(websockets.InvalidStatus) as refused:
        in_thread(_first_message(ws_url))
    assert refused.value.response.status_code == 403
    # A browser's cookie, sent from a page of another site, is refused too.
    login = httpx.get(f"{server.url}/login", params={"token": _login_token(server)}, follow_redirects=False)
    cookie = login.cookies.get("dogbo_session")
    assert cookie
    with pytest.raises(websockets.InvalidStatus):
        in_thread(_first_message(ws_url, origin="http://evil.example", additional_headers={
            "Cookie": f"dogbo_session={cookie}"}))
    same_site = in_thread(_first_message(ws_url, origin=f"http://127.0.0.1:{server.port}", additional_headers={
        "Cookie": f"dogbo_session={cookie}"}))
    assert isinstance(same_site, bytes)


def _login_token(server) -> str:
    r = httpx.post(f"{server.url}/api/v1/login-links", json={"name": "viewer test"},
                   headers={"Authorization": f"Bearer {server.token}"})
    return r.json()["path"].split("token=")[1]


def test_an_open_view_closes_once_its_browser_signs_out(server, ready_study):
    with server.client() as api:
        (trial,) = api.propose(ready_study["study_id"])
        api.wait_for_preview(trial.id)
    login = httpx.get(f"{server.url}/login", params={"token": _login_token(server)}, follow_redirects=False)
    cookie = login.cookies["dogbo_session"]
    origin = f"http://127.0.0.1:{server.port}"

    async def watch_then_sign_out() -> int | None:
        async with connect(f"ws://127.0.0.1:{server.port}/viewer/trials/{trial.id}/preview", origin=origin,
                           subprotocols=[f"viser-v{viser.__version__}"], open_timeout=30,
                           additional_headers={"Cookie": f"dogbo_session={cookie}"}) as ws:
            await asyncio.wait_for(ws.recv(), timeout=30)  # watching
            out = await asyncio.to_thread(httpx.post, f"{server.url}/api/v1/logout", headers={"Origin": origin},
                                          cookies={"dogbo_session": cookie})
            assert out.status_code == 204
            with pytest.raises(websockets.ConnectionClosed):
                while True:  # the scene's messages keep coming until the relay sees the sign-in gone
                    await asyncio.wait_for(ws.recv(), timeout=RECHECK_S * 3)
            return ws.close_code

    assert in_thread(watch_then_sign_out()) == REFUSED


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
    assert httpx.get(r.json()["url"], headers=headers, timeout=10).status_code == 200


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
