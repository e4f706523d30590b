#!/usr/bin/env python3
"""Writes docs/performance.md (on stdout) from the JSON lines of scripts/performance.sh.

Usage: python3 scripts/performance_table.py OUT_DIR > docs/performance.md

OUT_DIR holds isph.jsonl (one `isph bench` JSON object per line, with "tag" and
"idle_before_pct") and peers/<peer>/results.jsonl (the peers' RESULT lines).
"""
import json
import math
import os
import platform
import subprocess
import sys
from datetime import datetime, timezone

MAIN_STAGES = ["neighbors/update", "pairs_density_surface", "ppe/assemble", "ppe/solve", "shift"]


def read_jsonl(path):
    rows = []
    if not os.path.exists(path):
        return rows
    with open(path) as f:
        for line in f:
            line = line.strip()
            if line.startswith("RESULT "):
                line = line[len("RESULT "):]
            if line.startswith("{"):
                rows.append(json.loads(line))
    return rows


def cpu_model():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def git_commit(root):
    try:
        return subprocess.check_output(["git", "-C", root, "rev-parse", "--short", "HEAD"], text=True).strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def ms_per_step(row, seconds):
    return 1e3 * seconds / max(row["steps"], 1)


def fastest_runs(rows):
    """The fastest of the repeated runs of each (N, preconditioner, threads), in first-seen
    order, each with "runs", the number of runs it was chosen from."""
    groups = {}
    for r in rows:
        groups.setdefault((r["n_fluid"], r["preconditioner"], r["threads"]), []).append(r)
    kept = []
    for runs in groups.values():
        best = dict(min(runs, key=lambda r: r["wall_s"] / max(r["steps"], 1)))
        best["runs"] = len(runs)
        kept.append(best)
    return kept


def scaling_section(rows):
    rows = fastest_runs(rows)
    out = ["## Scaling (isph bench, peer dam break resized, steps timed after 3 warm-up steps; "
           "the fastest of `runs` runs)", ""]
    out.append("| fluid N | all particles | PPE | threads | steps | runs | ms/step | "
               + " | ".join(MAIN_STAGES) + " | other | PPE it/step | PPE rows / entries | pairs/particle | bytes/particle | fluid particle-steps/s | 2-thread speed-up |")
    out.append("|" + "---|" * (15 + len(MAIN_STAGES) - 1))
    by_key = {}
    for r in rows:
        by_key[(r["n_fluid"], r["preconditioner"], r["threads"])] = r
    for r in rows:
        stages = r["stage_s"]
        main = [ms_per_step(r, stages.get(s, 0.0)) for s in MAIN_STAGES]
        other = ms_per_step(r, sum(stages.values())) - sum(main)
        speedup = ""
        if r["threads"] == 2 and (r["n_fluid"], r["preconditioner"], 1) in by_key:
            one = by_key[(r["n_fluid"], r["preconditioner"], 1)]
            speedup = "%.2f×" % ((one["wall_s"] / one["steps"]) / (r["wall_s"] / r["steps"]))
        out.append("| %d | %d | %s | %d | %d | %d | %.1f | %s | %.1f | %.1f | %d / %d | %s | %s | %.3g | %s |" % (
            r["n_fluid"], r["n_particles"], r["preconditioner"], r["threads"], r["steps"], r["runs"],
            ms_per_step(r, r["wall_s"]), " | ".join("%.1f" % m for m in main), other,
            r["ppe_iterations_mean"], r["ppe_rows"], r["ppe_nonzeros"],
            "%.1f" % r["pairs_per_particle"] if "pairs_per_particle" in r else "–",
            "%.0f" % r["bytes_per_particle"] if r["bytes_per_particle"] is not None else "–",
            r["fluid_particle_steps_per_s"], speedup))
    out.append("")
    # Growth of the AMG iteration count with N (1 thread): the exponent p in it ∝ N^p.
    def series(prefix):
        return sorted((r["n_fluid"], r["ppe_iterations_mean"]) for r in rows
                      if r["preconditioner"].startswith(prefix) and r["threads"] == 1)
    for name, series in (("AMG, smoothed aggregation (amg)", series("amg:")),
                         ("AMG, Ruge–Stüben (amg-rs)", series("amg-rs:")),
                         ("Jacobi", series("jacobi"))):
        if len(series) >= 2:
            (n0, i0), (n1, i1) = series[0], series[-1]
            p = math.log(i1 / i0) / math.log(n1 / n0) if i0 > 0 and i1 > 0 else float("nan")
            out.append("- %s: %.1f → %.1f PPE iterations per step from N = %d to %d: it ∝ N^%.2f." % (
                name, i0, i1, n0, n1, p))
    # Bandwidth of a Jacobi BiCGSTAB iteration against the triad: per iteration two products
    # (12 bytes per entry, 24 per row) and about 28 vector reads/writes of 8 bytes per row.
    for r in rows:
        if r["preconditioner"] != "jacobi" or r["ppe_iterations_mean"] <= 0:
            continue
        n, nnz = r["ppe_rows"], r["ppe_nonzeros"]
        bytes_per_iteration = 2 * (12 * nnz + 24 * n) + 28 * 8 * n
        solve = r["stage_s"]["ppe/solve"] / r["steps"]
        achieved = bytes_per_iteration * r["ppe_iterations_mean"] / solve / 1e9
        out.append("- Jacobi solve at N = %d, %d thread(s): %.2f ms per BiCGSTAB iteration; the model's %.1f MB "
                   "per iteration at the triad's %.2f GB/s would take %.2f ms (time / roofline time = %.2f; "
                   "below 1, part of the traffic hits the caches)." % (
                       r["n_fluid"], r["threads"], 1e3 * solve / r["ppe_iterations_mean"],
                       bytes_per_iteration / 1e6, r["triad_gb_s"],
                       1e3 * bytes_per_iteration / (r["triad_gb_s"] * 1e9),
                       r["triad_gb_s"] / achieved))
    out.append("")
    return out


