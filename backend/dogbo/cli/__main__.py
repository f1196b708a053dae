"""``python -m dogbo.cli``: the ``dogbo`` command."""

from dogbo.cli.main import app

app()
