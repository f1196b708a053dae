from __future__ import annotations

import math
from typing import Annotated, Literal

from dogbo_sim.costs import COST_KINDS, CostKind
from dogbo_sim.fields import ProfileText, Seconds, SpaceName
from dogbo_sim.neighbourhood import DEFAULT_EVALUATIONS
from dogbo_sim.spaces import get_space
from dogbo_sim.variants import ModelVariant
from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema, field_validator, model_validator

from dogbo.core.bounds import INPUT, MAX_INT, Seed, UtcDateTime, Version
from dogbo.grids.schemas import GridCreate
from dogbo.proposers.kernels import ACQUISITIONS, HYPER_POLICIES, KERNELS
from dogbo.statuses import StudyStatus
from dogbo.trials.log_formats.check import LogCheck
from dogbo.trials.log_formats.mapping import LogMapping

DEFAULT_FALL_RISK = 0.1
FALL_RISK_HELP = (
    "the predicted fall probability a proposal may carry (the walk model, proposers.walk_model): 0.1 offers only "
    "controllers at least 90% likely to walk on this robot, unless none is left, and then the card says so; "
    "1: no limit")
FallRisk = Annotated[float, Field(gt=0.0, le=1.0, description=FALL_RISK_HELP)]


class HardwareRobot(BaseModel):
    model_config = INPUT
    kind: Literal["hardware"] = "hardware"


class StandInRobot(BaseModel):
    """The stand-in robot: a simulator variant (e.g. the paper's perturbed masses) plays the robot."""

    model_config = INPUT
    kind: Literal["stand-in"] = "stand-in"
    variant: ModelVariant | None = None
    perturbed_seed: Seed | None = Field(None, description="use ModelVariant.perturbed(seed) instead")

    @model_validator(mode="after")
    def _resolve(self) -> StandInRobot:
        if self.variant is None:
            self.variant = ModelVariant.perturbed(self.perturbed_seed) if self.perturbed_seed is not None else (
                ModelVariant())
        return self


# A study keeps its robot as created (``StudyCreate.robot``, the stand-in's variant resolved): a stored dict, with the
# create spec's schema.
RobotDict = Annotated[dict, WithJsonSchema({"oneOf": [{"$ref": "#/components/schemas/HardwareRobot"},
                                                      {"$ref": "#/components/schemas/StandInRobot"}]})]


# A line for each choice of the study form that is not a number (GET /spaces "choices"), from their registries.
CHOICE_HELP: dict[str, dict[str, str]] = {
    "kernel": {name: k.help for name, k in KERNELS.items()}, "acquisition": ACQUISITIONS,
    "hyper_policy": HYPER_POLICIES, "cost_kind": COST_KINDS,
}
Acquisition = Literal[tuple(ACQUISITIONS)]  # type: ignore[valid-type]
HyperPolicy = Literal[tuple(HYPER_POLICIES)]  # type: ignore[valid-type]


