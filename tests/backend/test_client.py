"""Lab scripts and robot runners import the client; they must not pay for the optimizer (issue 12)."""

from __future__ import annotations

import subprocess
import sys


def test_importing_the_client_loads_no_optimizer_and_no_simulator():
    code = ("import sys, dogbo.client\n"
            "print(sorted(m for m in ('torch', 'botorch', 'gpytorch', 'cma', 'pybullet', 'dogbo_sim.simulation') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert "pybullet" not in out.stderr  # pybullet announces its build on load; a lab script's output stays clean


def test_the_proposer_still_loads_when_a_proposal_needs_it():
    code = ("import sys\nfrom dogbo.proposers.registry import get_proposer\n"
            "p = get_proposer('dog')\nprint(type(p).__name__, 'torch' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == "BOProposer True"