def peer_section(isph_rows, peers):
    out = ["## Side by side with the peers (2D dam break, 1 m × 2 m column, 4 m tank, 0.5 s, 2 threads)", ""]
    out.append("isph (AMG) was run before (a) and after (b) the peers at each resolution; the ratio column "
               "is the mean isph (AMG) wall time of a and b over each row's wall time (above 1: isph is slower). `others %` is the CPU share other processes took during a peer run "
               "(../shared/peers); `idle %` the idle share before an isph run.")
    out.append("")
    out.append("| program | scheme | dx m | fluid particles | steps | wall s | fluid particle-steps/s | "
               "isph wall / this wall | load |")
    out.append("|---|---|---|---|---|---|---|---|---|")
    for dx in sorted({round(r["spacing"], 6) for r in isph_rows if r["tag"].startswith("peer_")}, reverse=True):
        mine = [r for r in isph_rows if r["tag"].startswith("peer_") and abs(r["spacing"] - dx) < 1e-9]
        around = [r for r in mine if r["tag"][-2:] in ("_a", "_b")] or mine
        wall = sum(r["wall_s"] for r in around) / len(around)
        for r in mine:
            out.append("| isph (%s) | ISPH, %s | %g | %d | %d | %.1f | %.3g | %.2f | idle %s %% |" % (
                r["tag"].rsplit("_", 1)[1], r["preconditioner"], dx, r["n_fluid"], r["steps"], r["wall_s"],
                r["fluid_particle_steps_per_s"], wall / r["wall_s"], r["idle_before_pct"]))
        for p in peers:
            if abs(p.get("dx", -1) - dx) > 1e-9:
                continue
            name = p.get("peer", "?")
            scheme = p.get("method", p.get("scheme", "?"))
            steps = p["steps"]
            pw = p["wall_steps_s"]
            n = p["particles_fluid"]
            out.append("| %s | %s | %g | %d | %d | %.1f | %.3g | %.2f | others %s %% |" % (
                name, scheme, dx, n, steps, pw, n * steps / pw if pw else float("nan"), wall / pw,
                p.get("others_cpu_pct_during", "?")))
    out.append("")
    searched = ["%s %g m: %d" % (r["tag"].rsplit("_", 1)[1], r["spacing"], r["guard_searches"])
                for r in isph_rows if r["tag"].startswith("peer_") and "guard_searches" in r]
    if searched:
        out.append("Neighbour searches isph repeated because a particle had moved half the skin "
                   "(whole run): " + ", ".join(searched) + ".")
        out.append("")
    # Where the gap comes from: steps per 0.5 s and time per step, against each peer.
    out.append("Where the gap comes from (isph AMG, mean of a and b, against each peer):")
    out.append("")
    for dx in sorted({round(r["spacing"], 6) for r in isph_rows if r["tag"].startswith("peer_")}, reverse=True):
        mine = [r for r in isph_rows if r["tag"].startswith("peer_") and r["tag"][-2:] in ("_a", "_b")
                and abs(r["spacing"] - dx) < 1e-9]
        if not mine:
            continue
        steps = sum(r["steps"] for r in mine) / len(mine)
        per_step = sum(r["wall_s"] / r["steps"] for r in mine) / len(mine)
        solve = sum(r["stage_s"]["ppe/solve"] / r["wall_s"] for r in mine) / len(mine)
        for p in peers:
            if abs(p.get("dx", -1) - dx) > 1e-9:
                continue
            out.append("- dx = %g m, %s %s: %.1f× the steps, %.1f× the time per step (the PPE solve is %.0f %% "
                       "of isph's step)." % (dx, p["peer"], p.get("method", p.get("scheme")), steps / p["steps"],
                                             per_step / (p["wall_steps_s"] / p["steps"]), 100 * solve))
    out.append("")
    return out


def main():
    out_dir = sys.argv[1]
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    rows = read_jsonl(os.path.join(out_dir, "isph.jsonl"))
    peers = []
    for peer in ("splishsplash", "pysph"):
        peers += read_jsonl(os.path.join(out_dir, "peers", peer, "results.jsonl"))
    scale = [r for r in rows if r["tag"].startswith("scale_")]
    triad = max((r["triad_gb_s"] for r in rows), default=float("nan"))
    lines = [
        "# Performance",
        "",
        "Generated by `scripts/performance.sh` (tables from `scripts/performance_table.py`); do not edit by hand.",
        "",
        "Machine: %s, %d logical CPUs; best triad bandwidth seen %.2f GB/s. isph commit %s, %s." % (
            cpu_model(), os.cpu_count() or 0, triad, git_commit(root),
            datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")),
        "",
        "Stage times are wall-clock per step from `isph bench` (`Simulation::stage_times`); "
        "`other` is time step, bodies, prediction, source, coupling, correction, wall conditions and "
        "diagnostics. Bytes per particle: peak resident memory above the process's size before the "
        "case was built, over all particles (fluid, walls, dummies).",
        "",
    ]
    lines += scaling_section(scale)
    lines += peer_section(rows, peers)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