class StudyCreate(BaseModel):
    model_config = INPUT

    name: str = Field(min_length=1, max_length=200)
    space: SpaceName = Field(examples=["raibert5d"])
    safe_lower: list[float] | None = Field(None, description="defaults to the space's lower bounds")
    safe_upper: list[float] | None = Field(None, description="defaults to the space's upper bounds")
    profile: ProfileText = Field("paper5d", description="speed profile of the hardware trials")
    seconds: Seconds = Field(30.0, le=120, description="time limit of a trial (at least one control tick)")
    cost_kind: CostKind = "hardware"
    kernel: str = Field("dog_cost", description=f"{' | '.join(KERNELS)} (GET /spaces \"choices\" says what "
                        "each compares; the default, dog_cost: phi plus the grid's tracking and transport, and the "
                        "parameters)")
    acquisition: Acquisition = "log_ei"
    hyper_policy: HyperPolicy = "gated"
    hyper_threshold: float = Field(50.0, gt=0)
    initial_random: int = Field(0, ge=0, le=100, description="random first trials; 0: with no known controller "
                                "the first trial is the grid's best-phi point in the safe box")
    baselines: list[Literal["default"] | list[float]] = Field(
        [], max_length=10, description="known controllers to run first, as trials #1, #2, ...: 'default' (the "
        "space's hand-tuned defaults) or a parameter vector; each is approved, run and scored like any trial, "
        "and the optimizer's first observations. No proposal is made while one is unscored.")
    neighbourhood: int = Field(DEFAULT_EVALUATIONS, ge=0, le=1000, description=(
        "simulations of the search around each baseline (CMA-ES from it on the trial's own run, nominal model): "
        "the simulator's improvements on a known controller, proposed before the grid while the robot's "
        "scores say they pay; 0: none"))
    seed: Seed = 0
    grid_id: int | None = Field(None, ge=1, le=MAX_INT, description="an existing grid of the same space")
    grid: GridCreate | None = Field(None, description="or build a new grid for this study")
    robot: HardwareRobot | StandInRobot = Field(default_factory=HardwareRobot, discriminator="kind")
    trial_budget: int = Field(20, ge=1, le=10_000)
    fall_risk: FallRisk = DEFAULT_FALL_RISK

    @field_validator("kernel")
    @classmethod
    def _kernel(cls, v: str) -> str:
        if v not in KERNELS:
            raise ValueError(f"unknown kernel {v!r}; known: {', '.join(KERNELS)}")
        return v

    @model_validator(mode="after")
    def _box_and_grid(self) -> StudyCreate:
        space = get_space(self.space)
        lower = self.safe_lower if self.safe_lower is not None else list(space.lower)
        upper = self.safe_upper if self.safe_upper is not None else list(space.upper)
        for label, box in (("safe_lower", lower), ("safe_upper", upper)):
            if len(box) != space.dim:
                raise ValueError(f"{label} needs {space.dim} values ({', '.join(space.names)}), got {len(box)}")
            for p, v in zip(space.parameters, box, strict=True):
                if not math.isfinite(v):
                    raise ValueError(f"{label} for {p.name!r} must be finite, got {v}")
                if v < p.low or v > p.high:
                    raise ValueError(f"{label} for {p.name!r} = {v} is outside the space's bounds [{p.low}, {p.high}]")
        for p, lo, hi in zip(space.parameters, lower, upper, strict=True):
            if lo >= hi:
                raise ValueError(f"safe box for {p.name!r} is empty: lower {lo} >= upper {hi}")
        self.safe_lower, self.safe_upper = [float(v) for v in lower], [float(v) for v in upper]
        for i, b in enumerate(self.baselines):
            values = space.defaults if b == "default" else b
            where = "the space's defaults" if b == "default" else f"baselines[{i}]"
            try:
                values = space.validate(values)
            except ValueError as exc:
                raise ValueError(f"baselines[{i}]: {exc}") from None
            for p, v, lo, hi in zip(space.parameters, values, lower, upper, strict=True):
                if v < lo or v > hi:
                    raise ValueError(f"{where}: {p.name!r} = {v} is outside the safe box [{lo}, {hi}]; widen the "
                                     "box or change the baseline")
        if self.grid_id is not None and self.grid is not None:
            raise ValueError("give either grid_id (an existing grid) or grid (a new one), not both")
        if self.grid is not None and self.grid.space != self.space:
            raise ValueError(f"the grid's space {self.grid.space!r} differs from the study's {self.space!r}")
        return self


class StudyOut(BaseModel):
    model_config = ConfigDict(from_attributes=True, json_schema_serialization_defaults_required=True)

    id: int
    name: str
    space: str
    parameter_names: list[str]
    safe_lower: list[float]
    safe_upper: list[float]
    profile: str
    seconds: float
    cost_kind: str
    kernel: str
    acquisition: str
    hyper_policy: str
    hyper_threshold: float
    initial_random: int
    neighbourhood: int
    fall_risk: float = Field(DEFAULT_FALL_RISK, description=FALL_RISK_HELP)
    seed: int
    grid_id: int | None
    robot: RobotDict
    trial_budget: int
    status: StudyStatus
    created_at: UtcDateTime
    version: int
    trial_counts: dict[str, int] = {}
    best_cost: float | None = None


class FallRiskChange(BaseModel):
    model_config = INPUT
    fall_risk: FallRisk
    version: Version


class StudyStatusChange(BaseModel):
    model_config = INPUT
    status: StudyStatus = Field(description="active | paused | done | archived (hidden from the default list)")
    version: Version


class StudyCopy(BaseModel):
    """A new study with another study's settings: space, safe box, profile, length, cost, kernel and its
    settings, seed, grid (the same one, not rebuilt), robot, budget and known controllers; no trials."""

    model_config = INPUT
    name: str = Field(min_length=1, max_length=200, description="the new study's name (names are unique)")


class LogMappingOut(BaseModel):
    study_id: int
    mapping: LogMapping = Field(description="where each scored column is in the robot's bags and .mat files")
    default: bool = Field(description="the study has no mapping of its own: the layout 'dogbo sim --log' writes")
    version: int = Field(description="the study's version (a change sends it back)")
    check: LogCheck | None = Field(None, description="what the mapping found in the sample log sent with it")
