#!/usr/bin/env python3
"""Slices, paired differences and stage costs of nlslam runs for the association study.

Usage: association_slices.py EPISODES.jsonl NAME=DIR[,DIR...] [NAME=DIR[,DIR...] ...]
                             [--base NAME ...]

Each NAME is one configuration; several DIRs are the same configuration at different run seeds
(pooled, and paired with other configurations by (seed position, episode id)). Every DIR is a
`nlslam eval`/`nlslam sweep` cell (episodes.jsonl, metrics.json, run.json).

Prints, per configuration: SR/SPL/OSR and failure kinds on all episodes and on the goal slices
(`goal_multi_instance`, `goal_lookalike`, `ambiguous_door`, each against the rest), with the 95 %
world-cluster interval of SR (worlds resampled, then episodes within each drawn world); with
each --base (repeatable), the paired SR and SPL difference of every other configuration against it, per slice,
world-cluster intervals; and the agent's stage profile (µs per step and share of the episode
time of text, association and language, from metrics.json). Standard library only; resampling
is seeded, so the output is reproducible.
"""
import json
import random
import sys
from collections import Counter

SLICES = [
    ("all", lambda t: True),
    ("goal_multi_instance", lambda t: "goal_multi_instance" in t),
    ("not goal_multi_instance", lambda t: "goal_multi_instance" not in t),
    ("goal_lookalike", lambda t: "goal_lookalike" in t),
    ("not goal_lookalike", lambda t: "goal_lookalike" not in t),
    ("ambiguous_door", lambda t: "ambiguous_door" in t),
    ("not ambiguous_door", lambda t: "ambiguous_door" not in t),
]


def load(dirs):
    out = {}
    for k, d in enumerate(dirs.split(",")):
        for e in map(json.loads, open(f"{d}/episodes.jsonl")):
            out[(k, e["id"])] = e
    return out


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
            tot += sum(rng.choice(v) for _ in v)
            cnt += len(v)
        stats.append(tot / cnt)
    stats.sort()
    return mean, stats[int(0.025 * reps)], stats[int(0.975 * reps) - 1]


def stage_profile(dirs, names=("text", "association", "language", "solve")):
    """Pooled µs per step and share of episode time of some agent stages."""
    tot_steps, tot_s, per = 0, 0.0, Counter()
    for d in dirs.split(","):
        p = json.load(open(f"{d}/metrics.json"))["stage_profile"]
        tot_steps += p["steps"]
        tot_s += p["episode_s"]
        for s in p["stages"]:
            per[s["stage"]] += s["total_s"]
    agent = sum(v for k, v in per.items() if k not in ("setup", "simulator", "metrics"))
    return {n: (per[n] / tot_steps * 1e6, per[n] / agent if agent else 0.0) for n in names}, agent / tot_steps * 1e6


def main():
    args = sys.argv[1:]
    bases = []
    while "--base" in args:
        i = args.index("--base")
        bases.append(args[i + 1])
        del args[i : i + 2]
    episodes = {e["id"]: e for e in map(json.loads, open(args[0]))}
    runs, dirs = {}, {}
    for a in args[1:]:
        name, d = a.split("=", 1)
        runs[name] = load(d)
        dirs[name] = d
    tags = lambda key: episodes[key[1]].get("tags") or []
    world = lambda key: episodes[key[1]]["world"]
    print("| configuration | slice | episodes | SR [world-cluster 95 %] | SPL | OSR | failures |")
    print("|---|---|---:|---|---|---|---|")
    for name, r in runs.items():
        for sname, sel in SLICES:
            ids = [i for i in r if sel(tags(i))]
            if not ids:
                continue
            by_world = {}
            for i in ids:
                by_world.setdefault(world(i), []).append(float(r[i]["success"]))
            m, lo, hi = cluster_ci(by_world)
            spl = sum(r[i]["spl"] for i in ids) / len(ids)
            osr = sum(r[i]["oracle_success"] for i in ids) / len(ids)
            fails = Counter(str(r[i].get("failure")) for i in ids if not r[i]["success"])
            fs = ", ".join(f"{k} {v}" for k, v in sorted(fails.items()))
            print(f"| {name} | {sname} | {len(ids)} | {m:.3f} [{lo:.3f}, {hi:.3f}] | {spl:.3f} | {osr:.3f} | {fs} |")
    for base in bases:
        print()
        print(f"Paired differences against `{base}` (same episodes and seeds), world-cluster 95 %:")
        print()
        b = runs[base]
        for name, r in runs.items():
            if name == base:
                continue
            for sname, sel in SLICES:
                ids = [i for i in r if i in b and sel(tags(i))]
                if not ids:
                    continue
                cells = []
                for key in ("success", "spl"):
                    by_world = {}
                    for i in ids:
                        by_world.setdefault(world(i), []).append(float(r[i][key]) - float(b[i][key]))
                    m, lo, hi = cluster_ci(by_world)
                    sep = " (excludes 0)" if lo > 0 or hi < 0 else ""
                    cells.append(f"{'SR' if key == 'success' else 'SPL'} {m:+.3f} [{lo:+.3f}, {hi:+.3f}]{sep}")
                print(f"- {name} − {base}, {sname} ({len(ids)}): " + "; ".join(cells))
    print()
    print("Agent stage profile (pooled over the seeds; share of the agent's own time per step, simulator excluded):")
    print()
    print("| configuration | agent µs/step | text µs (share) | association µs (share) | language µs (share) | solve µs (share) |")
    print("|---|---:|---|---|---|---|")
    for name, d in dirs.items():
        st, agent = stage_profile(d)
        cells = " | ".join(f"{st[n][0]:.1f} ({100 * st[n][1]:.1f} %)" for n in ("text", "association", "language", "solve"))
        print(f"| {name} | {agent:.1f} | {cells} |")


if __name__ == "__main__":
    main()
