"""The robot's own logs: how long each format takes to parse and to score, and what a big bag costs the server.

- CPU time (``time.process_time``) to parse (``log_formats.parse_log``: bytes to a checked ``GaitLog``) and to
  score (``score_log``: steps, DoG, costs) a 60 s, 1 kHz simulated walk written in each format under the
  default mapping, the CSV the baseline in the same run; medians of ``--repeats`` (the CPU is shared).
- Memory: a real server's peak RSS growth (``VmHWM``, reset through ``/proc/PID/clear_refs``) while it takes
  a 60 s MCAP bag (scored) and refuses a 100 MB one (413: over the upload limit, refused as the bytes come,
  never held whole); and, in a process of its own with the size cap lifted, the peak RSS growth of parsing
  that 100 MB bag: the bag is streamed message by message from the mapped topics, so memory follows the
  samples kept, not the file.

    python benchmarks/log_formats.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import httpx
import numpy as np
from _report import write_section
from dogbo.testing import start_server
from dogbo.trials.log_formats import FORMATS, parse_log, write_log
from dogbo.trials.log_formats.mapping import DEFAULT_MAPPING
from dogbo_sim.contract import JobSpec, evaluate, score_log

SPEC = JobSpec(space="raibert5d", profile="0.5", seconds=60, keep_log=True)
BIG_BYTES = 100 * 10**6
T = TypeVar("T")


def cpu(fn: Callable[[], T]) -> tuple[float, T]:
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def vm_kb(pid: int | str, key: str) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise KeyError(key)


def big_bag(log_bytes: bytes, path: Path) -> None:
    """The 60 s bag's mapped topics plus a camera-like topic of 100 kB messages, to 100 MB."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in.mcap"
        src.write_bytes(log_bytes)
        folder = Path(tmp) / "big"
        with Reader(src) as reader, Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {c.topic: w.add_connection(c.topic, c.msgtype, typestore=store) for c in reader.connections}
            camera = w.add_connection("/camera/raw", "std_msgs/msg/UInt8MultiArray", typestore=store)
            layout = store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
            frame = store.serialize_cdr(store.types["std_msgs/msg/UInt8MultiArray"](
                layout=layout, data=np.zeros(100_000, dtype=np.uint8)), "std_msgs/msg/UInt8MultiArray")
            start = reader.start_time
            need = BIG_BYTES - len(log_bytes)
            for i in range(need // len(frame) + 1):
                w.write(camera, start + i * 50_000_000, frame)  # 20 frames a second
            for conn, ns, raw in reader.messages():
                w.write(conns[conn.topic], ns, raw)
        path.write_bytes(next(folder.glob("*.mcap")).read_bytes())


def reset_peak(pid: int | str) -> None:
    """Linux: the process's peak RSS (VmHWM) starts again from its RSS now."""
    Path(f"/proc/{pid}/clear_refs").write_text("5")


def parse_memory(path: Path) -> dict:
    """Parse the bag in a fresh process with the size cap lifted: its RSS before, and its peak while parsing."""
    code = f"""
import json
from pathlib import Path
import dogbo.trials.log_formats as lf
import rosbags.rosbag2, rosbags.typesys  # loaded before the first reading, so "before" counts the code
from dogbo.trials.log_formats import parse_log
sys_path = "/proc/self/status"
def kb(key):
    return next(int(l.split()[1]) for l in Path(sys_path).read_text().splitlines() if l.startswith(key + ":"))
lf.bags._typestore()
lf.check_size = lambda raw: 0  # the cap is what keeps the server's copy bounded; here: the reader itself
Path("/proc/self/clear_refs").write_text("5")
before = kb("VmRSS")
with open({str(path)!r}, "rb") as f:
    fmt, log = parse_log(f)
print(json.dumps({{"before_mb": before / 1024, "after_mb": kb("VmHWM") / 1024, "samples": len(log.t)}}))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def server_memory(logs: dict[str, bytes], big: Path) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        srv = start_server(Path(tmp) / "data", workers=1)
        try:
            with srv.client() as api:
                study = api.create_study({"name": "log memory", "space": "raibert5d", "profile": "0.5",
                                          "seconds": 60, "trial_budget": 10})
                t = api.add_manual_trial(study.id, [0.5, 0.3, 0.0, -1000, -150])
                t = api.start(t.id, api.approve(t.id, t.version).version)
                pid = srv.proc.pid
                reset_peak(pid)
                base = rss0 = vm_kb(pid, "VmRSS")
                try:
                    with big.open("rb") as f:
                        r = httpx.post(f"{srv.url}/api/v1/trials/{t.id}/result/log",
                                       data={"version": str(t.version)}, files={"file": ("big.mcap", f)},
                                       headers={"Authorization": f"Bearer {srv.token}"}, timeout=300)
                    refused = (r.status_code, r.json().get("error", ""))
                except httpx.HTTPError as exc:  # the server answered and closed while the bytes were still going
                    refused = ("closed", f"{type(exc).__name__}: {exc}")
                after_big = vm_kb(pid, "VmHWM")
                reset_peak(pid)
                before_60 = vm_kb(pid, "VmRSS")
                t0 = time.monotonic()
                done = api.post_log(t.id, t.version, logs["mcap"], filename="run.mcap")
                wall = time.monotonic() - t0
                after_60 = vm_kb(pid, "VmHWM")
        finally:
            srv.stop()
    return {"rss_start_mb": rss0 / 1024, "hwm_start_mb": base / 1024, "big_status": refused[0],
            "big_error": refused[1], "big_growth_mb": (after_big - base) / 1024,
            "log_growth_mb": (after_60 - before_60) / 1024, "upload_wall_s": wall, "cost": done.cost,
            "phi_hw": done.phi_hw}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    run = evaluate(SPEC)
    assert run.log is not None and not run.record.fell
    logs = {fmt: write_log(run.log, fmt) for fmt in FORMATS}
    rows = {}
    for fmt in FORMATS:
        parse_s, score_s = [], []
        for _ in range(args.repeats):
            s, (_, log) = cpu(lambda fmt=fmt: parse_log(logs[fmt]))
            parse_s.append(s)
            s, (_, dog, costs) = cpu(lambda log=log: score_log(log, run.spec))
            score_s.append(s)
        rows[fmt] = {"bytes": len(logs[fmt]), "samples": len(log.t), "parse": parse_s, "score": score_s,
                     "phi": dog.phi, "cost": costs.hardware}
        print(fmt, f"parse {statistics.median(parse_s):.3f} s", f"score {statistics.median(score_s):.3f} s",
              flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        big = Path(tmp) / "big.mcap"
        big_bag(logs["mcap"], big)
        big_size = big.stat().st_size
        parsing = parse_memory(big)
        server = server_memory(logs, big)
    base = statistics.median(rows["csv"]["parse"])
    topics = len({ch.topic for ch in DEFAULT_MAPPING.channels().values() if ch.topic})
    lines = [
        "## Robot log formats: parse and score CPU, and a big bag's memory",
        "",
        f"`python benchmarks/log_formats.py --repeats {args.repeats}`: a {SPEC.seconds:g} s walk at 1 kHz "
        f"({len(run.log.t)} samples; raibert5d defaults, profile {SPEC.profile}) written in each format under the "
        "default log mapping, parsed (bytes to a checked GaitLog; a bag resampled onto its 1 kHz base) and scored "
        "(steps, DoG, costs) in this process; CPU seconds (`time.process_time`), median of "
        f"{args.repeats} (min-max), on 2 shared cores. The CSV is the baseline of the same run.",
        "",
        "| format | file | parse CPU s | x CSV | score CPU s | phi | hardware cost |",
        "|---|---|---|---|---|---|---|",
    ]
    for fmt, r in rows.items():
        p, s = r["parse"], r["score"]
        lines.append(f"| {fmt} | {r['bytes'] / 1e6:.1f} MB | {statistics.median(p):.3f} ({min(p):.3f}-{max(p):.3f}) "
                     f"| {statistics.median(p) / base:.2f} | {statistics.median(s):.3f} ({min(s):.3f}-{max(s):.3f}) "
                     f"| {r['phi']:.3f} | {r['cost']:.4f} |")
    lines += [
        "",
        f"A bag costs its messages' deserialization (rosbags, pure Python: {topics} topics' messages a "
        "sample in the default layout); a .mat file is read as whole arrays. Scoring is the same code on the same "
        "columns, so it costs the same in every format.",
        "",
        f"**Memory.** A {big_size / 1e6:.0f} MB MCAP bag (the 60 s log plus a 100 kB-a-frame camera topic at 20 Hz):",
        f"- posted to a real server (RSS {server['rss_start_mb']:.0f} MB after start, 1 worker): "
        f"{server['big_status']} (`{server['big_error']}`), the server's peak RSS grew by "
        f"{server['big_growth_mb']:.1f} MB (refused on its declared length, past the 80 MiB upload limit, "
        "before its body is read; the log's own cap is 64 MiB, `robot_logs.MAX_BYTES`, for every format);",
        f"- the 60 s MCAP bag ({rows['mcap']['bytes'] / 1e6:.1f} MB) posted to a 60 s trial: scored in "
        f"{server['upload_wall_s']:.1f} s wall (cost {server['cost']:.4f}, phi_hw {server['phi_hw']:.3f}), peak "
        f"RSS growth {server['log_growth_mb']:.1f} MB;",
        f"- parsed in a process of its own with the size cap lifted: RSS {parsing['before_mb']:.0f} MB before, "
        f"{parsing['after_mb']:.0f} MB at its peak while parsing "
        f"({parsing['after_mb'] - parsing['before_mb']:+.0f} MB for a "
        f"{big_size / 1e6:.0f} MB file, {parsing['samples']} samples): the reader streams the mapped topics "
        "message by message and skips the camera's.",
    ]
    write_section("log-formats", "\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
