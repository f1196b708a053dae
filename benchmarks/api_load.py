"""The API under load from a second process on loopback: concurrent clients reading trial lists and
posting results for a fixed time. Reports throughput, p50/p99 latency, errors, and whether SQLite ever
said "database is locked".

    python benchmarks/api_load.py [--clients 32] [--seconds 30]
"""

from __future__ import annotations

import argparse
import asyncio
import random
import statistics
import tempfile
import time
from pathlib import Path

import httpx
from _report import write_section
from dogbo.testing import start_server
from tqdm import tqdm

TRIALS_TO_SCORE = 600


def percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    values = sorted(values)
    return values[min(len(values) - 1, round(q * (len(values) - 1)))]


async def prepare(client: httpx.AsyncClient, n: int) -> tuple[int, list[tuple[int, int]]]:
    r = await client.post("/studies", json={"name": "load", "space": "raibert5d", "profile": "0.4x10", "seconds": 1,
                                            "trial_budget": n + 10})
    study = r.json()["id"]
    running: list[tuple[int, int]] = []
    sem = asyncio.Semaphore(8)

    async def one() -> None:
        async with sem:
            t = (await client.post(f"/studies/{study}/trials", json={"params": [0.15, 0.3, 0.0, -1000, -150]})).json()
            t = (await client.post(f"/trials/{t['id']}/approve", json={"version": t["version"]})).json()
            t = (await client.post(f"/trials/{t['id']}/start", json={"version": t["version"]})).json()
            running.append((t["id"], t["version"]))

    await asyncio.gather(*(one() for _ in range(n)))
    return study, running


async def load(url: str, token: str, clients: int, seconds: float) -> dict:
    headers = {"Authorization": f"Bearer {token}"}
    limits = httpx.Limits(max_connections=clients + 8)
    async with httpx.AsyncClient(base_url=f"{url}/api/v1", headers=headers, limits=limits, timeout=60) as client:
        study, running = await prepare(client, TRIALS_TO_SCORE)
        lat: dict[str, list[float]] = {"read": [], "post": []}
        errors: dict[str, int] = {}
        locked = 0
        stop = time.monotonic() + seconds
        rng = random.Random(0)

        async def worker() -> None:
            nonlocal locked
            while time.monotonic() < stop:
                post = running and rng.random() < 0.25
                t0 = time.perf_counter()
                try:
                    r = await one(post)
                except httpx.HTTPError as exc:
                    errors[type(exc).__name__] = errors.get(type(exc).__name__, 0) + 1
                    continue
                kind = "post" if post else "read"
                lat[kind].append(time.perf_counter() - t0)
                if r.status_code >= 400:
                    errors[str(r.status_code)] = errors.get(str(r.status_code), 0) + 1
                    if "locked" in r.text:
                        locked += 1

        async def one(post: bool) -> httpx.Response:
            if post:
                trial_id, version = running.pop()
                return await client.post(f"/trials/{trial_id}/result",
                                         json={"version": version, "fell": False, "step_speeds": [0.4] * 10})
            return await client.get(f"/studies/{study}/trials", params={"limit": 50, "offset": rng.randrange(500)})

        with tqdm(total=int(seconds), desc=f"{clients} clients", unit="s") as bar:
            async def ticker() -> None:
                while time.monotonic() < stop:
                    await asyncio.sleep(1)
                    bar.update(1)

            await asyncio.gather(ticker(), *(worker() for _ in range(clients)))
        return {"lat": lat, "errors": errors, "locked": locked, "seconds": seconds}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--clients", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=30.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data", workers=1)
        try:
            out = asyncio.run(load(srv.url, srv.token, args.clients, args.seconds))
        finally:
            srv.stop()
            log_text = (Path(tmp) / f"server-{srv.port}.log").read_text()
            Path("/tmp/dogbo-load-server.log").write_text(log_text)
    lat = out["lat"]
    rows = []
    for kind, label in (("read", "trial list (50 rows)"), ("post", "result post")):
        v = lat[kind]
        rows.append(f"| {label} | {len(v)} | {len(v) / out['seconds']:.0f}/s | {1000 * percentile(v, 0.5):.1f} ms "
                    f"| {1000 * percentile(v, 0.99):.1f} ms |")
    total = sum(len(v) for v in lat.values())
    locked = out["locked"] + log_text.count("database is locked")
    body = f"""## API under load

Command: `python benchmarks/api_load.py --clients {args.clients} --seconds {args.seconds:g}` (a real server
subprocess on loopback, SQLite in WAL mode, one simulation worker; the load from this second process:
{args.clients} concurrent clients, 75% trial-list reads, 25% result posts while {TRIALS_TO_SCORE} running
trials last)

| request | count | throughput | p50 | p99 |
|---|---|---|---|---|
{chr(10).join(rows)}
| all | {total} | {total / out['seconds']:.0f}/s | | |

Errors: {out['errors'] or 'none'}; "database is locked": **{locked}**.
Mean read latency {1000 * statistics.fmean(lat['read']):.1f} ms.
"""
    write_section("api-load", body)
    print(body)


if __name__ == "__main__":
    main()
