"""Previews: a full-length simulation of each proposal on the nominal model, trajectory kept; for a trial
off the grid (manual, baseline), also its grid row: the grid's own simulation of its parameters."""

from __future__ import annotations

from pathlib import Path

from dogbo_sim.contract import JobResult
from dogbo_sim.preview import PreviewJob, PreviewOutcome
from sqlalchemy.orm import Session

from dogbo.core import files
from dogbo.grids.models import Grid
from dogbo.jobs.models import SimJob
from dogbo.proposers.walk_model import fold_preview
from dogbo.statuses import PreviewStatus
from dogbo.trials.models import Trial
from dogbo.trials.specs import REPLAY_HZ, grid_window_spec, trial_spec
from dogbo.trials.study import Study
from dogbo.trials.withdrawal import withdraw_if_unsafe

KIND = "preview"  # its SimJob kind


def preview_job(session: Session, study: Study, trial: Trial) -> PreviewJob:
    grid = session.get(Grid, study.grid_id) if study.grid_id is not None else None
    window = None
    if trial.grid_index is None and trial.grid_row is None and grid is not None:
        window = grid_window_spec(study, grid, trial.params)
    # A robust preview (the trial's run on the table's variants too) where the walk model will fold it in: a
    # proposal whose card waits for its preview, on a robust table. A neighbour's card already holds those runs.
    walk = (trial.proposal or {}).get("walk")
    robust = grid is not None and grid.variants > 0 and walk is not None and walk.get("preview") is None
    return PreviewJob(preview=trial_spec(study, trial.params, trajectory_hz=REPLAY_HZ), grid_window=window,
                      variants=grid.variants if robust else 0, variants_seed=grid.seed if robust else 0)


def spec_json(session: Session, job: SimJob) -> str:
    """A preview job's spec JSON, from its trial."""
    trial = session.get(Trial, job.trial_id)
    return preview_job(session, session.get(Study, trial.study_id), trial).model_dump_json()


def summary(result: JobResult, cost_kind: str) -> dict:
    rec = result.record
    return {
        "walked": not rec.fell,
        "fell": rec.fell,
        "fall_time": rec.fall_time,
        "x_fall": rec.x_fall,
        "distance": rec.distance,
        "duration": rec.duration,
        "end_reason": rec.end_reason,
        "steps": len(rec.steps),
        "step_speeds": [s.speed for s in rec.steps],
        "target_speeds": [s.target_speed for s in rec.steps],
        "phi": result.dog.phi,
        "cost": result.costs.of_kind(cost_kind),
    }


def store(session: Session, data_dir: Path, job: SimJob, result_json: str) -> None:
    trial = session.get(Trial, job.trial_id)
    study = session.get(Study, trial.study_id)
    outcome = PreviewOutcome.model_validate_json(result_json)
    result = outcome.preview
    path = data_dir / "previews" / f"trial_{trial.id}.json"
    with files.written_whole(path) as tmp:
        tmp.write_text(result.model_dump_json())
    if outcome.grid_row is not None:  # off the grid: its own grid-window phi is its phi_sim
        trial.grid_row = outcome.grid_row
        trial.proposal = {**trial.proposal, "phi_sim": outcome.grid_row["phi"]}
    runs = [not result.record.fell, *outcome.variants_walked]
    walk = trial.proposal.get("walk")
    if walk and walk.get("preview") is None:  # the preview's runs at the point (walk_model.fold_preview)
        trial.proposal = {**trial.proposal, "walk": fold_preview(walk, runs)}
    trial.preview = {**summary(result, study.cost_kind), "runs": {"walked": sum(runs), "of": len(runs)}}
    trial.preview_status = PreviewStatus.DONE
    trial.preview_path = files.stored(data_dir, path)
    withdraw_if_unsafe(session, study, trial)


def mark_failed(session: Session, job: SimJob, error: str) -> None:
    trial = session.get(Trial, job.trial_id)
    if trial is not None:
        trial.preview_status = PreviewStatus.FAILED
        trial.preview = {"error": error}
