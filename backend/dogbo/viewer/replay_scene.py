"""One trial's replay in viser: the simulator's own URDF posed frame by frame, with play, pause, scrub and speed.

The robot is ``dogbo_sim.robot_model``'s URDF; a frame sets every joint of it, the planar base included
(slider_x, slider_z, pitch), so what is drawn is exactly what was simulated. A scene draws on one target: a
browser's own client handle in the service (each browser its own robot, panel and playback), or a whole viser
server in tests.
"""

from __future__ import annotations

import threading
from collections import deque

import numpy as np
import viser
from dogbo_sim.contract import Trajectory
from dogbo_sim.robot_model import RobotParams, urdf_path
from viser.extras import ViserUrdf

SPEEDS = ("0.25", "0.5", "1", "2")
# Further than this behind its frame's time, playback goes on from the next frame rather than catching up.
RESYNC_S = 0.5
# Where the camera starts, from the robot's base x on the boom: from the side, level with the boom, a few metres back
# (the planar gait reads best there), looking at the torso's height.
CAMERA_FROM_ROBOT = (np.array([0.0, -4.0, 1.2]), np.array([0.0, 0.0, 0.8]))
# Frame columns (dogbo_sim.contract.Trajectory) that drive each URDF joint.
JOINT_COLUMNS = {"slider_x": "x", "slider_z": "z", "pitch": "pitch", "hip_0": "hip_0", "knee_0": "knee_0",
                 "hip_1": "hip_1", "knee_1": "knee_1"}


def _switch_frame(trajectory: Trajectory) -> int | None:
    """The first frame the VNMC drives, for a VNMC run."""
    if trajectory.switch_time is None:
        return None
    t = trajectory.columns.index("t")
    return next((i for i, f in enumerate(trajectory.frames) if f[t] >= trajectory.switch_time), len(trajectory.frames))


