"""The robot log format, for the API docs (the text lives in ``dogbo.robot.logs``)."""

from dogbo.robot import logs

ROBOT_LOG_DOC = logs.__doc__ or ""
