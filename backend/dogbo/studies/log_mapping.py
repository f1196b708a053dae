"""A study's log mapping (``trials.log_formats.mapping``): read, tried on a sample log, saved."""

from __future__ import annotations

from pydantic import ValidationError
from sqlalchemy.orm import Session

from dogbo.core.errors import invalid
from dogbo.studies import service
from dogbo.studies.models import Study
from dogbo.studies.schemas import LogMappingOut
from dogbo.trials.log_formats.check import LogCheck
from dogbo.trials.log_formats.mapping import LogMapping, study_mapping


def parse_mapping(text: str) -> LogMapping | None:
    """The mapping a form sends as JSON text; empty or ``null``: back to the default."""
    if text.strip() in ("", "null"):
        return None
    try:
        return LogMapping.model_validate_json(text)
    except ValidationError as exc:
        problems = ["{}: {}".format(".".join(str(p) for p in e["loc"]) or "mapping", e["msg"].removeprefix(
            "Value error, ")) for e in exc.errors()]
        raise invalid(f"the log mapping is not one: {'; '.join(problems)}", problems=problems) from None


def mapping_out(study: Study, check: LogCheck | None = None) -> LogMappingOut:
    return LogMappingOut(study_id=study.id, mapping=study_mapping(study.log_mapping),
                         default=study.log_mapping is None, version=study.version, check=check)


def set_mapping(session: Session, study_id: int, mapping: LogMapping | None, version: int, actor: str) -> Study:
    """Save it (audited, the study's version checked and raised); ``None`` returns the study to the default."""
    value = None if mapping is None else mapping.model_dump(mode="json", exclude_none=True)
    return service.set_setting(session, service.get_study(session, study_id), "log_mapping", value, version, actor)
