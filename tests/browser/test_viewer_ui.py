"""The 3-D view embedded in the study page: each browser gets a scene of its own, behind the same sign-in; its camera
follows the robot."""

from __future__ import annotations

import time

import httpx
import numpy as np
import viser
from browser_helpers import screenshot, signed_in
from dogbo.testing import free_port
from dogbo.viewer.replay_scene import CAMERA_FROM_ROBOT, ReplayScene
from dogbo.viewer.scene_server import SceneServer
from dogbo_sim.contract import JobSpec, evaluate
from playwright.sync_api import expect


def _two_trials_with_previews(server) -> tuple[int, list[int], list[int]]:
    with server.client() as api:
        study = api.create_study({"name": "ui: two 3-D scenes", "space": "raibert5d", "profile": "0.5", "seconds": 2.0,
                                  "grid": {"space": "raibert5d", "size": 32, "seconds": 1.0}})
        assert api.wait_for_grid(study.grid_id, timeout=300).status == "complete"
        trials = api.propose(study.id, count=2)
        for t in trials:
            api.wait_for_preview(t.id)
    return study.id, [t.id for t in trials], [t.number for t in trials]


def test_two_browsers_each_see_their_own_3d_scene(browser, ui_server):
    study_id, ids, numbers = _two_trials_with_previews(ui_server)
    ctx_a, a = signed_in(browser, ui_server, "operator at the robot")
    ctx_b, b = signed_in(browser, ui_server, "colleague at the desk")
    try:
        for page, trial_id in ((a, ids[0]), (b, ids[1])):
            page.goto(f"/#/studies/{study_id}")
            page.locator(f"tr[data-trial='{trial_id}']").click()
            expect(page.locator("#trial-card")).to_have_attribute("data-trial", str(trial_id))
            page.locator("#open-3d").click()
        for page, number in ((a, numbers[0]), (b, numbers[1])):
            expect(page.locator("#viewer-title")).to_contain_text(f"trial {number}, simulated preview")
            scene = page.frame_locator("#viewer-frame")
            # viser's panel names the trial its own scene loaded (a shared scene would show the last one opened)
            expect(scene.get_by_text(f"Trial {number} of study {study_id}: simulated preview")).to_be_visible(
                timeout=30_000)
        expect(a.frame_locator("#viewer-frame").get_by_text(f"Trial {numbers[1]} of study")).to_have_count(0)
        screenshot(a, "viewer-embedded")
        # The view's own address needs the sign-in: a browser without one gets the sign-in page, not the scene.
        anonymous = browser.new_context(base_url=ui_server.url)
        try:
            p = anonymous.new_page()
            response = p.goto(f"/viewer/trials/{ids[0]}/preview")
            assert response is not None and response.status == 401
            expect(p.locator("body")).to_contain_text("Sign in first")
        finally:
            anonymous.close()
        a.locator("#viewer-close").click()
        expect(a.locator("#viewer-frame")).to_have_count(0)
        assert httpx.get(f"{ui_server.url}/api/v1/health").status_code == 200
    finally:
        ctx_a.close()
        ctx_b.close()


def _offset(scene) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """Where the browser's camera and its look-at point are, from the robot's base in the frame shown."""
    with scene._lock:
        traj = scene.trajectory
        base = np.array([traj.frames[scene.shown][traj.columns.index("x")], 0.0, 0.0])
        return np.asarray(scene._camera.position) - base, np.asarray(scene._camera.look_at) - base


def _settled_offset(scene) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    """``_offset`` of a paused scene once the browser's camera reports have caught up: the same for 3 reads in a
    row, 0.6 s."""
    before, steady = _offset(scene), 0
    deadline = time.monotonic() + 10.0
    while steady < 3 and time.monotonic() < deadline:
        time.sleep(0.2)
        now = _offset(scene)
        same = np.allclose(now[0], before[0], atol=1e-6) and np.allclose(now[1], before[1], atol=1e-6)
        steady, before = (steady + 1 if same else 0), now
    return before


