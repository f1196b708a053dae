"""Previews: a full-length simulation of each proposal on the nominal model, trajectory kept."""

from __future__ import annotations

from pathlib import Path

from dogbo_sim.contract import JobResult, JobSpec
from sqlalchemy.orm import Session

from dogbo.core.db import utcnow
from dogbo.jobs.models import SimJob
from dogbo.studies.models import Study
from dogbo.trials.models import Trial

PREVIEW_HZ = 50.0


def preview_spec(study: Study, params: list[float]) -> JobSpec:
    return JobSpec(space=study.space, params=params, profile=study.profile, seconds=study.seconds,
                   trajectory_hz=PREVIEW_HZ)


def spec_json_for_job(session: Session, job_id: int) -> str:
    job = session.get(SimJob, job_id)
    trial = session.get(Trial, job.trial_id)
    study = session.get(Study, trial.study_id)
    return preview_spec(study, trial.params).model_dump_json()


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
        "cost": result.costs.simulation if cost_kind == "simulation" else result.costs.hardware,
    }


def store(session: Session, data_dir: Path, job: SimJob, result_json: str) -> None:
    trial = session.get(Trial, job.trial_id)
    study = session.get(Study, trial.study_id)
    result = JobResult.model_validate_json(result_json)
    folder = data_dir / "previews"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"trial_{trial.id}.json"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(result_json)
    tmp.replace(path)
    trial.preview, trial.preview_path, trial.preview_status = summary(result, study.cost_kind), str(path), "done"
    job.status, job.finished_at = "done", utcnow()


def mark_failed(session: Session, job: SimJob, error: str) -> None:
    trial = session.get(Trial, job.trial_id)
    if trial is not None:
        trial.preview_status = "failed"
        trial.preview = {"error": error}
