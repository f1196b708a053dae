from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, WithJsonSchema, computed_field, field_validator, model_validator

from dogbo.core.bounds import INPUT, UtcDateTime, Version
from dogbo.statuses import PreviewStatus, TrialAction, TrialOrigin, TrialStatus
from dogbo.trials.lifecycle import allowed_actions

MAX_STEPS = 10_000


class ProposeRequest(BaseModel):
    model_config = INPUT
    count: int = Field(1, ge=1, le=20, description="batch size: proposals made together, each seeing the others")


class ManualTrialCreate(BaseModel):
    # Non-finite values pass here so that the space's check names the parameter ("'T' must be finite").
    model_config = ConfigDict(extra="forbid")
    params: list[float] = Field(description="controller parameters in the study space's order")
    notes: str = Field("", max_length=10_000)


class Versioned(BaseModel):
    model_config = INPUT
    version: Version = Field(description="the trial version you saw; a stale one gets 409")


class ReasonAction(Versioned):
    reason: str = Field(min_length=1, max_length=2000)


class AbortAction(ReasonAction):
    outcome: Literal["fall", "abandoned"] = Field(description="score it as a fall, or abandon it unscored")
    x_fall: float | None = Field(None, description="distance walked before the fall, m (outcome fall)")

    @model_validator(mode="after")
    def _x_fall(self) -> AbortAction:
        if self.outcome == "fall" and self.x_fall is None:
            raise ValueError("an abort scored as a fall needs x_fall (the distance walked before the fall)")
        if self.x_fall is not None and not math.isfinite(self.x_fall):
            raise ValueError("x_fall must be finite")
        return self


class ResultSummary(Versioned):
    """A hardware trial's outcome as the robot-side runner or the operator saw it."""

    fell: bool
    x_fall: float | None = Field(None, ge=-100, le=1000, description="distance before the fall, m")
    step_speeds: list[float] = Field(default_factory=list, max_length=MAX_STEPS,
                                     description="mean forward speed of each step, m/s")
    notes: str | None = Field(None, max_length=10_000)

    @field_validator("step_speeds")
    @classmethod
    def _speeds(cls, v: list[float]) -> list[float]:
        for i, s in enumerate(v):
            if not math.isfinite(s) or abs(s) > 10:
                raise ValueError(f"step_speeds[{i}] = {s} is not a plausible speed (finite, |v| <= 10 m/s)")
        return v

    @model_validator(mode="after")
    def _fall(self) -> ResultSummary:
        if self.fell and self.x_fall is None:
            raise ValueError("a fall needs x_fall (the distance walked before the fall)")
        if not self.fell and not self.step_speeds:
            raise ValueError("a walk needs step_speeds (the mean speed of each step)")
        return self


class ExclusionUpdate(ReasonAction):
    """Exclude a scored trial from the model (and the best cost) without deleting it, or include it again."""

    excluded: bool = Field(description="true: the optimizer no longer learns from it; false: it counts again (a "
                                       "flagged result counts from then on)")


class TrialFlag(BaseModel):
    """Why a result that passed the physical rules looks unlike any simulated gait (``trials.plausibility``)."""

    rule: str = Field(description="which check: speed_tracking, identical_step_speeds, steady_com_height, "
                                  "steady_pitch, steady_com_speed or far_fall")
    message: str


class NotesUpdate(BaseModel):
    model_config = INPUT
    notes: str = Field(max_length=10_000)
    notes_version: Version = Field(description="the notes version you edited; a stale one gets 409")


class PreviewSummary(BaseModel):
    """A trial's simulated preview as its card shows it (``trials.previews.summary``): the run on the nominal model,
    with ``runs`` counting it and the table's variants; ``error`` alone when the simulation failed."""

    walked: bool | None = None
    fell: bool | None = None
    fall_time: float | None = None
    x_fall: float | None = None
    distance: float | None = None
    duration: float | None = None
    end_reason: str | None = None
    steps: int | None = None
    step_speeds: list[float] | None = None
    target_speeds: list[float] | None = None
    phi: float | None = None
    cost: float | None = None
    runs: dict[str, int] | None = Field(None, description="walked: of the runs on the model and its variants; of: "
                                                          "how many")
    error: str | None = None


# The trial keeps the preview as the simulation wrote it (a stored dict, listed without a re-encoding): its schema
# documents it for clients and the generated TypeScript.
PreviewDict = Annotated[dict | None, WithJsonSchema({"anyOf": [PreviewSummary.model_json_schema(), {"type": "null"}]})]


class TrialOut(BaseModel):
    model_config = ConfigDict(from_attributes=True)

    id: int
    study_id: int
    number: int
    params: list[float]
    grid_index: int | None
    origin: TrialOrigin
    status: TrialStatus
    proposal: dict
    preview_status: PreviewStatus
    preview: PreviewDict
    fell: bool | None
    x_fall: float | None
    step_speeds: list[float] | None
    cost: float | None
    phi_hw: float | None = Field(description="the robot's DoG score over the whole trial (from its log)")
    phi_hw_comparable: float | None = Field(
        None, description="the robot's DoG score on the grid's window (its first grid-seconds, scored as a run "
                          "of that length): comparable with phi_sim")
    grid_row: dict | None = Field(None, description="an off-grid trial's (baseline, manual) own simulation on the "
                                  "grid's spec: what the optimizer sees of it")
    result_source: str | None
    has_replay: bool = False
    reason: str | None
    abort_outcome: str | None
    flags: list[TrialFlag] = Field(default_factory=list, description=(
        "what about the result looks unlike any simulated gait; a flagged result is excluded until an operator "
        "includes it"))
    withdrawn: bool = Field(False, description=(
        "rejected by the server before approval (the reason says why): its simulated preview took its P(walk) "
        "under the study's fall risk (proposal.walk), or another trial takes its place (the best walker run again, "
        "or a likelier proposal of the same run of withdrawals offered again); it does not count against the trial "
        "budget"))
    excluded: bool = Field(False, description=(
        "left out of the model (the optimizer's observations) and of the best cost, the trial kept"))
    exclusion_reason: str | None = Field(None, description="why it is excluded, or why an operator included it")
    exclusion_by: str | None = Field(None, description=(
        "the operator who last set the exclusion; null: the server (a flagged result held out)"))
    notes: str
    notes_version: int
    operator: str | None
    approved_by: str | None
    created_at: UtcDateTime
    approved_at: UtcDateTime | None
    started_at: UtcDateTime | None
    completed_at: UtcDateTime | None
    version: int

    @computed_field(description="the actions the trial state machine allows from this status (the UI shows "
                    "these, within the caller's permissions: GET /me)")
    @property
    def actions(self) -> list[TrialAction]:
        return allowed_actions(self.status)


class TrialPage(BaseModel):
    total: int
    items: list[TrialOut]
