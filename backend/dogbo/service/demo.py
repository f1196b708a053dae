"""The demo study on the stand-in robot, which ``dogbo serve`` creates on its first start and runs on every start."""

from __future__ import annotations

import logging
import threading

from fastapi import FastAPI
from sqlalchemy import select

from dogbo.auth.security import issue_token, list_tokens
from dogbo.client import DogboClient
from dogbo.core.config import Settings
from dogbo.grids.schemas import GridOut, GridProgress
from dogbo.statuses import GridStatus
from dogbo.studies.models import Study

log = logging.getLogger(__name__)
DEMO_STUDY = "demo: 5-D on the stand-in robot"


def demo_study_spec(grid_size: int = 1024) -> dict:
    return {
        "name": DEMO_STUDY, "space": "raibert5d", "profile": "paper5d", "seconds": 30, "kernel": "dog_cost",
        "grid": {"space": "raibert5d", "size": grid_size, "seconds": 3.5, "profile": "0.5"},
        "robot": {"kind": "stand-in", "perturbed_seed": 1}, "trial_budget": 20,
    }


STAND_IN_TOKEN, DEMO_SETUP_TOKEN = "stand-in robot", "demo setup"


def start_demo(app: FastAPI, settings: Settings, base_url: str, verify: bool = True) -> None:
    """Create the demo study once, and run the stand-in robot for it in a background thread. ``verify=False``
    for an https server reached over loopback (its certificate names the lab's address, from a lab's CA).
    The terminal gets one line for the study, the grid's progress (at most every ``PROGRESS_EVERY_S``) and the
    first proposal; the thread stops with the server (``app.state.demo_stop``)."""
    import httpx

    from dogbo.robot.stand_in import serve_forever

    with app.state.db.session() as s:
        existing = s.scalar(select(Study.id).where(Study.name == DEMO_STUDY))
        # One live token each: the last start's stand-in robot, and a demo-setup token past its use, are revoked.
        for t in list_tokens(s):
            if t.name in (STAND_IN_TOKEN, DEMO_SETUP_TOKEN) and not t.revoked:
                t.revoked = True
        runner = issue_token(s, STAND_IN_TOKEN, "runner")
        operator = issue_token(s, DEMO_SETUP_TOKEN, "operator") if existing is None else None
    stop = app.state.demo_stop = threading.Event()

    def run() -> None:
        stop.wait(1.0)  # the server starts listening right after the lifespan's start-up
        study_id = existing
        try:
            if operator is not None:
                study_id = _create_demo(DogboClient(base_url, operator, verify=verify), settings, stop)
                with app.state.db.session() as s:  # its one use is done
                    for t in list_tokens(s):
                        if t.name == DEMO_SETUP_TOKEN:
                            t.revoked = True
            with DogboClient(base_url, runner, verify=verify) as api:
                while not stop.is_set():
                    try:
                        serve_forever(api, study_id, stop=stop)
                        return
                    except httpx.TransportError as exc:  # the server is going away, or briefly unreachable
                        if stop.wait(2.0):
                            return
                        log.warning("stand-in robot: the server did not answer (%s); retrying", type(exc).__name__)
                    except Exception:  # keep the stand-in robot alive across transient errors
                        log.exception("stand-in robot error; retrying")
                        stop.wait(2.0)
        except httpx.TransportError:
            if not stop.is_set():
                log.warning("demo: the server did not answer; the demo study can be made from the UI")

    threading.Thread(target=run, name="stand-in-robot", daemon=True).start()


PROGRESS_EVERY_S = 10.0


def _create_demo(client: DogboClient, settings: Settings, stop: threading.Event) -> int:
    """The demo study, its grid's progress on the terminal, then its first proposal."""
    import time

    with client as api:
        study = api.create_study(demo_study_spec(settings.demo_grid_size))
        _say(f"demo study {study.id} created ({DEMO_STUDY}); building its {settings.demo_grid_size:,}-point grid")
        last = [0.0]

        def progress(grid: GridOut) -> None:
            if stop.is_set():
                raise InterruptedError
            now = time.monotonic()
            if grid.status == GridStatus.BUILDING and now - last[0] >= PROGRESS_EVERY_S:
                last[0] = now
                _say(f"grid {grid.id}: {grid_progress_line(grid.progress, settings.demo_grid_size)}")

        try:
            grid = api.wait_for_grid(study.grid_id, timeout=3600, poll=1.0, on_progress=progress)
        except InterruptedError:
            return study.id
        if grid.status != GridStatus.COMPLETE:
            _say(f"grid {grid.id} {grid.status}: see the study page to retry it")
            return study.id
        _say(f"grid {grid.id} complete")
        try:
            (trial, *_) = api.propose(study.id)
            _say(f"first proposal ready: trial {trial.number} of study {study.id}, waiting for the operator's "
                 "approval")
        except Exception:  # the operator can still press Propose
            log.exception("demo: no first proposal")
        return study.id


def grid_progress_line(progress: GridProgress, points: int) -> str:
    """'37% (380 of 1,024 points), 12.5 points/s, about 52 s left'."""
    parts = [f"{100 * progress.fraction:.0f}% ({progress.points_done:,} of {points:,} points)"]
    if progress.points_per_s:
        parts.append(f"{progress.points_per_s:.1f} points/s")
    if progress.eta_s is not None:
        parts.append(f"about {progress.eta_s:.0f} s left")
    elif not progress.points_done:
        parts.append("waiting for its first chunk (a worker may be busy with a search)")
    return ", ".join(parts)


def _say(line: str) -> None:
    print(line, flush=True)
