"""The long random fuzz of the API: schemathesis over every operation of the OpenAPI document against a real
server (a real SQLite file, one simulation worker), with many more cases than the suite's deterministic fuzz
(tests/fuzz/test_fuzz.py) and a new seed each run, printed (``--seed N`` draws the same cases again);
then every integer of every operation at its bounds and past them. Counts the cases, the 5xx answers and the
answers unlike the document (status, content type, body schema), and writes them to BENCHMARKS.md.

    python benchmarks/fuzz.py [--examples 300] [--seed N]
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import httpx
from _report import write_section
from dogbo.fuzzing import (
    Tally,
    check_boundaries,
    fuzz_operation,
    integer_spots,
    new_token,
    operation_name,
    operations,
    seed_server,
)
from dogbo.testing import start_server
from tqdm import tqdm


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--examples", type=int, default=300, help="cases per operation (at most)")
    parser.add_argument("--seed", type=int, default=None, help="hypothesis seed (default: a new random one)")
    args = parser.parse_args()
    seed = args.seed if args.seed is not None else random.SystemRandom().randrange(2**32)
    print(f"fuzz seed {seed} (python benchmarks/fuzz.py --examples {args.examples} --seed {seed} draws these "
          "cases again)", flush=True)
    tally = Tally()
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data", workers=1)
        try:
            boundary_headers, fuzz_headers = new_token(srv, "boundaries"), new_token(srv, "fuzz")
            seed_server(srv)
            ops = operations(srv.url)
            with tqdm(total=args.examples * len(ops), unit="case", desc="fuzz") as bar:
                for op in ops:
                    bar.set_postfix_str(operation_name(op)[:48])
                    fuzz_operation(op, srv.url, fuzz_headers, tally, args.examples, seed=seed,
                                   on_case=lambda: bar.update(1))
            fuzz_s = time.monotonic() - started
            seed_server(srv, "boundaries")
            doc = httpx.get(f"{srv.url}/openapi.json").json()
            spots = integer_spots(doc)
            with tqdm(total=sum(len(s.values()) for s in spots), unit="request", desc="boundaries") as bar:
                sent, boundary_failures = check_boundaries(srv.url, boundary_headers, doc,
                                                           on_request=lambda: bar.update(1))
        finally:
            srv.stop()
    total_s = time.monotonic() - started
    cases = sum(tally.cases.values())
    classes = Counter(f"{status // 100}xx" for status in tally.statuses.elements())
    statuses = ", ".join(f"{k} {classes[k]}" for k in sorted(classes))
    busiest = ", ".join(f"{code}: {n}" for code, n in tally.statuses.most_common(6))
    failures = tally.failures + boundary_failures
    shown = "\n".join(f"- `{f[:300]}`" for f in failures[:10]) or "none"
    body = f"""## Long random fuzz of the API

Command: `python benchmarks/fuzz.py --examples {args.examples} --seed {seed}` (the seed was drawn at random
and printed; the command repeats this run's cases). A real server subprocess on loopback with one
simulation worker, holding a study with a grid and trials; schemathesis cases for each of the document's
{len(ops)} operations (up to {args.examples} each; hypothesis stops early where an operation has fewer
inputs), each answer checked for a 5xx and against the document (status code, content type, body schema).
Then every integer the API takes ({len(spots)} of them: path, query, JSON body at any depth, form field) at
minimum - 1, minimum, -1, 0, maximum, maximum + 1 and 2**63: past a bound a 422 naming it, never a 5xx.
{platform.python_implementation()} {platform.python_version()}, {os.cpu_count()} cores.

| figure | value |
|---|---|
| fuzz cases run | {cases} ({len(tally.cases)} operations, {fuzz_s / 60:.1f} min) |
| answers | {statuses} (most common: {busiest}) |
| 5xx answers | **{tally.server_errors}** |
| answers unlike the document | **{tally.violations}** |
| boundary requests | {sent}, failures: **{len(boundary_failures)}** |
| seed | {seed} |
| wall time | {total_s / 60:.1f} min |

Failures: {shown}
"""
    write_section("fuzz", body)
    print(body)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
