"""Tracking benchmark (PD only vs PD + CMAC feedforward on a repeated joint path) and the
simulation speed measurement.

    .venv/bin/python -m servo_sim.tracking_bench --out runs/servo_bench

tracks, by default, the joint commands of one converged pass of an in-process PRIM run on 3 and
6 joints (``--synthetic`` uses a smooth planner-like loop instead) and

writes ``tracking_<n>j.csv``, ``tracking.png`` and ``summary.json`` and prints the numbers.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .controller import ControllerConfig
from .dynamics import ArmDynamicsConfig
from .sim import ServoConfig, ServoSimulator

if TYPE_CHECKING:
    from artforms_ros.core.cmac import CMAC


def benchmark_arm(num_joints: int, gravity: float = 0.0) -> ArmDynamicsConfig:
    """Unit rods (1 lu, 1 kg), viscous friction 0.5, generous torque limits, stops at [-180, 180]
    deg for the base and [10, 350] deg for the others (180 = straight)."""
    lo = np.radians([-180.0] + [10.0] * (num_joints - 1))
    hi = np.radians([180.0] + [350.0] * (num_joints - 1))
    return ArmDynamicsConfig(links=[1.0] * num_joints, masses=1.0, link_model="rod", friction=0.5,
                             torque_limits=500.0, gravity=gravity, min_joints=lo, max_joints=hi)


def home_posture(num_joints: int) -> np.ndarray:
    """A curvate posture (base 30 deg, others 150 deg) as the seed's arms usually start."""
    return np.radians([30.0] + [150.0] * (num_joints - 1))


def planner_like_loop(num_joints: int, steps: int = 40, max_step_deg: float = 1.5, seed: int = 1,
                      home: np.ndarray | None = None) -> np.ndarray:
    """A closed joint-space loop of ``steps`` commands (the last returns next to the first), shaped
    like a planner's output: every joint follows a smooth periodic path (two harmonics, random
    phases), scaled so the largest single-joint change per step is ``max_step_deg``."""
    rng = np.random.default_rng(seed)
    home = home_posture(num_joints) if home is None else np.asarray(home, dtype=np.float64)
    k = np.arange(steps)[:, None] * 2.0 * np.pi / steps
    a1 = rng.uniform(0.5, 1.0, num_joints)
    a2 = rng.uniform(0.0, 0.5, num_joints)
    p1 = rng.uniform(0, 2 * np.pi, num_joints)
    p2 = rng.uniform(0, 2 * np.pi, num_joints)
    shape = a1 * (np.sin(k + p1) - np.sin(p1)) + a2 * (np.sin(2 * k + p2) - np.sin(p2))
    d = np.diff(np.vstack([shape, shape[:1]]), axis=0)
    scale = np.radians(max_step_deg) / np.abs(d).max()
    return home + scale * shape


def prim_trajectory(num_joints: int, segments: int = 300, seed: int = 0) -> np.ndarray:
    """Joint commands of one converged pass of an in-process PRIM run (the planner's chained
    octagon, ``config/targets_8.tgt``) for a ``num_joints`` arm: the posture after every step."""
    from artforms_ros.core.config import load_config, make_config
    from artforms_ros.studies.experiment import run_experiment
    from artforms_ros.core.paths import config_file

    if num_joints == 3:
        cfg = load_config(config_file("seed_3joint_chained.yaml"), {"seed": seed})
    else:
        base = load_config(config_file("seed_3joint_chained.yaml"))
        cfg = make_config({**{k: base[k] for k in ("targets", "general", "quantization_hand", "quantization_joint_deg",
                                                   "memsize", "eta", "lambda", "constraints", "acura")},
                           "num_joints": num_joints, "linkages": [37.0 / num_joints] * num_joints,
                           "home_posture_deg": [90.0] + [150.0] * (num_joints - 1), "phi_90_deg": 135.0,
                           "general": 128, "memsize": 30000, "ratchet": True, "seed": seed})  # seed: C doubled for 6 joints
    res = run_experiment(cfg, segments=segments, progress=False, plots=False)
    planner = res.planner
    theta = res.end_postures[-1].copy()
    traj = [theta.copy()]
    targets = cfg["targets"]
    start = (len(res.rows)) % len(targets)
    for k in range(len(targets)):
        tgt = targets[(start + k) % len(targets)]
        planner.begin_segment(planner.arm.hand(theta), tgt)
        for _ in range(cfg["max_steps_per_segment"]):
            done, steps = planner.run_kinematic_segment(theta, tgt, max_steps=1)
            if steps:
                traj.append(theta.copy())
            if done or steps == 0:
                break
    return np.array(traj[:-1]) if np.allclose(traj[0], traj[-1], atol=1e-9) else np.array(traj)


