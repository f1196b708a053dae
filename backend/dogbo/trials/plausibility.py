"""A result must be one the robot could have produced; one that could, but looks unlike any simulated gait, is
flagged and held out of the model and the best cost until an operator includes it. Every path that scores a
trial (a summary, an abort scored as a fall, a robot log) checks here, so each rule has this one home.

Refused (422; the message starts ``rule NAME:`` and names the value or the log's sample, and the JSON carries
``rule``):

- ``fall_reach``: a fall's (a summary's or an abort's) ``|x_fall|`` at most ``TOP_SPEED`` x the trial's
  ``seconds`` + ``FALL_REACH``;
- ``step_speed``: a summary's step speeds at most ``TOP_SPEED`` either way;
- ``step_count``: a summary holds no more steps than the trial's length fits (``MIN_STEP_DURATION`` each);
- ``walk_steps``: a summary's walk takes ``MIN_WALK_STEPS`` steps, or all its profile's (fewer is a fall, as
  for a log);
- ``covers_trial``: a walk (a summary's, or a log that shows no fall) covers its profile or ``COVER_SHARE`` of
  the trial; any log at least ``MIN_SECONDS``;
- ``body_speed``: between any two samples of a log, the CoM moves at most ``TOP_SPEED`` x their time apart +
  ``POSITION_TOLERANCE``.

Flagged (stored on the trial as ``{rule, message}``; the trial is then excluded, by the server, until an operator
includes it with ``POST /trials/{id}/exclusion``):

- ``speed_tracking``: a walk's per-step speed error (RMS over its steps) under ``TRACKING_FLOOR``;
- ``identical_step_speeds``: a walk's step speeds all within ``IDENTICAL_SPEEDS`` of each other;
- ``steady_com_height``, ``steady_pitch``: a log's CoM height or trunk pitch with a standard deviation under
  ``STEADY_COM_Z``, ``STEADY_PITCH``;
- ``steady_com_speed``: a log's CoM speed over 20 ms that hardly varies within its steps (``STEADY_COM_SPEED``);
- ``far_fall``: a fall farther than simulated runs get on the trial's profile (``FAR_FACTOR``, ``GAIT_SPEED``,
  ``FAR_REACH``).

The floors come from simulations (``benchmarks/plausibility_floors.py``: 5-D and 9-D Sobol controllers on
several profiles, nominal and perturbed robots, and CMA-ES runs from the defaults); each sits several times
beyond anything the simulator produced, so a genuine run is rarely flagged, and a flag costs an operator's look.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from dogbo_sim.gait import MIN_STEP_DURATION, MIN_WALK_STEPS, STALL_TIME, WINDOW, GaitLog, GaitRecord
from dogbo_sim.profiles import SpeedProfile

from dogbo.core.errors import ServiceError, invalid
from dogbo.trials.models import Trial

# --- what the robot can do: refused beyond ---------------------------------------------------------------------
# ATRIAS's top speed, m/s, with margin. The hardware's motor output speed limit, 7.88 rad/s (reference/atrias.md),
# swings a leg at most that fast, which carries the hip over a 0.95 m leg at about 7.5 m/s: beyond that no body
# speed is possible. What the robot does is far less: profiles ask at most 3 m/s (dogbo_sim.profiles.MAX_SPEED), and
# the fastest CoM speed over 1 ms in 1,722 simulated runs (benchmarks/plausibility_floors.py: 5-D and 9-D
# controllers, profiles from -0.2 to 1.0 m/s, nominal and perturbed robots, falls included) was 4.1 m/s. 5 m/s lies
# between: above anything seen, below what the motors allow.
TOP_SPEED = 5.0
# m: how far a fallen robot's CoM may land from where it was, beyond walking (about its height above the ground).
FALL_REACH = 1.0
# m: what two log samples may disagree beyond TOP_SPEED x their time apart: a hundred times the sensor noise's
# standard deviation (2e-4 m, reference/atrias.md) and two thousand times the CSV's 5-decimal rounding: a glitch of
# a sample or two passes, a jump of metres does not.
POSITION_TOLERANCE = 0.02
# A walk must cover most of the trial (or the profile's last step): a log of 1 ms, or a summary of one step, would
# otherwise be a walk with no speed error, the best cost there is. Any log covers at least MIN_SECONDS (the robot
# standing up and falling takes longer). A summary has no clock: its steps cover at most STALL_TIME each (a longer
# one is a stall, a fall, by the step rule of dogbo_sim.gait).
COVER_SHARE = 0.9
MIN_SECONDS = 0.5

# --- what no simulated gait looks like: flagged ----------------------------------------------------------------
# m/s, RMS over a walk's steps of its speed against the target. The best of 382 simulated walkers: 0.018 (slow
# profiles; about 0.1 at 0.4 m/s, whose first step, from rest, alone costs about 0.3 m/s), and CMA-ES's best of 250
# runs of the 9-D space from its defaults: 0.11 on 0.4x10, 0.066 on 0.4x30. About a quarter of the best of all.
TRACKING_FLOOR = 0.005
# m/s: step speeds this close to each other (fastest - slowest) are one number typed again (simulated walkers: at
# least 0.015 apart).
IDENTICAL_SPEEDS = 1e-4
# m and rad, standard deviation over the log: simulated walkers sway at least 5 mm and 0.007 rad; the sensors' noise
# alone is 0.2 mm (reference/atrias.md).
STEADY_COM_Z = 5e-4
STEADY_PITCH = 1e-3
# m/s: standard deviation, within a step, of the CoM speed over 20 ms (the step windows of dogbo_sim.gait), the
# median over the steps. A walking body speeds up and slows down each step: simulated, at least 0.007 m/s; a CoM
# written at a constant speed per step varies only by the CSV's rounding (about 2.5e-4 m/s).
STEADY_COM_SPEED = 2e-3
# A fall farther than FAR_FACTOR x the profile's fastest target x the trial's seconds (and than GAIT_SPEED x the
# seconds) + FAR_REACH: simulated runs went at most 3.05 times the target's distance (0.4 m/s over 6 s: 7.3 m), at
# most 2.14 m/s on average, and 2.7 m stepping in place (a broader sample: 2.6 times, 5.6 m). A fall that far costs
# less than a walk would (100 - x_fall).
FAR_FACTOR = 4.0
GAIT_SPEED = 2.5
FAR_REACH = 5.0


def refused(rule: str, message: str) -> ServiceError:
    """The 422 of a physical rule: its message starts with the rule's name."""
    return invalid(f"rule {rule}: {message}", rule=rule)