class ReplayScene:
    def __init__(self, target: viser.ViserServer | viser.ClientHandle) -> None:
        self.target = target
        target.scene.set_up_direction("+z")
        # Its own URDF object: ViserUrdf poses the model it holds, so two scenes must not share one.
        self.robot = ViserUrdf(target, urdf_path(RobotParams()), root_node_name="/robot")
        self.joint_names = list(self.robot.get_actuated_joint_names())
        target.scene.add_grid("/ground", width=60.0, height=4.0, position=(25.0, 0.0, 0.0), cell_size=0.5)
        # Reentrant: setting a viser handle's value runs its on_update callback (show_frame) in this thread.
        self._lock = threading.RLock()
        self.trajectory: Trajectory | None = None
        self.switch_frame: int | None = None  # VNMC runs: the first frame the VNMC drives
        self.label = ""
        self.shown = 0
        self._due = 0.0  # when playback shows its next frame (time.monotonic)
        gui = target.gui
        self.title = gui.add_markdown("No trial loaded.")
        self.phase = gui.add_markdown("")  # VNMC runs: which controller drives the frame shown
        self.playing = gui.add_checkbox("Play", initial_value=False)
        self.frame = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0)
        self.speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1")
        self.follow = gui.add_checkbox("Follow the robot", initial_value=True)
        self.frame.on_update(lambda _: self.show_frame(int(self.frame.value)))
        # A browser's own camera (a whole server's initial camera is not moved per frame).
        self._camera = target.camera if isinstance(target, viser.ClientHandle) else None
        self._followed_x = 0.0  # the base x the camera was last aimed at
        # The camera and its look-at point relative to the robot: the follow sets the camera from these each frame,
        # so a camera report that is late (the browser's, sent before it had our last move) loses nothing.
        self._from_robot = (CAMERA_FROM_ROBOT[0].copy(), CAMERA_FROM_ROBOT[1].copy())
        self._aimed: deque[np.ndarray] = deque(maxlen=64)  # positions this scene set: their echoes are not moves
        # Until the browser echoes a position this scene set, its reports are its own start-up camera, not a move.
        self._echoed = False
        if isinstance(target, viser.ClientHandle):
            # A small panel that folds away: the embedded view is the robot's, not the controls'.
            target.gui.configure_theme(control_layout="collapsible", control_width="small", show_logo=False,
                                       show_share_button=False)
            target.camera.on_update(self._camera_moved)

    def _camera_moved(self, camera: viser.CameraHandle) -> None:
        """The browser reported its camera: a move of the operator's own (a drag, a zoom) sets where the follow
        keeps the camera; a report of a position this scene set (however late) changes nothing."""
        position = np.asarray(camera.position, dtype=float)
        with self._lock:
            if any(np.allclose(position, p, atol=1e-4) for p in self._aimed):
                self._echoed = True
                return
            if not self._echoed:
                return
            base = np.array([self._followed_x, 0.0, 0.0])
            self._from_robot = (position - base, np.asarray(camera.look_at, dtype=float) - base)

    def _aim(self, x: float) -> None:
        """Put the camera where it follows the robot at base ``x`` from."""
        if self._camera is None:
            return
        base = np.array([x, 0.0, 0.0])
        position, look_at = base + self._from_robot[0], base + self._from_robot[1]
        self._aimed.append(position)
        self._followed_x = x
        with self.target.atomic():
            self._camera.position = position
            self._camera.look_at = look_at

    def show_message(self, text: str) -> None:
        """A line in the panel instead of a replay (e.g. why this trial has none)."""
        self.title.content = text

    def load(self, label: str, trajectory: Trajectory) -> None:
        """Show a trial: its frames, the boom path it walks along, and its first frame."""
        with self._lock:
            self.trajectory, self.label = trajectory, label
            self.switch_frame = _switch_frame(trajectory)
            n = len(trajectory.frames)
            self.frame.max = max(1, n - 1)
            if n:
                self._from_robot = (CAMERA_FROM_ROBOT[0].copy(), CAMERA_FROM_ROBOT[1].copy())
                self._aim(trajectory.frames[0][trajectory.columns.index("x")])
            self.frame.value = 0  # runs show_frame(0) when the value changes; when it does not, the call below
            self.show_frame(0)
            self.title.content = f"**{label}**: {n} frames at {trajectory.hz:g} Hz"
            if trajectory.switch_time is not None:
                self.title.content += (f"; the reactive start-up hands over to the VNMC at "
                                       f"{trajectory.switch_time:.2f} s (frame {self.switch_frame})")
            xs = [f[trajectory.columns.index("x")] for f in trajectory.frames]
            x0, x1 = (min(xs) - 1.0, max(xs) + 1.0) if xs else (-1.0, 1.0)
            self.target.scene.add_line_segments("/boom_path", points=np.array([[[x0, 0.0, 0.002], [x1, 0.0, 0.002]]]),
                                                colors=(200, 120, 40), thickness=3.0, thickness_units="screen")

    def config(self, index: int) -> np.ndarray:
        """The joint configuration of frame ``index``, in the URDF's actuated-joint order."""
        assert self.trajectory is not None
        frame = self.trajectory.frames[index]
        cols = self.trajectory.columns
        return np.array([frame[cols.index(JOINT_COLUMNS[name])] for name in self.joint_names])

    def show_frame(self, index: int) -> np.ndarray | None:
        with self._lock:
            if self.trajectory is None or not self.trajectory.frames:
                return None
            index = int(np.clip(index, 0, len(self.trajectory.frames) - 1))
            cfg = self.config(index)
            self.robot.update_cfg(cfg)
            self.shown = index
            if self._camera is not None and self.follow.value:
                x = self.trajectory.frames[index][self.trajectory.columns.index("x")]
                if abs(x - self._followed_x) > 1e-3:
                    self._aim(x)
            switch = self.switch_frame
            phase = "" if switch is None else (
                "Controller: **reactive start-up**" if index < switch else "Controller: **VNMC**")
            if self.phase.content != phase:  # a message to the browser only when it changes
                self.phase.content = phase
            return cfg

    def advance(self, now: float) -> None:
        """Playback: the frame whose time has come (called by the scene server's clock, every 10 ms or so)."""
        with self._lock:
            traj = self.trajectory
            if traj is None or not self.playing.value:
                self._due = 0.0  # paused: played again, it goes on from the next frame, in time from then
                return
            if now < self._due:
                return
            step = 1.0 / (traj.hz * float(self.speed.value))
            late = now - self._due
            if late > RESYNC_S:  # playback (re)starts, or the clock stalled: from here, a frame at a time
                owed, self._due = 1, now + step
            else:  # a clock slower than the frames (2x of 50 Hz is a frame every 10 ms; a busy machine) skips
                owed = 1 + int(late / step + 1e-9)  # frames to keep the replay's time, as a video player drops them
                self._due += owed * step
            nxt = int(self.frame.value) + owed
            self.frame.value = nxt if nxt < len(traj.frames) else 0  # its on_update shows the frame

    def joint_transforms(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """What the scene shows now: each joint's child-link frame as (position, wxyz) relative to its
        parent, keyed by joint name."""
        handles = self.robot._joint_frames  # viser keeps one frame per joint, in the URDF's joint order
        joints = self.robot._urdf.joint_map
        return {name: (np.asarray(h.position), np.asarray(h.wxyz)) for name, h in zip(joints, handles, strict=True)}