def generalisation_trajectories(num_joints: int, trajectory: np.ndarray, prim: bool = True) -> dict[str, np.ndarray]:
    """Other motions to try a feedforward trained on ``trajectory`` on: earlier (not yet converged)
    passes of the same PRIM run (other postures, other steps), the path backwards (the same
    postures with opposite velocities), and the synthetic 1.5-degree loop around the path's mean
    posture (slow small steps) and at the home posture (a region the training never visited)."""
    out: dict[str, np.ndarray] = {}
    if prim:
        out["prim_pass_2"] = prim_trajectory(num_joints, segments=16)
        out["prim_pass_5"] = prim_trajectory(num_joints, segments=40)
    out["reversed"] = trajectory[::-1].copy()
    out["synthetic_at_mean_posture"] = planner_like_loop(num_joints, home=trajectory.mean(axis=0))
    out["synthetic_at_home"] = planner_like_loop(num_joints)
    return out


def generalisation_check(trained: "CMAC", num_joints: int, others: dict[str, np.ndarray],
                         controller: ControllerConfig, dynamics: ArmDynamicsConfig) -> dict[str, dict[str, float]]:
    """RMS (rad) of one pass of each motion in ``others`` with PD only, with PD + the trained CMAC
    frozen (no further learning) and with learning on from the trained CMAC and from a fresh one."""
    from artforms_ros.core.cmac import CMAC

    res: dict[str, dict[str, float]] = {}
    lo, hi = dynamics.min_joints, dynamics.max_joints
    for name, traj in others.items():
        q0 = np.clip(traj[0], lo, hi)
        row: dict[str, float] = {}
        for label, ff, learn, start in (("pd", False, False, None), ("frozen", True, False, trained),
                                        ("learning_from_trained", True, True, trained),
                                        ("learning_from_fresh", True, True, None)):
            cfg = ControllerConfig(**{**controller.__dict__, "feedforward": ff, "learning": learn})
            mem = None
            if start is not None:
                mem = CMAC(start.config)
                mem.weights[:] = start.weights
            sim = ServoSimulator(ServoConfig(dynamics=dynamics, controller=cfg, initial_joints=q0), feedforward=mem)
            row[label] = run_repetitions(sim, traj, 1, controller.step_time)[0]
        row["frozen_ratio"] = row["frozen"] / row["pd"]
        res[name] = row
    return res


def run_repetitions(sim: ServoSimulator, trajectory: np.ndarray, repetitions: int,
                    step_time: float) -> list[float]:
    """Drive ``trajectory`` (commands, n) ``repetitions`` times, one command every step_time;
    return the RMS tracking error (rad, over ticks and joints) of each repetition."""
    rms = []
    for _ in range(repetitions):
        sim.tracking_sse(reset=True)
        for k in range(1, len(trajectory) + 1):
            sim.command(trajectory[k % len(trajectory)])
            sim.advance(step_time)
        sse, cnt = sim.tracking_sse()
        rms.append(float(np.sqrt(sse / cnt)))
    return rms


