#!/usr/bin/env python3
"""Slices and paired differences of nlslam runs by the episode tags of the association study.

Usage: association_slices.py EPISODES.jsonl NAME=RUN_DIR [NAME=RUN_DIR ...] [--base NAME]

For every run: SR/SPL/OSR on all episodes and on the goal slices (`goal_multi_instance`,
`goal_lookalike`, `ambiguous_door`, each against the rest), the failure kinds, and the 95 %
world-cluster interval of SR (worlds resampled, then episodes within them). With --base: the
paired difference of every other run against it, per slice, with world-cluster intervals.
Standard library only; resampling is seeded, so the output is reproducible.
"""
import json
import random
import sys
from collections import Counter


def load_run(d):
    return {e["id"]: e for e in map(json.loads, open(f"{d}/episodes.jsonl"))}


SLICES = [
    ("all", lambda t: True),
    ("goal_multi_instance", lambda t: "goal_multi_instance" in t),
    ("not goal_multi_instance", lambda t: "goal_multi_instance" not in t),
    ("goal_lookalike", lambda t: "goal_lookalike" in t),
    ("not goal_lookalike", lambda t: "goal_lookalike" not in t),
    ("ambiguous_door", lambda t: "ambiguous_door" in t),
    ("not ambiguous_door", lambda t: "ambiguous_door" not in t),
]


def cluster_ci(values_by_world, reps=2000, seed=1):
    """Mean and 95 % interval: resample worlds, then episodes within each drawn world."""
    rng = random.Random(seed)
    worlds = sorted(values_by_world)
    n = sum(len(v) for v in values_by_world.values())
    mean = sum(sum(v) for v in values_by_world.values()) / n
    stats = []
    for _ in range(reps):
        tot, cnt = 0.0, 0
        for _ in worlds:
            v = values_by_world[rng.choice(worlds)]
            for _ in v:
                tot += rng.choice(v)
            cnt += len(v)
        stats.append(tot / cnt)
    stats.sort()
    return mean, stats[int(0.025 * reps)], stats[int(0.975 * reps) - 1]


def main():
    args = sys.argv[1:]
    base = None
    if "--base" in args:
        i = args.index("--base")
        base = args[i + 1]
        del args[i : i + 2]
    episodes = {e["id"]: e for e in map(json.loads, open(args[0]))}
    runs = {}
    for a in args[1:]:
        name, d = a.split("=", 1)
        runs[name] = load_run(d)
    print("| run | slice | episodes | SR [world-cluster 95 %] | SPL | OSR | failures |")
    print("|---|---|---:|---|---|---|---|")
    for name, r in runs.items():
        for sname, sel in SLICES:
            ids = [i for i in r if sel(episodes[i].get("tags") or [])]
            if not ids:
                continue
            by_world = {}
            for i in ids:
                by_world.setdefault(episodes[i]["world"], []).append(float(r[i]["success"]))
            m, lo, hi = cluster_ci(by_world)
            spl = sum(r[i]["spl"] for i in ids) / len(ids)
            osr = sum(r[i]["oracle_success"] for i in ids) / len(ids)
            fails = Counter(str(r[i].get("failure")) for i in ids if not r[i]["success"])
            fs = ", ".join(f"{k} {v}" for k, v in sorted(fails.items()))
            print(f"| {name} | {sname} | {len(ids)} | {m:.3f} [{lo:.3f}, {hi:.3f}] | {spl:.3f} | {osr:.3f} | {fs} |")
    if base is None:
        return
    print()
    print(f"Paired differences against `{base}` (same episodes), SR and SPL, world-cluster 95 %:")
    print()
    b = runs[base]
    for name, r in runs.items():
        if name == base:
            continue
        for sname, sel in SLICES:
            ids = [i for i in r if i in b and sel(episodes[i].get("tags") or [])]
            if not ids:
                continue
            cells = []
            for key in ("success", "spl"):
                by_world = {}
                for i in ids:
                    by_world.setdefault(episodes[i]["world"], []).append(
                        float(r[i][key]) - float(b[i][key])
                    )
                m, lo, hi = cluster_ci(by_world)
                cells.append(f"{'SR' if key == 'success' else 'SPL'} {m:+.3f} [{lo:+.3f}, {hi:+.3f}]")
            print(f"- {name} − {base}, {sname} ({len(ids)}): " + "; ".join(cells))


if __name__ == "__main__":
    main()
