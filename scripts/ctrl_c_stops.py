"""Consecutive Ctrl-C stops of a running hierarchy: every node exits 0, the memory stays intact.

    .venv/bin/python scripts/ctrl_c_stops.py [--rounds 50] [--config seed_3joint_chained.yaml]
                                             [--plant dynamic] [--json results.json]

Each round starts SERVO, PRIM and TASK (separate processes, one output directory shared by all
rounds: PRIM and TASK resume it, so every round starts by loading the memory the round before
saved), waits until TASK reports at least ``--min-segments`` finished segments of this round
plus a random 0..``--jitter`` s (so the stop lands in different phases: mid-step, mid-segment,
during a save), then sends SIGINT to the three process groups at once, as a terminal's Ctrl-C
does. A round passes when every node exits with code 0 within ``--stop-timeout`` s, no log
holds a traceback, ``memory.npz`` loads (checksummed) with the vector count PRIM reported in
``summary.json`` (written at that stop), and metrics.csv reads back with at least the rows of
the round before. Prints one table row per round and a last line ``N/N rounds passed``; exit
code 0 only if every round passed. Localhost only, on a ROS_DOMAIN_ID leased for the script;
the output directory is a temporary one (kept with ``--keep``, or when a round failed).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

NODES = (("servo_sim", "servo_sim.servo_node"), ("artforms_prim", "artforms_ros.ros.prim_node"),
         ("task_sim", "task_sim.task_node"))


def this_rounds(progress: dict, t0: float) -> dict:
    """TASK's progress if it is this round's: a status of the previous round's TASK still queued
    in the monitor when the round began says more elapsed time than this round has had (it used
    to stop a round while its nodes were still starting)."""
    return progress if progress.get("elapsed_s", math.inf) <= time.monotonic() - t0 else {}


def dump_stacks(p, path: Path) -> str:
    """The stacks of a node that did not stop: its Python threads (SIGUSR1: the node's faulthandler
    writes them into its log) and, when gdb is installed, every native thread's backtrace into
    ``path``. Returns where they are."""
    try:
        os.kill(p.pid, signal.SIGUSR1)
    except ProcessLookupError:
        return "exited meanwhile"
    time.sleep(1.0)
    gdb = shutil.which("gdb")
    if gdb is None:
        return f"Python stacks in {p.log_path} (no gdb for the native ones)"
    import subprocess

    with open(path, "wb") as f:
        subprocess.run([gdb, "-p", str(p.pid), "-batch", "-nx", "-ex", "set pagination off",
                        "-ex", "thread apply all bt"], stdout=f, stderr=subprocess.STDOUT, timeout=120, check=False)
    return f"Python stacks in {p.log_path}, native ones in {path}"


def one_round(k: int, out: Path, cfg: str, plant: str, env: dict, monitor, args, rng: random.Random,
              rows_before: int) -> dict:
    from artforms_ros.core.cmac import CMAC
    from artforms_ros.run.processes import NodeProcess
    from artforms_ros.core.metrics import read_metric_rows

    res: dict = {"round": k, "ok": False, "codes": {}, "segments": 0, "memory_vectors": -1, "rows": rows_before,
                 "problem": ""}
    procs: dict[str, NodeProcess] = {}
    common = {"config_file": cfg}
    params = {"servo_sim": {**common, "plant": plant},
              "artforms_prim": {**common, "output_dir": str(out), "autosave_period": 0.0},
              "task_sim": {**common, "output_dir": str(out), "segments": 10**6, "startup_timeout": 120.0}}
    monitor.progress = {}
    t0 = time.monotonic()
    try:
        for name, module in NODES:
            procs[name] = NodeProcess(name, module, params[name], out / "logs" / f"round{k:03d}_{name}.log", env)
        deadline = t0 + args.start_timeout
        while time.monotonic() < deadline:
            dead = [n for n, p in procs.items() if not p.alive()]
            if dead:
                res["problem"] = f"{dead} exited before the stop: {procs[dead[0]].log_tail(5)}"
                break
            if this_rounds(monitor.snapshot()[0], t0).get("segments", 0) >= args.min_segments:
                break
            time.sleep(0.05)
        else:
            res["problem"] = f"fewer than {args.min_segments} segments within {args.start_timeout} s"
        time.sleep(rng.uniform(0.0, args.jitter))
        res["segments"] = int(this_rounds(monitor.snapshot()[0], t0).get("segments", 0))
        # Ctrl-C: SIGINT to every process group at the same moment
        for p in procs.values():
            p.signal(signal.SIGINT)
        stop_deadline = time.monotonic() + args.stop_timeout
        for name, p in procs.items():
            try:
                res["codes"][name] = p.proc.wait(timeout=max(0.1, stop_deadline - time.monotonic()))
            except Exception:
                res["codes"][name] = None       # hung: its stacks are kept, it is killed below, the round fails
                res.setdefault("stacks", {})[name] = dump_stacks(p, out / "logs" / f"round{k:03d}_{name}.stacks.txt")
    finally:
        for name, p in procs.items():
            code = p.stop(grace_s=0.1, term_s=1.0)
            res["codes"].setdefault(name, code)
    res["stop_s"] = round(time.monotonic() - t0, 2)
    if res["problem"]:
        return res
    bad = {n: c for n, c in res["codes"].items() if c != 0}
    if bad:
        res["problem"] = f"exit codes {bad}: " + " | ".join(procs[n].log_tail(4) for n in bad)
        if res.get("stacks"):
            res["problem"] += f" (stacks: {res['stacks']})"
        return res
    for name, p in procs.items():
        text = p.log_path.read_text(errors="replace")
        if "Traceback" in text:
            res["problem"] = f"{name} log holds a traceback: {text[text.index('Traceback'):][:600]}"
            return res
    try:
        summary = json.loads((out / "summary.json").read_text())
        vectors = CMAC.load(out / "memory.npz").memory_vectors()
        rows = len(read_metric_rows(out / "metrics.csv"))
    except Exception as e:  # the very thing this script looks for: report it, go on
        res["problem"] = f"after the stop: {type(e).__name__}: {e}"
        return res
    res["memory_vectors"], res["rows"] = vectors, rows
    if vectors != int(summary["memory_vectors"]):
        res["problem"] = f"memory.npz holds {vectors} vectors, summary.json says {summary['memory_vectors']}"
    elif rows < rows_before:
        res["problem"] = f"metrics.csv lost rows: {rows} < {rows_before}"
    else:
        res["ok"] = True
    return res


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=50)
    ap.add_argument("--config", default="seed_3joint_chained.yaml")
    ap.add_argument("--plant", default="dynamic", choices=("dynamic", "kinematic"))
    ap.add_argument("--min-segments", type=int, default=1, help="segments of a round before its stop")
    ap.add_argument("--jitter", type=float, default=0.5, help="random extra run time before the stop (s)")
    ap.add_argument("--start-timeout", type=float, default=90.0)
    ap.add_argument("--stop-timeout", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", type=Path, help="write the rows here")
    ap.add_argument("--keep", action="store_true", help="keep the output directory (its path is printed)")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")

    from artforms_ros.run.processes import node_env
    from artforms_ros.run.run_monitor import RunMonitor
    from artforms_ros.run.run_policy import choose_domain
    from artforms_ros.core.paths import config_file

    cfg = str(config_file(args.config).resolve())
    domain, lease = choose_domain(None)
    env = node_env(domain)
    tmp = Path(tempfile.mkdtemp(prefix="artforms_ctrlc_"))
    out = tmp / "run"
    rng = random.Random(args.seed)
    rows: list[dict] = []
    monitor = None
    print(f"{args.rounds} Ctrl-C stops of {args.config} ({args.plant} plant), ROS_DOMAIN_ID={domain}, output {out}",
          flush=True)
    print(f"{'round':>5} {'segs':>5} {'servo':>5} {'prim':>5} {'task':>5} {'vectors':>8} {'rows':>6} {'s':>6}  result",
          flush=True)
    try:
        monitor = RunMonitor(domain)
        before = 0
        for k in range(1, args.rounds + 1):
            r = one_round(k, out, cfg, args.plant, env, monitor, args, rng, before)
            before = r["rows"]
            rows.append(r)
            c = r["codes"]
            print(f"{k:>5} {r['segments']:>5} {str(c.get('servo_sim')):>5} {str(c.get('artforms_prim')):>5} "
                  f"{str(c.get('task_sim')):>5} {r['memory_vectors']:>8} {r['rows']:>6} {r['stop_s']:>6.1f}  "
                  f"{'ok' if r['ok'] else 'FAIL: ' + r['problem']}", flush=True)
    except KeyboardInterrupt:
        print("interrupted", flush=True)
    finally:
        if monitor is not None:
            monitor.close()
        if lease is not None:
            lease.release()
        if args.json:
            tmp_json = args.json.with_name(args.json.name + ".tmp")
            tmp_json.write_text(json.dumps(rows, indent=1) + "\n")
            os.replace(tmp_json, args.json)
        failed = any(not r["ok"] for r in rows)
        if args.keep or failed:
            print(f"kept {tmp}" + (" (a round failed: its node logs are in run/logs/)" if failed else ""))
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    passed = sum(r["ok"] for r in rows)
    exits = sum(1 for r in rows for v in r["codes"].values() if v == 0)
    print(f"{passed}/{args.rounds} rounds passed; {exits}/{3 * len(rows)} node exits with code 0", flush=True)
    return 0 if passed == args.rounds and len(rows) == args.rounds else 1


if __name__ == "__main__":
    sys.exit(main())
