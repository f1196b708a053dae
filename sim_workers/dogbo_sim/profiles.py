"""Speed profiles: the target forward speed of every step.

Written as comma-separated ``speed x steps`` segments, e.g. ``0.4x15,1.0x15,0.2x15,0x5`` (the paper's
5-D hardware profile, 50 steps, then the controller stops). A single number without a count, e.g.
``0.5``, is a constant target for as long as the run lasts (the grid simulations). Named profiles are
listed in ``NAMED_PROFILES``.
"""

from __future__ import annotations

import math
import re

from pydantic import BaseModel, ConfigDict

NAMED_PROFILES = {
    "paper5d": "0.4x15,1.0x15,0.2x15,0x5",
    "paper9d-hw": "0.4x30",
    # The 9-D simulation profile of 30 s runs, all five segments within the 30 s: walkers of the 9-D grid
    # (512 Sobol points, 5 s at 0.5 m/s) step every 0.24 s (median; 90% within 0.36 s, 95% within
    # 0.42 s), so 15 steps a segment ends the profile by 27 s for 90% of them and reaches its last segment
    # by 25 s for 95%. The 9-D defaults (0.28 s steps) finish it in about 21 s.
    "speed-up-down": "0.4x15,0.6x15,1.0x15,0.6x15,0.2x15",
}

_SEGMENT = re.compile(r"^\s*(?P<speed>[-+]?(\d+(\.\d*)?|\.\d+))\s*(x\s*(?P<steps>\d+))?\s*$")
MAX_SPEED = 3.0


class ProfileError(ValueError):
    """A speed profile that cannot be parsed; the message says what is wrong."""


class SpeedProfile(BaseModel):
    """Parsed profile: segments of (target speed, steps); ``steps=None`` means until the time limit."""

    model_config = ConfigDict(frozen=True)

    text: str
    segments: tuple[tuple[float, int | None], ...]

    @classmethod
    def parse(cls, text: str) -> SpeedProfile:
        source = NAMED_PROFILES.get(text.strip(), text)
        if not source.strip():
            raise ProfileError("speed profile is empty; write e.g. '0.4x15,1.0x15' or '0.5'")
        segments: list[tuple[float, int | None]] = []
        pieces = source.split(",")
        for i, piece in enumerate(pieces):
            m = _SEGMENT.match(piece)
            if not m:
                raise ProfileError(
                    f"speed profile segment {i + 1} {piece.strip()!r} is malformed; "
                    "write SPEEDxSTEPS like '0.4x15' (or a single speed like '0.5')"
                )
            speed = float(m["speed"])
            if not math.isfinite(speed) or abs(speed) > MAX_SPEED:
                raise ProfileError(
                    f"speed profile segment {i + 1}: speed {speed} is outside [-{MAX_SPEED}, {MAX_SPEED}] m/s"
                )
            steps = int(m["steps"]) if m["steps"] is not None else None
            if steps is None and len(pieces) > 1:
                raise ProfileError(
                    f"speed profile segment {i + 1} {piece.strip()!r} has no step count; "
                    "only a single-speed profile may omit it"
                )
            if steps == 0:
                raise ProfileError(f"speed profile segment {i + 1} {piece.strip()!r} has zero steps")
            segments.append((speed, steps))
        return cls(text=text.strip(), segments=tuple(segments))

    @property
    def total_steps(self) -> int | None:
        """Steps after which the controller stops; None for an open-ended constant profile."""
        if self.segments[0][1] is None:
            return None
        return sum(n for _, n in self.segments if n is not None)

    def target(self, step: int) -> float:
        """Target speed of step ``step`` (0-based); past the end, the last segment's speed."""
        remaining = step
        for speed, n in self.segments:
            if n is None or remaining < n:
                return speed
            remaining -= n
        return self.segments[-1][0]