def test_the_camera_follows_the_robot_through_play_and_keeps_the_operators_view(browser):
    traj = evaluate(JobSpec(space="raibert5d", params="default", profile="0.5", seconds=10.0, trajectory_hz=50)
                    ).trajectory
    walked = traj.frames[-1][traj.columns.index("x")] - traj.frames[0][traj.columns.index("x")]
    assert walked > 3.0
    scenes = SceneServer(resolve=lambda *_: ("", traj))
    page = browser.new_page(viewport={"width": 900, "height": 600})
    try:
        page.goto(f"http://127.0.0.1:{scenes.port}/")
        deadline = time.monotonic() + 30
        while not scenes.scenes and time.monotonic() < deadline:
            time.sleep(0.1)
        (scene,) = scenes.scenes.values()
        scene.load("follow test", traj)
        deadline = time.monotonic() + 30  # the browser's camera has taken the scene's first aim
        while not np.allclose(_offset(scene)[0], CAMERA_FROM_ROBOT[0], atol=0.1) and time.monotonic() < deadline:
            time.sleep(0.1)
        scene.speed.value = "1"
        start_x = float(scene._camera.position[0])
        scene.playing.value = True
        # Played in real time for 3 s (about 1 m): the follow keeps the camera where it started from the robot. The
        # browser's reports trail the robot by their round trip (0.1-0.7 s on a busy machine), so the follow's own
        # offset is checked while playing, and the browser's camera once paused and settled.
        for _ in range(6):
            time.sleep(0.5)
            assert np.allclose(scene._from_robot[0], CAMERA_FROM_ROBOT[0], atol=1e-6), scene._from_robot
            assert np.allclose(scene._from_robot[1], CAMERA_FROM_ROBOT[1], atol=1e-6), scene._from_robot
        assert scene.shown > 100  # playback keeps the replay's time: about 150 frames of 50 Hz in 3 s
        # The operator turns the camera while paused; played on, it follows from there.
        scene.playing.value = False
        position, look_at = _settled_offset(scene)
        assert np.allclose(position, CAMERA_FROM_ROBOT[0], atol=0.1), position
        assert np.allclose(look_at, CAMERA_FROM_ROBOT[1], atol=0.1), look_at
        assert float(scene._camera.position[0]) - start_x > 0.5  # the browser's camera went along with the robot (1 m)
        box = page.locator("canvas").first.bounding_box()
        assert box is not None
        page.mouse.move(box["x"] + box["width"] * 0.3, box["y"] + box["height"] * 0.5)
        page.mouse.down()
        page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.4, steps=8)
        page.mouse.up()
        turned, _ = _settled_offset(scene)
        assert not np.allclose(turned, CAMERA_FROM_ROBOT[0], atol=0.1)
        assert np.allclose(scene._from_robot[0], turned, atol=1e-3)  # the drag is the follow's new offset
        shown = scene.shown
        scene.playing.value = True
        for _ in range(4):
            time.sleep(0.5)
            assert np.allclose(scene._from_robot[0], turned, atol=1e-3), (scene._from_robot, turned)
        scene.playing.value = False
        assert scene.shown > shown + 50
        position, _ = _settled_offset(scene)
        assert np.allclose(position, turned, atol=0.1), (position, turned)
    finally:
        page.close()
        scenes.close()


def test_a_late_camera_report_does_not_move_the_follow():
    """The browser reports its camera as it was before our last move (its message crossed ours): the follow keeps
    its place from the robot. Incremental moves (the camera shifted from its reported place) lost the robot so."""
    viser_server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        scene = ReplayScene(viser_server)
        scene._camera = LateCamera()
        scene._camera.scene = scene
        traj = evaluate(JobSpec(space="raibert5d", params="default", profile="0.5", seconds=2.0, trajectory_hz=50)
                        ).trajectory
        scene.load("late reports", traj)
        first = scene._camera.position.copy()
        for i in range(1, len(traj.frames)):
            scene.show_frame(i)
            if i % 3 == 0:  # the browser echoes the position we set three frames ago
                scene._camera.report(scene._aimed[-min(3, len(scene._aimed))])
        x = traj.frames[-1][traj.columns.index("x")]
        assert np.allclose(scene._camera.position, np.array([x, 0, 0]) + CAMERA_FROM_ROBOT[0], atol=1e-9)
        assert scene._camera.position[0] - first[0] > 0.5
        # A report of a place we never set is the operator's own move: the follow keeps it from the robot.
        scene._camera.report(scene._camera.position + np.array([0.0, 1.0, 0.5]))
        scene.show_frame(3)
        x3 = traj.frames[3][traj.columns.index("x")]
        assert np.allclose(scene._camera.position, np.array([x3, 0, 0]) + CAMERA_FROM_ROBOT[0] + [0, 1.0, 0.5])
    finally:
        viser_server.stop()


class LateCamera:
    """A browser's camera as the scene sees it: what the scene sets, until the browser reports otherwise."""

    def __init__(self) -> None:
        self.position = np.zeros(3)
        self.look_at = np.zeros(3)
        self.scene: ReplayScene | None = None

    def report(self, position: np.ndarray) -> None:
        assert self.scene is not None
        self.position = np.asarray(position, dtype=float).copy()
        self.scene._camera_moved(self)  # type: ignore[arg-type]