def _flag(rule: str, message: str) -> dict[str, str]:
    return {"rule": rule, "message": message}


# --- the rules ---------------------------------------------------------------------------------------------------

def fall_reach(seconds: float) -> float:
    """The farthest, either way, a fall may lie from the start on a trial of ``seconds``, m."""
    return TOP_SPEED * seconds + FALL_REACH


def check_fall(x_fall: float, seconds: float) -> None:
    reach = fall_reach(seconds)
    if not abs(x_fall) <= reach:
        raise refused("fall_reach", f"x_fall = {x_fall:g} m is farther than the robot can go in this trial: at most "
                      f"{reach:g} m either way (its top speed {TOP_SPEED:g} m/s for the trial's {seconds:g} s, plus "
                      f"{FALL_REACH:g} m to fall over); send the distance walked before the fall, in metres")


def check_step_speeds(step_speeds: Sequence[float], seconds: float) -> None:
    for i, v in enumerate(step_speeds):
        if abs(v) > TOP_SPEED:
            raise refused("step_speed", f"step_speeds[{i}] = {v:g} m/s is faster than the robot's top speed "
                          f"{TOP_SPEED:g} m/s")
    most = math.floor(seconds / MIN_STEP_DURATION + 1e-9) + 1
    if len(step_speeds) > most:
        raise refused("step_count", f"{len(step_speeds)} steps do not fit in this trial's {seconds:g} s: a step "
                      f"lasts at least {MIN_STEP_DURATION:g} s, so at most {most}")


def check_covers(fell: bool, steps: int, span: float, profile: str, seconds: float, what: str) -> None:
    """A run that does not fall covers the profile's steps or ``COVER_SHARE`` of the trial (``span``: the seconds
    it covers, at most)."""
    total = SpeedProfile.parse(profile).total_steps
    if fell or span >= COVER_SHARE * seconds or (total is not None and steps >= total):
        return
    raise refused("covers_trial", f"{what} covers {span:.3g} s of this trial's {seconds:g} s and shows no fall; a "
                  f"run that does not fall must cover at least {COVER_SHARE:.0%} of the trial"
                  f"{f' or its profile of {total} steps' if total is not None else ''}: send the whole run, or "
                  "fell=true if the robot fell")


