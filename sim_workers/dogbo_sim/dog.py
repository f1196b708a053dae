"""The Determinants-of-Gait score phi (paper section III-A; thresholds in ``reference/method.md``).

Per step (touch-down to touch-down; what a step is, and so that chatter is none, ``gait.StepCounter`` says):
M1 swing-leg retraction, 1 if the swing foot rose more than ``swing_rise`` above the stance foot;
M2 CoM height, 1 if |mean height over the step's first 20 ms - over its last 20 ms| < ``com_height``;
M3 trunk lean, 1 if the same first-versus-last difference of pitch is < ``trunk_lean``;
M4 speed, the step's mean forward CoM speed (not binary).
phi = sum over steps of (M1 + M2 + M3 + M4), times t_sim / t_max where t_sim is when a fall ended the
run (a run that did not fall counts as full length, also when its profile's steps ended it early).
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field

from dogbo_sim.gait import GaitRecord


class DogThresholds(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    swing_rise: float = Field(0.1, gt=0, description="M1, m")
    com_height: float = Field(0.025, gt=0, description="M2, m")
    trunk_lean: float = Field(0.01, gt=0, description="M3, rad")


class DogScore(BaseModel):
    model_config = ConfigDict(frozen=True)

    phi: float
    m1: float  # per-metric sums over the counted steps (before the time scaling)
    m2: float
    m3: float
    m4: float
    steps_counted: int
    time_fraction: float


def dog_score(record: GaitRecord, thresholds: DogThresholds | None = None) -> DogScore:
    th = thresholds or DogThresholds()
    m1 = m2 = m3 = m4 = 0.0
    counted = 0
    for s in record.steps:
        counted += 1
        m1 += 1.0 if s.swing_rise > th.swing_rise else 0.0
        m2 += 1.0 if abs(s.com_z_start - s.com_z_end) < th.com_height else 0.0
        m3 += 1.0 if abs(s.pitch_start - s.pitch_end) < th.trunk_lean else 0.0
        m4 += s.speed
    t_sim = record.fall_time if record.fell and record.fall_time is not None else record.t_max
    fraction = min(t_sim / record.t_max, 1.0) if record.t_max > 0 else 0.0
    total = m1 + m2 + m3 + m4
    return DogScore(phi=total * fraction, m1=m1, m2=m2, m3=m3, m4=m4, steps_counted=counted, time_fraction=fraction)
