"""The robot log format, for the API docs (the text lives in ``dogbo.trials.robot_logs``)."""

from dogbo.trials import robot_logs

ROBOT_LOG_DOC = robot_logs.__doc__ or ""
