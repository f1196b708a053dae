"""The URDF cache of ``robot_model.urdf_path``: racing forked workers, planted files, unsafe directories.

Every test builds a model nobody built before (a random unusual trunk mass) in a fresh cache directory.
"""

from __future__ import annotations

import hashlib
import multiprocessing as mp
import random
import stat
from pathlib import Path

import pytest
from dogbo_sim import robot_model
from dogbo_sim.robot_model import CACHE_ENV, ModelCacheError, RobotParams, make_urdf, urdf_path

RACERS = 8
ROUNDS = 5  # each round races for a new model; one round caught the old id() naming 11 times in 20


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    path = tmp_path / "models"
    monkeypatch.setenv(CACHE_ENV, str(path))
    return path


def new_params() -> RobotParams:
    return RobotParams(torso_mass=random.uniform(100.0, 200.0))


def expected_path(cache: Path, params: RobotParams) -> Path:
    """Where the model must land: its name carries the sha256 digest of its text."""
    digest = hashlib.sha256(make_urdf(params).encode()).hexdigest()[:16]
    return cache / f"atrias_{digest}.urdf"


def _racer(params: RobotParams, barrier: mp.synchronize.Barrier, results: mp.Queue) -> None:
    barrier.wait()
    try:
        results.put(("ok", str(urdf_path(params))))
    except Exception as exc:
        results.put(("error", repr(exc)))


def test_racing_workers_build_one_new_model(cache: Path) -> None:
    ctx = mp.get_context("fork")  # the start method of the pool's workers; they share id() values
    for _ in range(ROUNDS):
        params = new_params()
        barrier = ctx.Barrier(RACERS)
        results = ctx.Queue()
        procs = [ctx.Process(target=_racer, args=(params, barrier, results)) for _ in range(RACERS)]
        for p in procs:
            p.start()
        outcomes = [results.get(timeout=30) for _ in procs]
        for p in procs:
            p.join(timeout=30)
        assert [p.exitcode for p in procs] == [0] * RACERS
        assert [kind for kind, _ in outcomes] == ["ok"] * RACERS, outcomes
        paths = {Path(value) for _, value in outcomes}
        assert paths == {expected_path(cache, params)}
        assert paths.pop().read_text() == make_urdf(params)
    assert not list(cache.glob("*.tmp")), "temporary files were left behind"


@pytest.mark.parametrize("planted", ["other model", "truncated", "empty"])
def test_planted_file_is_replaced(cache: Path, planted: str) -> None:
    params = new_params()
    text = make_urdf(params)
    bad = {"other model": make_urdf(RobotParams()), "truncated": text[: len(text) // 2], "empty": ""}[planted]
    path = expected_path(cache, params)
    cache.mkdir(mode=0o700)
    path.write_text(bad)
    assert urdf_path(params) == path
    assert path.read_text() == text


def test_verified_file_is_not_reread(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    params = new_params()
    path = urdf_path(params)

    def forbidden(*args: object) -> None:
        raise AssertionError("a verified, unchanged file was read or written again")

    monkeypatch.setattr(robot_model, "_verified_id", forbidden)
    monkeypatch.setattr(robot_model, "_write_atomically", forbidden)
    assert urdf_path(params) == path


def test_file_changed_after_verification_is_rewritten(cache: Path) -> None:
    params = new_params()
    path = urdf_path(params)
    path.unlink()  # e.g. the user cleared ~/.cache under a running worker
    assert urdf_path(params) == path
    assert path.read_text() == make_urdf(params)
    path.write_text("<robot/>")  # another identity (size, mtime): verified again, found wrong
    assert urdf_path(params) == path
    assert path.read_text() == make_urdf(params)


def test_default_cache_is_private_under_xdg(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    path = urdf_path(new_params())
    assert path.parent == tmp_path / "xdg" / "dogbo" / "models"
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700


@pytest.mark.parametrize("mode", [0o770, 0o707, 0o1777])
def test_writable_by_others_is_refused(cache: Path, mode: int) -> None:
    cache.mkdir()
    cache.chmod(mode)
    with pytest.raises(ModelCacheError) as err:
        urdf_path(new_params())
    message = str(err.value)
    assert str(cache) in message and "chmod go-w" in message and CACHE_ENV in message
    assert not list(cache.iterdir()), "nothing may be written to a refused directory"


def test_owned_by_another_user_is_refused(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    cache.mkdir(mode=0o700)
    monkeypatch.setattr(robot_model.os, "getuid", lambda: cache.stat().st_uid + 1)
    with pytest.raises(ModelCacheError, match="owned by uid") as err:
        urdf_path(new_params())
    assert str(cache) in str(err.value) and CACHE_ENV in str(err.value)
