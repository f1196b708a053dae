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


# What is uncertain about a real ATRIAS-like robot, as ranges around the nominal model (the robust DoG
# table's variants, ``uncertain_variants``). Masses and inertia: the paper's +-15%. SEA stiffness: +-15%, the
# spread of fibreglass leaf springs and their mounts. Motor torque limit: 60-100% of the nominal peak, since
# labs run the amplifiers below peak current to spare the motors and the limit sags with temperature and bus
# voltage. Ground friction: 0.5-1.0 (rubber feet on lab floors, mats and treadmill belts; nominal 0.85).
# Sensor noise: up to 3 mrad / 3 mm (white, per 1 kHz sample) on the measured joints and body state; at 5 mrad
# the lab's own controller falls on most seeds, which no lab would run. Control delay: up to 8 ms of
# sensing-to-torque latency (a real-time loop at 1 kHz plus an EtherCAT cycle or two).
UNCERTAIN_RANGES: dict[str, tuple[float, float]] = {
    "torso_mass_scale": (0.85, 1.15),
    "leg_mass_scale": (0.85, 1.15),
    "boom_mass_scale": (0.85, 1.15),
    "torso_inertia_scale": (0.85, 1.15),
    "sea_stiffness_scale": (0.85, 1.15),
    "torque_limit_scale": (0.6, 1.0),
    "ground_friction": (0.5, 1.0),
    "sensor_noise_std": (0.0, 0.003),
    "control_delay_ms": (0.0, 8.0),
}
# A second family, never used to tune anything: robots a lab may meet, unlike the model in every way at once
# (weaker motors, slipperier floors, noisy sensors, a longer loop), partly outside the table's ranges (delays
# up to 11 ms), yet robots on which a lab's own controller mostly walks, as on a lab's robot (with up to 4 mrad of
# noise and friction down to 0.45 the 9-D defaults fell on most of them: no lab would be tuning there), for
# held-out benchmarks.
UNLIKE_RANGES: dict[str, tuple[float, float]] = {
    **UNCERTAIN_RANGES,
    "torque_limit_scale": (0.6, 0.9),
    "ground_friction": (0.6, 0.9),
    "sensor_noise_std": (0.0002, 0.0012),
    "control_delay_ms": (2.0, 11.0),
}


def _from_unit(u: np.ndarray, ranges: dict[str, tuple[float, float]], noise_seed: int) -> ModelVariant:
    """A variant from one point of the unit cube, one coordinate per range (in ``ranges``' order)."""
    v = {name: lo + float(x) * (hi - lo) for x, (name, (lo, hi)) in zip(u, ranges.items(), strict=True)}
    nominal = ModelVariant()
    return ModelVariant(
        torso_mass_scale=v["torso_mass_scale"], leg_mass_scale=v["leg_mass_scale"],
        boom_mass_scale=v["boom_mass_scale"], torso_inertia_scale=v["torso_inertia_scale"],
        sea_stiffness=nominal.sea_stiffness * v["sea_stiffness_scale"],
        torque_limit=nominal.torque_limit * v["torque_limit_scale"], ground_friction=v["ground_friction"],
        sensor_noise_std=v["sensor_noise_std"], control_delay_ms=round(v["control_delay_ms"]), noise_seed=noise_seed)


def uncertain_variants(count: int, seed: int = 0) -> list[ModelVariant]:
    """``count`` model variants spread over ``UNCERTAIN_RANGES`` by a Latin hypercube (every range cut into
    ``count`` strata, each stratum used once), so that a handful of variants still spans every range. The
    same ``seed`` gives the same variants: every point of a table meets the same robots."""
    rng = np.random.default_rng([seed, 22])
    dims = len(UNCERTAIN_RANGES)
    strata = np.stack([rng.permutation(count) for _ in range(dims)], axis=1)
    u = (strata + rng.random((count, dims))) / count
    return [_from_unit(u[k], UNCERTAIN_RANGES, noise_seed=seed * 1000 + k) for k in range(count)]


def unlike_robot(seed: int) -> ModelVariant:
    """A robot of the held-out family (``UNLIKE_RANGES``), drawn uniformly."""
    rng = np.random.default_rng([seed, 23])
    return _from_unit(rng.random(len(UNLIKE_RANGES)), UNLIKE_RANGES, noise_seed=seed)