def check_summary(fell: bool, x_fall: float | None, step_speeds: Sequence[float], profile: str,
                  seconds: float) -> None:
    """A summary's physical rules (a fall's distance; a walk's steps and their speeds)."""
    if fell and x_fall is not None:
        check_fall(x_fall, seconds)
    check_step_speeds(step_speeds, seconds)
    if fell:
        return
    n = len(step_speeds)
    total = SpeedProfile.parse(profile).total_steps
    check_covers(False, n, n * STALL_TIME, profile, seconds,
                 f"a walk of {n} step{'s' if n != 1 else ''} (each at most {STALL_TIME:g} s: a longer one is a stall)")
    if n < MIN_WALK_STEPS and n != total:
        raise refused("walk_steps", f"a walk of {n} step{'s' if n != 1 else ''}: a walk takes at least "
                      f"{MIN_WALK_STEPS} steps (or all its profile's); fewer is a fall: send fell=true and x_fall")


def check_log(log: GaitLog, record: GaitRecord, profile: str, seconds: float) -> None:
    """A robot log's physical rules: long enough, covering the trial unless it falls, and a body no faster than
    the robot."""
    span = log.t[-1] - log.t[0]
    if span < MIN_SECONDS:
        raise refused("covers_trial", f"the log covers {span:.3g} s; a run's log covers at least {MIN_SECONDS:g} s "
                      "(upload the whole run)")
    check_body_speed(log)
    check_covers(record.fell, len(record.steps), span, profile, seconds, "the log")


def check_body_speed(log: GaitLog) -> None:
    """Between any two samples i < j: |com_x[j] - com_x[i]| <= TOP_SPEED (t[j] - t[i]) + POSITION_TOLERANCE.
    In O(n): with u = x - TOP_SPEED t the forward bound is u[j] - min(u[:j]) <= tolerance, and with
    w = x + TOP_SPEED t the backward one max(w[:j]) - w[j] <= tolerance."""
    t = np.asarray(log.t, dtype=float)
    x = np.asarray(log.com_x, dtype=float)
    if len(t) < 2:
        return
    u, w = x - TOP_SPEED * t, x + TOP_SPEED * t
    ahead = u[1:] - np.minimum.accumulate(u[:-1])
    behind = np.maximum.accumulate(w[:-1]) - w[1:]
    excess = np.maximum(ahead, behind)
    over = np.flatnonzero(excess > POSITION_TOLERANCE)
    if not len(over):
        return
    j = int(over[0]) + 1
    # The sample it moved from: the earlier one that makes the bound fail the most.
    i = int(np.argmin(u[:j])) if ahead[j - 1] >= behind[j - 1] else int(np.argmax(w[:j]))
    dx, dt = x[j] - x[i], t[j] - t[i]
    raise refused("body_speed", f"the log's com_x moves {dx:+.4g} m in {dt:.4g} s from sample {i} (t = {t[i]:g} s) "
                  f"to sample {j} (t = {t[j]:g} s, line {j + 2}): {abs(dx) / dt:.3g} m/s, beyond the robot's top "
                  f"speed {TOP_SPEED:g} m/s (with {POSITION_TOLERANCE:g} m for sensor noise)")


# --- the flags ---------------------------------------------------------------------------------------------------

def walk_flags(step_speeds: Sequence[float], targets: Sequence[float]) -> list[dict[str, str]]:
    """A walk's step speeds that track too well, or are one number repeated."""
    flags = []
    n = len(step_speeds)
    if not n:
        return flags
    rms = math.sqrt(sum((v - t) ** 2 for v, t in zip(step_speeds, targets, strict=True)) / n)
    if rms < TRACKING_FLOOR:
        flags.append(_flag("speed_tracking", f"the {n} steps track the target speed within {rms:.2g} m/s (RMS); no "
                           f"simulated controller comes within {TRACKING_FLOOR:g} m/s (the best: 0.018)"))
    if n >= MIN_WALK_STEPS and max(step_speeds) - min(step_speeds) < IDENTICAL_SPEEDS:
        flags.append(_flag("identical_step_speeds", f"all {n} step speeds are {step_speeds[0]:g} m/s; a walking "
                           "robot's steps differ"))
    return flags


def fall_flags(x_fall: float | None, profile: str, seconds: float) -> list[dict[str, str]]:
    if x_fall is None:
        return []
    fastest = max(abs(speed) for speed, _ in SpeedProfile.parse(profile).segments)
    far = min(FAR_FACTOR * fastest, GAIT_SPEED) * seconds + FAR_REACH
    if x_fall <= far:
        return []
    return [_flag("far_fall", f"the fall at {x_fall:g} m lies farther than simulated runs get on this trial (at most "
                  f"{far:g} m: {FAR_FACTOR:g} x its fastest target {fastest:g} m/s, at most {GAIT_SPEED:g} m/s, "
                  f"over {seconds:g} s, plus {FAR_REACH:g} m); its cost {100 - x_fall:g} would beat walks")]


