"""A study's trials as CSV (one row per trial, one column per parameter) or JSON (the full records).

phi, here as on the study page and in the JSON, is always the raw Determinants-of-Gait score, each value named by
its window (``trials.phis``). Parameters are in the space's units (``GET /spaces``: ``units``).
"""

from __future__ import annotations

import csv
import io
import json

from dogbo_sim.spaces import get_space
from sqlalchemy import select
from sqlalchemy.orm import Session

from dogbo.trials.models import Trial
from dogbo.trials.phis import phis
from dogbo.trials.schemas import TrialOut
from dogbo.trials.study import Study

CSV_FIELDS = ("number", "status", "origin", "grid_index", "cost", "fell", "x_fall", "phi_sim", "phi_hw",
              "phi_hw_comparable", "preview_phi", "predicted_cost", "predicted_std", "result_source", "approved_by",
              "operator", "reason", "created_at", "completed_at", "notes")


def _trials(session: Session, study: Study) -> list[Trial]:
    return list(session.scalars(select(Trial).where(Trial.study_id == study.id).order_by(Trial.number)))


def as_json(session: Session, study: Study, trial_out: object) -> str:
    return json.dumps([trial_out(session, t).model_dump(mode="json") for t in _trials(session, study)])


def as_csv(session: Session, study: Study) -> str:
    names = get_space(study.space).names
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow([*CSV_FIELDS[:4], *names, *CSV_FIELDS[4:]])
    for t in _trials(session, study):
        row = TrialOut.model_validate(t)
        values = {**phis(t.proposal, t.preview, t.phi_hw, t.phi_hw_window), "predicted_cost": t.proposal.get("mean"),
                  "predicted_std": t.proposal.get("std")}
        cells = [values[f] if f in values else getattr(row, f) for f in CSV_FIELDS]
        writer.writerow([*cells[:4], *t.params, *cells[4:]])
    return out.getvalue()
