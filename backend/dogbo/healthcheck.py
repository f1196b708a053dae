"""``python -m dogbo.healthcheck URL``: exit 0 when URL answers 200 within a few seconds, else 1 with the reason.

The containers' health checks (docker-compose.yml): the server's ``/api/v1/health`` and the Dask scheduler's
``/health``. The slim image has no curl, and this imports nothing heavy.
"""

from __future__ import annotations

import sys
import urllib.error
import urllib.request


def check(url: str, timeout: float = 5.0) -> str | None:
    """None when ``url`` answers 200; otherwise what went wrong."""
    try:
        with urllib.request.urlopen(url, timeout=timeout) as response:
            return None if response.status == 200 else f"{url} answered {response.status}"
    except urllib.error.HTTPError as exc:
        return f"{url} answered {exc.code}"
    except (urllib.error.URLError, OSError) as exc:
        return f"{url} is unreachable: {getattr(exc, 'reason', exc)}"


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m dogbo.healthcheck URL", file=sys.stderr)
        return 2
    problem = check(argv[0])
    if problem:
        print(problem, file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
