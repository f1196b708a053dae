"""A soak: clients mixing reads and writes against one server for a long time. Reports errors, p50/p99
latency per kind of request, and the server's memory (RSS) over the run, which should stay flat.

    python benchmarks/soak.py [--clients 32] [--seconds 600] [--processes 2]

The clients run in ``--processes`` load processes (asyncio in each), so that one Python process is not
the limit. Kinds: the trial list, the revision poll (what every browser polls), one trial, a notes edit,
a new manual trial, and a trial taken through approve, start and a result summary.
"""

from __future__ import annotations

import argparse
import asyncio
import multiprocessing as mp
import random
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import httpx
from _report import write_section
from api_load import percentile
from dogbo.testing import start_server
from tqdm import tqdm

KINDS = ("list", "revision", "trial", "notes", "create", "run-and-score")
PARAMS = [0.15, 0.3, 0.0, -1000, -150]


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


async def client_loop(api: httpx.AsyncClient, study: int, seconds: float, seed: int) -> dict:
    rng = random.Random(seed)
    lat: dict[str, list[float]] = defaultdict(list)
    errors: dict[str, int] = defaultdict(int)
    statuses: dict[str, int] = defaultdict(int)
    mine = (await api.post(f"/studies/{study}/trials", json={"params": PARAMS, "notes": "soak"})).json()
    notes_version = mine["notes_version"]
    stop = time.monotonic() + seconds
    while time.monotonic() < stop:
        kind = rng.choices(KINDS, weights=(30, 40, 15, 8, 4, 3))[0]
        t0 = time.perf_counter()
        try:
            if kind == "list":
                r = await api.get(f"/studies/{study}/trials", params={"limit": 50})
            elif kind == "revision":
                r = await api.get(f"/studies/{study}/revision")
            elif kind == "trial":
                r = await api.get(f"/trials/{mine['id']}")
            elif kind == "notes":
                r = await api.patch(f"/trials/{mine['id']}/notes", json={"notes": f"soak {rng.random()}",
                                                                         "notes_version": notes_version})
                notes_version = r.json().get("notes_version", notes_version)
            elif kind == "create":
                r = await api.post(f"/studies/{study}/trials", json={"params": PARAMS})
            else:
                r = await api.post(f"/studies/{study}/trials", json={"params": PARAMS})
                for action in ("approve", "start", "result"):
                    if r.status_code >= 400:
                        break
                    t = r.json()
                    body = {"version": t["version"]} | ({"fell": False, "step_speeds": [0.4] * 10}
                                                       if action == "result" else {})
                    r = await api.post(f"/trials/{t['id']}/{action}", json=body)
            ok = r.status_code < 400
            if not ok:
                statuses[f"{kind} {r.status_code}: {r.text[:120]}"] += 1
        except httpx.HTTPError as exc:
            ok = False
            statuses[f"{kind} {type(exc).__name__}"] += 1
        lat[kind].append(time.perf_counter() - t0)
        if not ok:
            errors[kind] += 1
    return {"lat": dict(lat), "errors": dict(errors), "statuses": dict(statuses)}


def load_process(url: str, token: str, study: int, clients: int, seconds: float, seed: int, out: mp.Queue) -> None:
    async def main() -> list[dict]:
        limits = httpx.Limits(max_connections=clients + 4)
        async with httpx.AsyncClient(base_url=f"{url}/api/v1", headers={"Authorization": f"Bearer {token}"},
                                     limits=limits, timeout=60) as api:
            return await asyncio.gather(*(client_loop(api, study, seconds, seed * 1000 + i) for i in range(clients)))

    out.put(asyncio.run(main()))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--clients", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--processes", type=int, default=2)
    parser.add_argument("--no-report", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data", workers=1)
        try:
            with srv.client() as api:
                study = api.create_study({"name": "soak", "space": "raibert5d", "profile": "0.4x10", "seconds": 1,
                                          "trial_budget": 10_000}).id
            queue: mp.Queue = mp.Queue()
            per = [args.clients // args.processes + (i < args.clients % args.processes) for i in range(args.processes)]
            procs = [mp.Process(target=load_process, args=(srv.url, srv.token, study, n, args.seconds, i, queue))
                     for i, n in enumerate(per)]
            memory = [rss_mb(srv.proc.pid)]
            for p in procs:
                p.start()
            t0 = time.monotonic()
            with tqdm(total=int(args.seconds), desc="soak", unit="s") as bar:
                while time.monotonic() - t0 < args.seconds:
                    time.sleep(min(10.0, max(0.0, args.seconds - (time.monotonic() - t0))))
                    memory.append(rss_mb(srv.proc.pid))
                    bar.update(int(time.monotonic() - t0) - bar.n)
            results = [r for _ in procs for r in queue.get(timeout=120)]
            for p in procs:
                p.join()
            memory.append(rss_mb(srv.proc.pid))
        finally:
            srv.stop()
    lat: dict[str, list[float]] = defaultdict(list)
    errors: dict[str, int] = defaultdict(int)
    statuses: dict[str, int] = defaultdict(int)
    for r in results:
        for k, v in r["statuses"].items():
            statuses[k] += v
        for k, v in r["lat"].items():
            lat[k].extend(v)
        for k, v in r["errors"].items():
            errors[k] += v
    total = sum(len(v) for v in lat.values())
    rows = [f"| {k} | {len(lat[k]):,} | {errors[k]} | {1000 * percentile(lat[k], 0.5):.1f} | "
            f"{1000 * percentile(lat[k], 0.99):.1f} |" for k in KINDS]
    first = memory[1] if len(memory) > 2 else memory[0]  # after the first 10 s: the server warmed up
    text = "\n".join([
        f"Command: `python benchmarks/soak.py --clients {args.clients} --seconds {args.seconds:g} --processes "
        f"{args.processes}` (one server with 1 simulation worker, {args.processes} load processes, loopback)", "",
        f"{total:,} requests in {args.seconds:g} s ({total / args.seconds:.0f}/s), **{sum(errors.values())} errors** "
        "(goal 0). A run-and-score is four requests (create, approve, start, result), timed together.", "",
        "| kind | requests | errors | p50 (ms) | p99 (ms) |", "|---|---|---|---|---|", *rows, "",
        f"Server memory (RSS): {memory[0]:.0f} MB at the start, {first:.0f} MB after 10 s, {memory[-1]:.0f} MB at the "
        f"end, {max(memory):.0f} MB at most; end against 10 s: {100 * (memory[-1] / first - 1):+.1f}% (goal: within "
        "10%).",
        "", "RSS each minute (MB): " + ", ".join(f"{m:.0f}" for m in memory[1::6]),
        *([""] + [f"- {n} x {k}" for k, n in sorted(statuses.items(), key=lambda kv: -kv[1])[:10]] if statuses else []),
    ])
    if not args.no_report:
        write_section("soak", "## Soak: 32 clients mixing reads and writes\n\n" + text)
    print(text)


if __name__ == "__main__":
    main()
