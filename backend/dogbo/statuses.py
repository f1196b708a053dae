"""Every status list of the service (and what may propose a trial: ``TrialOrigin``), in one place: the database
stores these values, the API declares them (the UI's types are generated from the OpenAPI document:
``dogbo.openapi_ts``), and the code compares with them. Each is a ``StrEnum``, so a member equals its stored
string."""

from __future__ import annotations

from enum import StrEnum


class StudyStatus(StrEnum):
    """active: proposes; paused, done: no proposals, no new trials; archived: as done, and left out of the
    default study list. Any of them can be set again."""

    ACTIVE = "active"
    PAUSED = "paused"
    DONE = "done"
    ARCHIVED = "archived"


class GridStatus(StrEnum):
    BUILDING = "building"
    COMPLETE = "complete"
    FAILED = "failed"
    CANCELLED = "cancelled"


class ChunkStatus(StrEnum):
    PENDING = "pending"
    RUNNING = "running"
    DONE = "done"
    FAILED = "failed"
    CANCELLED = "cancelled"


class PreviewStatus(StrEnum):
    NONE = "none"
    PENDING = "pending"
    DONE = "done"
    FAILED = "failed"


class JobStatus(StrEnum):
    """A simulation job other than a grid chunk (``jobs.models.SimJob``: a preview, a neighbourhood search)."""

    PENDING = "pending"
    DONE = "done"
    FAILED = "failed"


class SearchStatus(StrEnum):
    """The neighbourhood search around a baseline trial as its proposal record shows it
    (``proposal["neighbourhood"]["status"]``, ``trials.neighbourhoods``): its job's status."""

    PENDING = "pending"
    DONE = "done"
    FAILED = "failed"


class TrialStatus(StrEnum):
    """The states of the trial state machine (``trials.lifecycle``)."""

    PROPOSED = "proposed"
    APPROVED = "approved"
    REJECTED = "rejected"
    RUNNING = "running"
    COMPLETED = "completed"
    ABORTED = "aborted"
    FAILED = "failed"


class TrialOrigin(StrEnum):
    """What proposed a trial: the grid's ranking before the model (grid), the kernel's acquisition (bo), its random
    initial trials (random), the simulator's search around a known controller (neighbourhood), the study's best
    walker run again (repeat: ``proposers.repeat``); or the operator: a known controller first (baseline), one by
    hand (manual)."""

    BASELINE = "baseline"
    GRID = "grid"
    RANDOM = "random"
    BO = "bo"
    MANUAL = "manual"
    NEIGHBOURHOOD = "neighbourhood"
    REPEAT = "repeat"


class TrialAction(StrEnum):
    """The moves of the trial state machine; which ones a state allows is ``trials.lifecycle.ACTIONS``."""

    APPROVE = "approve"
    REJECT = "reject"
    START = "start"
    ABORT = "abort"
    FAIL = "fail"
    RETRY = "retry"
    COMPLETE = "complete"