def run_tracking_benchmark(num_joints: int, repetitions: int = 10, trajectory: np.ndarray | None = None,
                           out_dir: str | Path | None = None, controller: ControllerConfig | None = None,
                           dynamics: ArmDynamicsConfig | None = None,
                           generalisation: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
    """Same trajectory repeated with PD only and with PD + CMAC (fresh CMAC). Returns per-repetition
    RMS errors (rad), their ratio and the first repetition reaching <= 10 % of the PD-only error;
    with ``generalisation`` (name -> trajectory) also ``generalisation_check`` of the CMAC
    trained here on those motions."""
    ctrl = controller or ControllerConfig()
    dyn = dynamics or benchmark_arm(num_joints)
    traj = planner_like_loop(num_joints) if trajectory is None else np.asarray(trajectory, dtype=np.float64)
    if traj.ndim != 2 or traj.shape[1] != num_joints:
        raise ValueError(f"trajectory must be (commands, {num_joints}), got {traj.shape}")
    results: dict[str, Any] = {"num_joints": num_joints, "repetitions": repetitions,
                               "commands_per_repetition": int(len(traj)), "step_time": ctrl.step_time}
    for name, ff in (("pd", False), ("pd_cmac", True)):
        cfg = ControllerConfig(**{**ctrl.__dict__, "feedforward": ff, "learning": ff})
        sim = ServoSimulator(ServoConfig(dynamics=dyn, controller=cfg, initial_joints=traj[0]))
        t0 = time.perf_counter()
        results[name] = run_repetitions(sim, traj, repetitions, ctrl.step_time)
        results[f"{name}_wall_s"] = time.perf_counter() - t0
        if ff:
            results["cmac_memory_vectors"] = sim.cmac.memory_vectors()
            results["cmac_memory_fraction"] = sim.cmac.memory_fraction()
            trained = sim.cmac
        results[f"{name}_stop_hits"] = sim.stop_hits
        results["kp"] = sim.kp.tolist()
        results["kd"] = sim.kd.tolist()
    pd = np.asarray(results["pd"])
    ratio = np.asarray(results["pd_cmac"]) / pd
    results["ratio"] = ratio.tolist()
    hit = np.nonzero(ratio <= 0.10)[0]
    results["rep_reaching_10pct"] = int(hit[0]) + 1 if hit.size else None
    if generalisation:
        results["generalisation"] = generalisation_check(trained, num_joints, generalisation, ctrl, dyn)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        with open(out / f"tracking_{num_joints}j.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["repetition", "rms_pd_deg", "rms_pd_cmac_deg", "ratio"])
            for i in range(repetitions):
                w.writerow([i + 1, f"{np.degrees(results['pd'][i]):.6f}",
                            f"{np.degrees(results['pd_cmac'][i]):.6f}", f"{ratio[i]:.6f}"])
    return results


def plot_tracking(results: list[dict[str, Any]], path: str | Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for r, c in zip(results, ("tab:blue", "tab:red", "tab:green", "tab:purple")):
        reps = np.arange(1, r["repetitions"] + 1)
        ax.semilogy(reps, np.degrees(r["pd"]), "--o", color=c, label=f"{r['num_joints']} joints, PD only")
        ax.semilogy(reps, np.degrees(r["pd_cmac"]), "-s", color=c, label=f"{r['num_joints']} joints, PD + CMAC")
        ax.semilogy(reps, 0.1 * np.degrees(r["pd"]), ":", color=c, lw=1, label=f"{r['num_joints']} joints, 10 % of PD")
    ax.set_xlabel("repetition")
    ax.set_ylabel("RMS joint tracking error (deg)")
    ax.set_title("SERVO: PD vs PD + CMAC feedforward on a repeated joint path")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center right", ncol=2)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def measure_speed(num_joints: int = 9, sim_seconds: float = 20.0, feedforward: bool = True,
                  controller: ControllerConfig | None = None) -> dict[str, float]:
    """Simulation speed (simulated seconds per wall second) of the full servo loop (PD + CMAC
    lookup and training + RK4 dynamics) on an n-joint arm tracking a planner-like loop at 1 kHz.
    Compilation is excluded (a warm-up call runs first)."""
    dyn = benchmark_arm(num_joints)
    traj = planner_like_loop(num_joints)
    base = controller or ControllerConfig()
    ctrl = ControllerConfig(**{**base.__dict__, "feedforward": feedforward, "learning": feedforward})
    step_time = ctrl.step_time
    sim = ServoSimulator(ServoConfig(dynamics=dyn, controller=ctrl, initial_joints=traj[0]))
    sim.advance(0.01)
    steps = int(round(sim_seconds / step_time))
    t0 = time.perf_counter()
    for k in range(steps):
        sim.command(traj[(k + 1) % len(traj)])
        sim.advance(step_time)
    wall = time.perf_counter() - t0
    sim_s = steps * step_time
    return {"num_joints": num_joints, "sim_seconds": sim_s, "wall_seconds": wall,
            "speed_factor": sim_s / wall, "feedforward": feedforward}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="runs/servo_bench")
    ap.add_argument("--joints", type=int, nargs="+", default=[3, 6])
    ap.add_argument("--repetitions", type=int, default=10)
    ap.add_argument("--step-time", type=float, default=None, help="interpolation time per command (s)")
    ap.add_argument("--bandwidth", type=float, default=None, help="PD bandwidth (Hz)")
    ap.add_argument("--gain-mode", choices=("coupled", "decoupled"), default=None)
    ap.add_argument("--eta", type=float, default=None)
    ap.add_argument("--training", choices=("desired", "observed"), default=None,
                    help="CMAC training: feedback-error learning at the desired state (default) or "
                         "the Miller/Glanz/Kraft scheme at the observed state")
    ap.add_argument("--generalization", type=int, default=None,
                    help="CMAC generalization C (the default fields keep their width)")
    ap.add_argument("--no-generalisation-check", action="store_true",
                    help="skip running the trained feedforward on other motions")
    ap.add_argument("--no-speed", action="store_true", help="skip the 9-joint speed measurement")
    ap.add_argument("--synthetic", action="store_true",
                    help="track a synthetic planner-like loop instead of a trajectory from a PRIM run")
    args = ap.parse_args(argv)
    out = Path(args.out)
    over = {k: v for k, v in (("step_time", args.step_time), ("bandwidth_hz", args.bandwidth),
                              ("gain_mode", args.gain_mode), ("eta", args.eta), ("training", args.training),
                              ("cmac_generalization", args.generalization)) if v is not None}
    ctrl = ControllerConfig(**over)
    print(f"controller: gain_mode={ctrl.gain_mode} bandwidth={ctrl.bandwidth_hz} Hz step_time={ctrl.step_time} s "
          f"training={ctrl.training} eta={ctrl.eta} C={ctrl.cmac_generalization} "
          f"quantization(q, qd, qdd)={tuple(round(q, 6) for q in ctrl.quantization())}")
    results = []
    for n in args.joints:
        traj = None if args.synthetic else prim_trajectory(n)
        if traj is not None:
            print(f"{n} joints: PRIM trajectory of {len(traj)} commands, largest joint step "
                  f"{np.degrees(np.abs(np.diff(traj, axis=0)).max()):.2f} deg")
        base = planner_like_loop(n) if traj is None else traj
        others = None if args.no_generalisation_check else generalisation_trajectories(n, base, prim=traj is not None)
        r = run_tracking_benchmark(n, args.repetitions, trajectory=traj, out_dir=out, controller=ctrl,
                                   generalisation=others)
        r["trajectory"] = "synthetic" if traj is None else "prim"
        results.append(r)
        print(f"{n} joints: rep  PD-only(deg)  PD+CMAC(deg)  ratio")
        for i in range(args.repetitions):
            print(f"  {i + 1:3d}  {np.degrees(r['pd'][i]):11.5f}  {np.degrees(r['pd_cmac'][i]):11.5f}  {r['ratio'][i]:6.3f}")
        print(f"  <= 10 % of PD-only first at repetition: {r['rep_reaching_10pct']}  "
              f"(wall {r['pd_wall_s']:.2f} s PD, {r['pd_cmac_wall_s']:.2f} s PD+CMAC; CMAC u = U/M = "
              f"{r['cmac_memory_fraction']:.4f}; stop-contact ticks {r['pd_stop_hits']} PD, {r['pd_cmac_stop_hits']} PD+CMAC)")
        if "generalisation" in r:
            print("  generalisation (one pass, deg RMS): motion  PD  PD+trained-CMAC-frozen  ratio  "
                  "learning-from-trained  learning-from-fresh")
            for name, g in r["generalisation"].items():
                print(f"    {name:26s} {np.degrees(g['pd']):8.4f} {np.degrees(g['frozen']):8.4f} {g['frozen_ratio']:6.3f} "
                      f"{np.degrees(g['learning_from_trained']):8.4f} {np.degrees(g['learning_from_fresh']):8.4f}")
    png = plot_tracking(results, out / "tracking.png")
    speed = None
    if not args.no_speed:
        speed = measure_speed(9, controller=ctrl)
        print(f"speed, 9 joints, PD + CMAC, 1 kHz: {speed['speed_factor']:.1f}x real time "
              f"({speed['sim_seconds']:.0f} sim s in {speed['wall_seconds']:.2f} wall s)")
    with open(out / "summary.json", "w") as f:
        json.dump({"controller": {k: v for k, v in ctrl.__dict__.items()}, "tracking": results,
                   "speed_9_joints": speed}, f, indent=1, default=str)
    print(f"wrote {png} and CSV/JSON in {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
