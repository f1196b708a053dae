"""The study table. Its class lives below the trials domain, in ``dogbo.trials.study`` (trials read a study's
settings; ``dogbo.studies`` imports ``dogbo.trials``, never the other way round), and is named here too."""

from __future__ import annotations

from dogbo.trials.study import Study

__all__ = ["Study"]
