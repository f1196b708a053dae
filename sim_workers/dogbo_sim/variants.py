"""Model variants: everything that may differ between the nominal simulator and "the robot".

A variant is a small, JSON-serializable description. The nominal model is ``ModelVariant()``; the
paper's stand-in robots ("masses and inertia perturbed randomly by up to 15%") come from
``ModelVariant.perturbed(seed)``.
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from dogbo_sim.fields import MAX_JSON_INT


class InitialOffsets(BaseModel):
    """Offsets added to the nominal initial state (metres, radians, m/s)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    hip_height: float = Field(0.0, ge=-0.1, le=0.1)
    pitch: float = Field(0.0, ge=-0.3, le=0.3)
    forward_speed: float = Field(0.0, ge=-1.0, le=1.0)


class ModelVariant(BaseModel):
    """Scale factors and settings applied on top of the nominal ATRIAS parameters."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    torso_mass_scale: float = Field(1.0, gt=0.3, lt=3.0)
    leg_mass_scale: float = Field(1.0, gt=0.3, lt=3.0)
    boom_mass_scale: float = Field(1.0, gt=0.3, lt=3.0)
    torso_inertia_scale: float = Field(1.0, gt=0.3, lt=3.0)
    sea_stiffness: float = Field(3500.0, gt=500.0, lt=20000.0, description="N m/rad")
    torque_limit: float = Field(699.0, gt=10.0, lt=2000.0, description="N m at the motor output")
    motor_speed_limit: float = Field(7.88, gt=1.0, lt=100.0, description="rad/s at the output")
    ground_friction: float = Field(0.85, gt=0.05, lt=3.0)
    sensor_noise_std: float = Field(0.0, ge=0.0, lt=0.05, description="rad or m, on measured joints")
    control_delay_ms: int = Field(0, ge=0, le=50)
    noise_seed: int = Field(0, ge=0, le=MAX_JSON_INT)
    initial: InitialOffsets = Field(default_factory=InitialOffsets)

    @classmethod
    def perturbed(cls, seed: int, fraction: float = 0.15) -> ModelVariant:
        """The paper's stand-in robot: torso, leg and boom masses and torso inertia each scaled by a
        factor drawn uniformly from [1 - fraction, 1 + fraction]."""
        rng = np.random.default_rng(seed)
        scales = rng.uniform(1.0 - fraction, 1.0 + fraction, size=4)
        return cls(
            torso_mass_scale=float(scales[0]),
            leg_mass_scale=float(scales[1]),
            boom_mass_scale=float(scales[2]),
            torso_inertia_scale=float(scales[3]),
            noise_seed=seed,
        )

    @property
    def is_nominal(self) -> bool:
        return self == ModelVariant()