def summary_flags(fell: bool, x_fall: float | None, step_speeds: Sequence[float], profile: str,
                  seconds: float) -> list[dict[str, str]]:
    if fell:
        return fall_flags(x_fall, profile, seconds)
    parsed = SpeedProfile.parse(profile)
    return walk_flags(step_speeds, [parsed.target(i) for i in range(len(step_speeds))])


def log_flags(log: GaitLog, record: GaitRecord, profile: str, seconds: float) -> list[dict[str, str]]:
    """A log whose signals are too steady for a walking body, or whose walk tracks too well."""
    flags = []
    z, pitch = np.asarray(log.com_z, dtype=float), np.asarray(log.pitch, dtype=float)
    if float(z.std()) < STEADY_COM_Z:
        flags.append(_flag("steady_com_height", f"com_z varies by {z.std():.2g} m (standard deviation) over the log; "
                           f"a walking body sways more than {STEADY_COM_Z:g} m (simulated: at least 0.005)"))
    if float(pitch.std()) < STEADY_PITCH:
        flags.append(_flag("steady_pitch", f"pitch varies by {pitch.std():.2g} rad (standard deviation) over the log; "
                           f"a walking trunk pitches more than {STEADY_PITCH:g} rad (simulated: at least 0.007)"))
    spread = com_speed_spread(log, record)
    if spread is not None and spread < STEADY_COM_SPEED:
        flags.append(_flag("steady_com_speed", f"within its steps the CoM moves at a constant speed (its 20 ms speed "
                           f"varies by {spread:.2g} m/s, the median over the steps); a walking body speeds up and "
                           f"slows down each step by more than {STEADY_COM_SPEED:g} m/s (simulated: at least 0.007)"))
    if record.fell:
        flags += fall_flags(record.x_fall, profile, seconds)
    else:
        flags += walk_flags([s.speed for s in record.steps], [s.target_speed for s in record.steps])
    return flags


def com_speed_spread(log: GaitLog, record: GaitRecord) -> float | None:
    """The median over the steps of the standard deviation of the CoM's speed over ``WINDOW`` (20 ms) within the
    step; None without a step long enough to tell."""
    t, x = np.asarray(log.t, dtype=float), np.asarray(log.com_x, dtype=float)
    k = max(1, round(WINDOW * (len(t) - 1) / (t[-1] - t[0])))
    spreads = []
    for step in record.steps:
        i0, i1 = np.searchsorted(t, [step.start, step.end])
        if i1 - i0 <= 2 * k:
            continue
        ts, xs = t[i0:i1 + 1], x[i0:i1 + 1]
        spreads.append(float(np.std((xs[k:] - xs[:-k]) / (ts[k:] - ts[:-k]))))
    return float(np.median(spreads)) if spreads else None


# --- what a result stores --------------------------------------------------------------------------------------

def flag_values(trial: Trial, flags: list[dict[str, str]]) -> dict[str, Any]:
    """The trial's flags and exclusion with a new result. A flagged result is held out (excluded, by the server:
    ``exclusion_by`` None) until an operator includes it; an operator's inclusion was of the result it saw, so a
    flagged correction is held out again, while an operator's exclusion stands whatever comes. An unflagged result
    lifts the server's hold of an earlier one."""
    if flags:
        if trial.excluded and trial.exclusion_by is not None:
            return {"flags": flags}
        rules = ", ".join(f["rule"] for f in flags)
        return {"flags": flags, "excluded": True, "exclusion_by": None,
                "exclusion_reason": f"held out: the result is flagged ({rules}); an operator includes it in the "
                                    "model once the run is checked"}
    values: dict[str, Any] = {"flags": []}
    if trial.excluded and trial.exclusion_by is None:
        values.update(excluded=False, exclusion_reason=None)
    return values


def summary_values(trial: Trial, profile: str, seconds: float, fell: bool, x_fall: float | None,
                   step_speeds: Sequence[float]) -> dict[str, Any]:
    """A summary's (or an abort's, scored as a fall) rules, 422 on the first broken; else its flag values."""
    check_summary(fell, x_fall, step_speeds, profile, seconds)
    return flag_values(trial, summary_flags(fell, x_fall, step_speeds, profile, seconds))


def log_values(trial: Trial, log: GaitLog, record: GaitRecord, profile: str, seconds: float) -> dict[str, Any]:
    """A robot log's rules, 422 on the first broken; else its flag values."""
    check_log(log, record, profile, seconds)
    return flag_values(trial, log_flags(log, record, profile, seconds))
